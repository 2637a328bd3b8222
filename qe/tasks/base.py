"""The Task interface: parameter vectors in, one generation's evaluations (fitness, BC, extras) out."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import torch
from torch import Tensor

from qe.es import Offspring
from qe.noise import NoiseTable
from qe.obs_norm import ObsNormalizer


@dataclass
class Evaluation:
    """What a task reports for P parameter vectors: fitness (P,), BC (P, d), per-offspring extras,
    env steps spent, and the observation sums of recorded episodes (for the running statistics)."""

    fitness: Tensor
    bc: Tensor
    extras: dict[str, Tensor] = field(default_factory=dict)
    steps: int = 0
    obs_sum: Tensor | None = None
    obs_sumsq: Tensor | None = None
    obs_count: int = 0


class Task(ABC):
    """A problem the ES optimises: how many parameters, where to start, how to evaluate offspring."""

    #: Observation size when the task normalises observations (an env task), else None.
    obs_dim: int | None = None
    #: Walls to draw on plots, as (n, 4) boxes [x_lo, x_hi, y_lo, y_hi], if the task has any.
    walls: Tensor | None = None

    @property
    @abstractmethod
    def num_params(self) -> int: ...

    @abstractmethod
    def init_params(self, generator: torch.Generator) -> Tensor:
        """θ0, the initial centre μ."""

    @abstractmethod
    def evaluate(
        self,
        offspring: Offspring,
        noise: NoiseTable,
        seed: int,
        generation: int,
        obs_norm: ObsNormalizer | None,
    ) -> Evaluation:
        """Evaluate every offspring of one generation (obs statistics frozen for the generation)."""

    @abstractmethod
    def evaluate_center(
        self, center: Tensor, seed: int, generation: int, episodes: int, obs_norm: ObsNormalizer | None
    ) -> Evaluation:
        """Evaluate the noiseless centre μ over ``episodes`` episodes (for logging only)."""
