"""Task fitness F_i as an objective (plain ES, and QE-ES's quality axis)."""

from __future__ import annotations

from torch import Tensor

from .base import Objective


class Fitness(Objective):
    """Score = F_i, the task's fitness of offspring i."""

    def __call__(self, *, fitness: Tensor, bc: Tensor, **extras: Tensor) -> Tensor:
        return fitness.double()
