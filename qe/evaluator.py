"""One generation's evaluations on this process or on every rank of a process group.

Every rank derives the same jobs from (seed, generation); each claims jobs dynamically from a shared
counter, evaluates them, and the per-job results are gathered so that every rank holds all of them,
in job order. Parameters never travel: only fitness, BC, extras, recorded observation sums and each
rank's busy seconds do (``balance``: how evenly the ranks shared the work, since the generation waits
for the last of them).
"""

from __future__ import annotations

import time

import torch
from torch import Tensor

from . import stopping
from .distributed import DistContext, silent_ranks
from .es import Offspring
from .evaluation import EpisodeError
from .noise import NoiseTable
from .seeding import CENTER_STREAM, episode_seeds
from .tasks import Evaluation, Jobs, Task, assemble
from .work import LocalWork, StoreWork


class EvaluationError(RuntimeError):
    """A task failed in a generation; the message names the env, generation, offspring and seed."""


class Evaluator:
    """Runs a task's jobs locally (``context`` None or of one rank) or across a process group."""

    def __init__(
        self,
        task: Task,
        noise: NoiseTable,
        context: DistContext | None = None,
        timeout_s: float | None = None,
    ) -> None:
        self.task, self.noise, self.context, self.timeout_s = task, noise, context, timeout_s
        self.balance = 1.0  # of the last run: mean over ranks of their busy seconds / the longest's

    def generation(
        self,
        offspring: Offspring,
        seed: int,
        generation: int,
        center_episodes: int,
        tag: str = "",
    ) -> tuple[Evaluation, Evaluation]:
        """The offspring's episodes and ``center_episodes`` noiseless ones of μ, in one stream of jobs so that
        the centre's episodes fill env slots beside the offspring's instead of running alone at the end.
        ``tag`` tells apart several evaluations of one generation (the shared work counter's key)."""
        p, c = offspring.size, int(center_episodes)
        record = self.task.record_mask(seed, generation, p)
        seeds = torch.cat(
            [episode_seeds(seed, generation, torch.arange(p)),
             episode_seeds(seed, generation, torch.arange(c), stream=CENTER_STREAM)]
        )  # fmt: skip
        center = offspring.center

        def params(idx: Tensor) -> Tensor:
            rows = center.expand(idx.numel(), -1).clone()
            own = idx < p
            if own.any():
                rows[own] = offspring.params(self.noise, idx[own])
            return rows

        jobs = Jobs(p + c, params, seeds, torch.cat([record, torch.zeros(c, dtype=torch.bool)]))
        key = f"{self.context.namespace if self.context else ''}g{generation}{tag}"  # the work counter's key
        try:
            ev = self.run(jobs, key, generation)
        except EpisodeError as err:
            who = f"offspring {err.job}" if err.job < p else f"centre episode {err.job - p}"
            raise EvaluationError(
                f"{err.source} raised {type(err.cause).__name__}: {err.cause} at generation {generation}, "
                f"{who} (episode seed {err.seed})"
            ) from err
        return ev.select(slice(0, p)), ev.select(slice(p, p + c))

    def center(self, center: Tensor, seed: int, generation: int, episodes: int, tag: str) -> Evaluation:
        """``episodes`` noiseless episodes of ``center`` alone, seeded as generation ``generation``'s centre
        episodes (a meta-population agent's centre, measured after its update)."""
        none = torch.zeros(0, dtype=torch.int64)
        alone = Offspring(center.detach().clone(), 1.0, none, torch.zeros(0), none)
        return self.generation(alone, seed, generation, episodes, tag=tag)[1]

    def evaluate(self, jobs: Jobs, work, generation: int) -> Evaluation:
        """This rank's share of the jobs, watched: ``timeout_s`` without progress is an error."""
        try:
            with stopping.watch(self.timeout_s):
                return self.task.evaluate(jobs, work)
        except stopping.Stalled as err:
            rank = 0 if self.context is None else self.context.rank
            raise EvaluationError(
                f"rank {rank} made no progress for worker_timeout_s={err.timeout_s:g} s at generation "
                f"{generation}: its task hangs (no env step taken, no function call returned)"
            ) from None

    def run(self, jobs: Jobs, key: str, generation: int) -> Evaluation:
        ctx = self.context
        if ctx is None or ctx.world == 1:
            self.balance = 1.0
            return assemble([self.evaluate(jobs, LocalWork(jobs.total), generation)], jobs.total)
        work = StoreWork(ctx.store, key, jobs.total)
        start = time.perf_counter()
        part = self.evaluate(jobs, work, generation)
        busy = time.perf_counter() - start
        ctx.bytes_sent += work.bytes_sent
        ctx.store.set(f"{key}/done/{ctx.rank}", "1")
        waiting = time.perf_counter()
        try:
            gathered = ctx.all_gather((part, busy))
        except RuntimeError as err:
            stopping.check()  # a stop signal reached the other ranks too, and they left the gather
            waited = time.perf_counter() - waiting
            raise EvaluationError(silent_ranks(ctx, key, generation, self.timeout_s, waited)) from err
        seconds = [b for _, b in gathered]
        self.balance = sum(seconds) / (len(seconds) * max(seconds)) if max(seconds) > 0 else 1.0
        return assemble([p for p, _ in gathered], jobs.total)
