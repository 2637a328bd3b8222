"""One generation's evaluations on this process or on every rank of a process group.

Every rank derives the same jobs from the offspring (their run seed and generation); each claims jobs
dynamically from a shared counter, evaluates them, and the per-job results are gathered so that every
rank holds all of them, in job order. Parameters never travel: only fitness, BC, extras, recorded
observation sums and each rank's busy seconds do (``balance``: how evenly the ranks shared the work,
since the generation waits for the last of them), and both are returned with the evaluation; what the
ranks returned is checked before it is joined (``check_parts``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import torch
from torch import Tensor

from qe import stopping
from qe.algorithm.es import Measurement, Request
from qe.evaluation.records import EpisodeError, Evaluation, Jobs, assemble
from qe.evaluation.tasks import Task
from qe.evaluation.work import LocalWork, StoreWork
from qe.seeding import CENTER_STREAM, episode_seeds

from .distributed import DistContext, silent_ranks


class EvaluationError(RuntimeError):
    """A task failed in a generation; the message names the env, generation, offspring and seed."""


def check_parts(parts: list[Evaluation], bc_dim: int | None, generation: int, ranked: bool) -> None:
    """The evaluations that ranks (or this process) returned, as a run takes them: fitness and BC real, and
    every BC of the task's width (``bc_dim``, where the task declares it; else the first rank's).

    Args:
        parts: The evaluations, one a rank in rank order (or this process's alone).
        bc_dim: The task's BC dimension, as it was built (``Task.bc_dim``), or None.
        generation: The generation they belong to, for the message.
        ranked: Whether ``parts`` are a group's (the message names the rank).

    Raises:
        EvaluationError: In one line, naming the rank, the value and what is allowed.
    """
    filled = [(f"rank {r}" if ranked else "the task", p) for r, p in enumerate(parts) if p.indices.numel()]
    for name, part in filled:
        for key in ("fitness", "bc"):
            value = getattr(part, key)
            if value.is_complex():
                raise EvaluationError(
                    f"{name} returned a complex {key} at generation {generation} ({dtype_name(value)}, e.g. "
                    f"{value.flatten()[0].item()}): fitness and BC must be real numbers"
                )
    if not filled:
        return
    width, known = bc_dim, ("the task was" if ranked else "it was") + " built with BCs of"
    if bc_dim is None:
        width, known = filled[0][1].bc.shape[-1], f"{filled[0][0]}'s have"
    for name, part in filled:
        if part.bc.ndim != 2 or part.bc.shape[1] != width:
            raise EvaluationError(
                f"{name} returned BCs of shape {tuple(part.bc.shape)} at generation {generation}, but "
                f"{known} {width} dimensions: a task's BCs keep one width, on every rank"
            )


def dtype_name(value: Tensor) -> str:
    """A tensor's dtype as a user wrote it ("complex64").

    Args:
        value: The tensor.

    Returns:
        The dtype's name without ``torch.``.
    """
    return str(value.dtype).removeprefix("torch.")


@dataclass
class Evaluated:
    """A generation's evaluation, as ``Evaluator.generation`` returns it.

    Args:
        offspring: the offspring's episodes, P rows in offspring order.
        center: the centre's episodes run beside them; None where the request held its centre's.
        balance: the mean over ranks of their busy seconds over the longest's (1 with one rank).
    """

    offspring: Evaluation
    center: Evaluation | None
    balance: float


class Evaluator:
    """Runs a task's jobs locally (``context`` None or of one rank) or across a process group; a rank
    whose task makes no progress for ``timeout_s`` fails the run (``stopping.watch``).

    Args:
        task: The run's task.
        context: The process group; None: this process alone.
        timeout_s: The seconds a rank's task may go without progress; None: no limit.
    """

    def __init__(
        self, task: Task, context: DistContext | None = None, timeout_s: float | None = None
    ) -> None:
        self.task, self.context, self.timeout_s = task, context, timeout_s

    def generation(self, request: Request) -> Evaluated:
        """The offspring's episodes and, where the request asks, their centre's ``center_episodes``
        noiseless episodes, run in the same stream so that they fill env slots beside the offspring's
        instead of running alone at the end.

        Args:
            request: The generation's request.

        Returns:
            The offspring's evaluation, the centre's (or None) and the ranks' balance.
        """
        offspring = request.offspring
        p, c, g = offspring.size, request.center_episodes, offspring.generation
        record = self.task.record_mask(offspring.seed, g, p)
        seeds = torch.cat(
            [episode_seeds(offspring.seed, g, torch.arange(p)),
             episode_seeds(offspring.seed, g, torch.arange(c), stream=CENTER_STREAM)]
        )  # fmt: skip
        center = offspring.center

        def params(idx: Tensor, device: torch.device | str | None = None) -> Tensor:
            rows = center.to(device).expand(idx.numel(), -1).clone()
            own = idx < p
            if own.any():
                rows[own.to(rows.device)] = offspring.params(idx[own], device)
            return rows

        jobs = Jobs(p + c, params, seeds, torch.cat([record, torch.zeros(c, dtype=torch.bool)]))
        ev, balance = self.run(jobs, "", g, p)
        measured = ev.select(slice(p, p + c)) if c else None
        return Evaluated(ev.select(slice(0, p)), measured, balance)

    def measure(self, measurement: Measurement) -> Evaluation:
        """A centre's noiseless episodes alone, as a strategy asked (``Measurement``).

        Args:
            measurement: The centre, its seeds and its tag.

        Returns:
            The episodes.
        """
        m = measurement
        seeds = episode_seeds(m.seed, m.generation, torch.arange(m.episodes), stream=CENTER_STREAM)
        rows = m.params.detach().clone()
        jobs = Jobs(m.episodes, lambda idx, device=None: rows.to(device).expand(idx.numel(), -1).clone(),
                    seeds, torch.zeros(m.episodes, dtype=torch.bool))  # fmt: skip
        return self.run(jobs, m.tag, m.generation, 0)[0]

    def run(self, jobs: Jobs, tag: str, generation: int, offspring: int) -> tuple[Evaluation, float]:
        """Every job, evaluated here or across the group; an episode's failure names the generation and,
        for the first ``offspring`` jobs, the offspring (the others are centre episodes).

        Args:
            jobs: The jobs.
            tag: Names the evaluation in the work counter's key ("" for the generation's own).
            generation: The generation, for the counter's key and the messages.
            offspring: How many of the first jobs are offspring.

        Returns:
            (the evaluation of every job, in job order; the ranks' balance, 1 with one rank).

        Raises:
            EvaluationError: A task failed, a rank stalled or fell silent, or a rank's results are not
                allowed.
        """
        try:
            return self._run(jobs, tag, generation)
        except EpisodeError as err:
            job = err.job
            who = f"offspring {job}" if job < offspring else f"centre episode {job - offspring}"
            raise EvaluationError(
                f"{err.source} raised {type(err.cause).__name__}: {err.cause} at generation {generation}, "
                f"{who} (episode seed {err.seed})"
            ) from err

    def _evaluate(self, jobs: Jobs, work, generation: int) -> Evaluation:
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

    def _run(self, jobs: Jobs, tag: str, generation: int) -> tuple[Evaluation, float]:
        ctx = self.context
        if ctx is None or ctx.world == 1:
            parts = [self._evaluate(jobs, LocalWork(jobs.total), generation)]
            check_parts(parts, self.task.bc_dim, generation, ranked=False)
            return assemble(parts, jobs.total), 1.0
        key = f"{ctx.namespace}g{generation}{tag}"  # the work counter's key
        work = StoreWork(ctx.store, key, jobs.total)
        start = time.perf_counter()
        part = self._evaluate(jobs, work, generation)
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
        parts = [p for p, _ in gathered]
        check_parts(parts, self.task.bc_dim, generation, ranked=True)  # before the parts are joined
        seconds = [b for _, b in gathered]
        balance = sum(seconds) / (len(seconds) * max(seconds)) if max(seconds) > 0 else 1.0
        return assemble(parts, jobs.total), balance
