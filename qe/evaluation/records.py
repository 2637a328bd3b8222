"""What flows between the trainer and a task: jobs (parameter vectors with their episode seeds) and
their evaluations, plus assembling the parts that ranks or batches return into one, in job order."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import torch
from torch import Tensor


class EpisodeError(RuntimeError):
    """A task's env (or function) raised while evaluating job ``job`` (episode seed ``seed``).

    Args:
        source: what raised, in words (the env's or function's name).
        job: the job's index.
        seed: the episode's seed; None where the job has none.
        cause: the exception raised.
    """

    def __init__(self, source: str, job: int, seed: int | None, cause: BaseException) -> None:
        self.source, self.job, self.seed, self.cause = source, job, seed, cause
        super().__init__(f"{source} raised {type(cause).__name__}: {cause} (job {job}, episode seed {seed})")


class SlotError(RuntimeError):
    """Raised by a batched env when the env of slot ``slot`` raised ``cause``.

    Args:
        slot: the slot's index in the batch.
        cause: the exception its env raised.
    """

    def __init__(self, slot: int, cause: BaseException) -> None:
        self.slot, self.cause = slot, cause
        super().__init__(f"slot {slot}: {type(cause).__name__}: {cause}")


@dataclass
class Jobs:
    """``total`` parameter vectors to evaluate: ``params(indices)`` materialises rows on demand; job i's
    episode is seeded with ``seeds[i]`` and records its observations if ``record[i]``.

    Args:
        total: the number of jobs n.
        params: ``params(indices)`` returns the parameter vectors of those jobs, a (k, D) tensor;
            ``params(indices, device)`` builds them on that device (what ``DeviceEpisodes`` asks; the
            trainer's jobs offer it, bit for bit the rows built on the CPU).
        seeds: the episode seeds, an int64 tensor (n,).
        record: whether each job's episode records its observations, a bool tensor (n,).
    """

    total: int
    params: Callable[[Tensor], Tensor]
    seeds: Tensor
    record: Tensor


@dataclass
class Evaluation:
    """Results for the jobs ``indices``: fitness (n,), BC (n, d), per-job extras, env steps, and the
    observation sums of the recorded episodes among them (``obs_index`` (r,), ``obs_sum``/``obs_sumsq``
    (r, o), ``obs_count`` (r,)), kept per episode so that every split of the work sums them alike.

    Args:
        indices: the jobs' indices, an int64 tensor (n,).
        fitness: each job's return, a (n,) tensor.
        bc: each job's behaviour characterisation, a (n, d) tensor.
        extras: further per-job values, name → (n,) tensor (``episode_length``, ``invalid``, a task's own).
        steps: the env steps the jobs took.
        obs_index: the jobs whose episodes were recorded, an int64 tensor (r,); None: none.
        obs_sum: Σ obs of each recorded episode, (r, o).
        obs_sumsq: Σ obs² of each recorded episode, (r, o).
        obs_count: the observations of each recorded episode, (r,).
    """

    indices: Tensor
    fitness: Tensor
    bc: Tensor
    extras: dict[str, Tensor] = field(default_factory=dict)
    steps: int = 0
    obs_index: Tensor | None = None
    obs_sum: Tensor | None = None
    obs_sumsq: Tensor | None = None
    obs_count: Tensor | None = None

    def select(self, rows: slice) -> Evaluation:
        """The jobs in ``rows`` of an assembled evaluation, renumbered from 0.

        Args:
            rows: a slice of the jobs 0..n − 1 (with a ``stop``).

        Returns:
            The evaluation of those jobs, its steps counted from their ``episode_length``.
        """
        start = rows.start or 0
        extras = {k: v[rows] for k, v in self.extras.items()}
        lengths = extras.get("episode_length")
        keep = None if self.obs_index is None else (self.obs_index >= start) & (self.obs_index < rows.stop)
        return Evaluation(
            indices=self.indices[rows] - start,
            fitness=self.fitness[rows],
            bc=self.bc[rows],
            extras=extras,
            steps=int(lengths.sum()) if lengths is not None else 0,
            obs_index=None if keep is None else self.obs_index[keep] - start,
            obs_sum=None if keep is None else self.obs_sum[keep],
            obs_sumsq=None if keep is None else self.obs_sumsq[keep],
            obs_count=None if keep is None else self.obs_count[keep],
        )

    def outcomes(self) -> dict:
        """Fitness, BC and extras: what a strategy keeps of a measured centre in its checkpoint.

        Returns:
            ``{"fitness", "bc", "extras"}``.
        """
        return {"fitness": self.fitness, "bc": self.bc, "extras": dict(self.extras)}

    @classmethod
    def from_outcomes(cls, saved: dict) -> Evaluation:
        """The evaluation ``outcomes`` kept, its jobs numbered from 0.

        Args:
            saved: what ``outcomes`` returned.

        Returns:
            An evaluation of those jobs without steps or observation sums.
        """
        n = saved["fitness"].numel()
        return cls(torch.arange(n), saved["fitness"], saved["bc"], dict(saved["extras"]))

    def where(self, mask: Tensor) -> Evaluation:
        """The jobs in boolean ``mask``: fitness, BC and extras only (what objectives score).

        Args:
            mask: a bool tensor (n,).

        Returns:
            The evaluation of the jobs where ``mask`` is True.
        """
        extras = {k: v[mask] for k, v in self.extras.items()}
        return Evaluation(
            indices=self.indices[mask], fitness=self.fitness[mask], bc=self.bc[mask], extras=extras
        )

    def obs_totals(self) -> tuple[Tensor, Tensor, float] | None:
        """(Σ obs, Σ obs², count) over the recorded episodes, summed in job order.

        Returns:
            (Σ obs (o,), Σ obs² (o,), count), or None where no episode was recorded.
        """
        if self.obs_index is None or self.obs_index.numel() == 0:
            return None
        order = torch.argsort(self.obs_index)
        total, total_sq = torch.zeros_like(self.obs_sum[0]), torch.zeros_like(self.obs_sumsq[0])
        for i in order.tolist():
            total += self.obs_sum[i]
            total_sq += self.obs_sumsq[i]
        return total, total_sq, float(self.obs_count.sum())


EMPTY = Evaluation(indices=torch.zeros(0, dtype=torch.int64), fitness=torch.zeros(0), bc=torch.zeros(0, 2))


def concat(parts: list[Evaluation]) -> Evaluation:
    """The parts one after another, indices as they are (empty parts dropped).

    Args:
        parts: the evaluations, in order.

    Returns:
        One evaluation; an empty one where every part is empty.
    """
    parts = [p for p in parts if p.indices.numel()]
    if not parts:
        return EMPTY
    obs = [p for p in parts if p.obs_index is not None and p.obs_index.numel()]
    cat = torch.cat
    return Evaluation(
        indices=cat([p.indices for p in parts]),
        fitness=cat([p.fitness for p in parts]),
        bc=cat([p.bc for p in parts]),
        extras={k: cat([p.extras[k] for p in parts]) for k in parts[0].extras},
        steps=sum(p.steps for p in parts),
        obs_index=cat([p.obs_index for p in obs]) if obs else None,
        obs_sum=cat([p.obs_sum for p in obs]) if obs else None,
        obs_sumsq=cat([p.obs_sumsq for p in obs]) if obs else None,
        obs_count=cat([p.obs_count for p in obs]) if obs else None,
    )


def assemble(parts: list[Evaluation], total: int) -> Evaluation:
    """One Evaluation over jobs 0..total−1, in job order, from the parts that ranks (or batches) produced.

    Args:
        parts: the evaluations, which together cover each job once.
        total: the number of jobs.

    Returns:
        The evaluation of jobs 0..total − 1; the observation sums stay in their parts' order (``obs_totals``
            sums them in job order).

    Raises:
        RuntimeError: the parts do not cover each of the jobs exactly once.
    """
    ev = concat(parts)
    if ev.indices.numel() != total or not torch.equal(torch.sort(ev.indices).values, torch.arange(total)):
        raise RuntimeError(
            f"evaluations cover {ev.indices.numel()} jobs, expected each of 0..{total - 1} once"
        )
    order = torch.argsort(ev.indices)
    return Evaluation(
        indices=torch.arange(total),
        fitness=ev.fitness[order],
        bc=ev.bc[order],
        extras={k: v[order] for k, v in ev.extras.items()},
        steps=ev.steps,
        obs_index=ev.obs_index,
        obs_sum=ev.obs_sum,
        obs_sumsq=ev.obs_sumsq,
        obs_count=ev.obs_count,
    )


def valid_mask(ev: Evaluation) -> Tensor:
    """Offspring whose episode stayed finite (tasks flag the others as ``invalid``).

    Args:
        ev: an evaluation.

    Returns:
        A bool tensor (n,), True where the episode is valid.
    """
    invalid = ev.extras.get("invalid")
    return torch.ones(ev.fitness.numel(), dtype=torch.bool) if invalid is None else ~invalid.bool()
