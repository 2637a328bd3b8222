"""One generation's evaluations on this process or on every rank of a process group.

Every rank derives the same jobs from (seed, generation); each claims jobs dynamically from a shared
counter, evaluates them, and the per-job results are gathered so that every rank holds all of them,
in job order. Parameters never travel: only fitness, BC, extras and recorded observation sums do.
"""

from __future__ import annotations

import pickle

import torch
from torch import Tensor

from .distributed import DistContext
from .es import Offspring
from .noise import NoiseTable
from .obs_norm import ObsNormalizer
from .seeding import CENTER_STREAM, RECORD_STREAM, episode_seeds, generator
from .tasks import Evaluation, Jobs, Task, assemble
from .work import LocalWork, StoreWork


class Evaluator:
    """Runs a task's jobs locally (``context`` None or of one rank) or across a process group."""

    def __init__(self, task: Task, noise: NoiseTable, context: DistContext | None = None) -> None:
        self.task, self.noise, self.context = task, noise, context
        self.bytes_sent = 0

    def offspring(
        self, offspring: Offspring, seed: int, generation: int, obs_norm: ObsNormalizer | None
    ) -> Evaluation:
        p = offspring.size
        prob = getattr(self.task, "obs_record_prob", 0.0)
        record = torch.rand(p, generator=generator(seed, generation, RECORD_STREAM)) < prob
        jobs = Jobs(
            p,
            lambda idx: offspring.params(self.noise, idx),
            episode_seeds(seed, generation, torch.arange(p)),
            record,
        )
        return self.run(jobs, f"g{generation}/offspring", obs_norm)

    def center(
        self, center: Tensor, seed: int, generation: int, episodes: int, obs_norm: ObsNormalizer | None
    ) -> Evaluation:
        seeds = episode_seeds(seed, generation, torch.arange(episodes), stream=CENTER_STREAM)
        jobs = Jobs(
            episodes,
            lambda idx: center.expand(idx.numel(), -1),
            seeds,
            torch.zeros(episodes, dtype=torch.bool),
        )
        return self.run(jobs, f"g{generation}/center", obs_norm)

    def run(self, jobs: Jobs, key: str, obs_norm: ObsNormalizer | None) -> Evaluation:
        ctx = self.context
        if ctx is None or ctx.world == 1:
            return assemble([self.task.evaluate(jobs, LocalWork(jobs.total), obs_norm)], jobs.total)
        part = self.task.evaluate(jobs, StoreWork(ctx.store, key, jobs.total), obs_norm)
        self.bytes_sent += len(pickle.dumps(part))
        return assemble(ctx.all_gather(part), jobs.total)
