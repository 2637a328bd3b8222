"""The Task interface: jobs (parameter vectors with their episode seeds) in, evaluations out."""

from __future__ import annotations

from abc import ABC, abstractmethod

import torch
from torch import Tensor

from qe.evaluation import Evaluation, Jobs
from qe.obs_norm import ObsNormalizer


class Task(ABC):
    """A problem the ES optimises: how many parameters, where to start, how to evaluate jobs."""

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
    def evaluate(self, jobs: Jobs, work, obs_norm: ObsNormalizer | None) -> Evaluation:
        """Evaluate the jobs that ``work.take`` hands this process (obs statistics frozen meanwhile)."""
