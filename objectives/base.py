"""The Objective interface: one generation's evaluations -> one score per offspring."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

from torch import Tensor

from qe.stateful import SelectionPart

if TYPE_CHECKING:
    from qe.evaluation import Evaluation


class Objective(SelectionPart, ABC):
    """Maps a generation's evaluations to per-offspring scores (P,), higher is better.

    Called as ``obj(fitness=Tensor(P,), bc=Tensor(P, d), **extras)``; ``extras`` holds anything else a
    task reports per offspring (for example ``escaped``), so new objectives can use it.

    An objective that keeps state across generations (an archive) overrides the ``SelectionPart`` hooks
    and ``observe`` (called with a policy's centre episodes when that policy is first measured, before any
    of its offspring are scored); one whose scores depend on the generation overrides ``score``.
    """

    name: str = "objective"

    @abstractmethod
    def __call__(self, *, fitness: Tensor, bc: Tensor, **extras: Tensor) -> Tensor: ...

    def score(self, ev: Evaluation, generation: int) -> Tensor:
        """Scores (P,) of this generation's offspring; by default ``self(fitness, bc, **extras)``."""
        return self(fitness=ev.fitness, bc=ev.bc, **ev.extras)

    def observe(self, center: Evaluation, generation: int) -> None:  # noqa: B027 (a hook)
        """A new policy's centre episodes, measured for generation ``generation`` (stateless objectives
        ignore them)."""
