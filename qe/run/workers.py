"""The worker processes a run starts on this machine: how many, and how they start.

A worker is forked by multiprocessing's fork server, which imports the run's modules (torch, TorchRL, the
tasks) once and before any thread exists: a worker is ready once its parts are built, instead of
importing everything anew as a spawned process does. ``python train.py`` starts the server before its own
process imports those modules (``prestart``), so that on two cores the two imports overlap. A forked worker
has the server's environment, as it was when the server started: what the workers need there
(``WORKER_ENV``: gloo's sockets on loopback) is set before it starts. Light on purpose: the CLI imports it
before torch.
"""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.forkserver
import os
import sys

PRELOAD = ["qe.run.launch"]  # what the fork server imports once, for every worker it forks
LOOPBACK = "lo0" if sys.platform == "darwin" else "lo"  # the loopback interface's name
# What this machine's ranks find in their environment, unless it is set already: gloo's own sockets on
# loopback, like the group's store (``qe.run.distributed.main_store``).
WORKER_ENV = {"GLOO_SOCKET_IFNAME": LOOPBACK}


def resolve_workers(workers: int | str, concurrent_jobs: int = 1) -> int:
    """``auto`` = the cores this process may use, shared among ``concurrent_jobs`` runs started side by
    side (a parallel Hydra sweep); otherwise the number given (>= 1).

    Args:
        workers: ``auto`` or a count.
        concurrent_jobs: How many runs share this machine's cores.

    Returns:
        The number of processes, at least 1.

    Raises:
        ValueError: A count below 1.
    """
    if workers == "auto":
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        return max(1, cores // max(1, concurrent_jobs))
    n = int(workers)
    if n < 1:
        raise ValueError(f"workers must be >= 1 or 'auto', got {workers}")
    return n


def context() -> mp.context.BaseContext:
    """The multiprocessing context workers start from: the fork server, preloading ``PRELOAD``, and
    ``WORKER_ENV`` in this process's environment (rank 0's) before the server starts, so that the server
    and every worker it forks inherit it.

    Returns:
        The fork server's context.
    """
    for key, value in WORKER_ENV.items():
        os.environ.setdefault(key, value)
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(PRELOAD)
    return ctx


def prestart() -> None:
    """Start the fork server now (it imports ``PRELOAD`` in the background), ahead of the workers."""
    context()
    multiprocessing.forkserver.ensure_running()


def is_stopped(pid: int) -> bool:
    """Whether process ``pid`` is stopped (by SIGSTOP or a debugger; state ``T`` or ``t`` in /proc): it
    cannot exit until it is continued, so waiting for it is waiting for nothing. False where /proc cannot
    tell (another system, or no such process).

    Args:
        pid: the process.

    Returns:
        True for a stopped process.
    """
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] in ("T", "t")
    except (OSError, IndexError):
        return False
