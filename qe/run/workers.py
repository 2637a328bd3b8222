"""The worker processes a run starts on this machine: how many, and how they start.

A worker is forked by multiprocessing's fork server, which imports the run's modules (torch, TorchRL, the
tasks) once and before any thread exists: a worker is ready once its parts are built, instead of
importing everything anew as a spawned process does. ``python train.py`` starts the server before its own
process imports those modules (``prestart``), so that on two cores the two imports overlap. Light on
purpose: the CLI imports it before torch.
"""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.forkserver
import os

PRELOAD = ["qe.run.launch"]  # what the fork server imports once, for every worker it forks


def resolve_workers(workers: int | str, concurrent_jobs: int = 1) -> int:
    """``auto`` = the cores this process may use, shared among ``concurrent_jobs`` runs started side by
    side (a parallel Hydra sweep); otherwise the number given (>= 1)."""
    if workers == "auto":
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        return max(1, cores // max(1, concurrent_jobs))
    n = int(workers)
    if n < 1:
        raise ValueError(f"workers must be >= 1 or 'auto', got {workers}")
    return n


def context() -> mp.context.BaseContext:
    """The multiprocessing context workers start from: the fork server, preloading ``PRELOAD``."""
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(PRELOAD)
    return ctx


def prestart() -> None:
    """Start the fork server now (it imports ``PRELOAD`` in the background), ahead of the workers."""
    context()
    multiprocessing.forkserver.ensure_running()
