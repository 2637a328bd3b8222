"""The Task interface: jobs (parameter vectors with their episode seeds) in, evaluations out."""

from __future__ import annotations

from abc import ABC, abstractmethod

import torch
from torch import Tensor

from qe.evaluation.records import Evaluation, Jobs
from qe.parts import Part


class Task(Part, ABC):
    """A problem the ES optimises: how many parameters, where to start, how to evaluate jobs.

    A task that keeps state across generations (an env task's observation statistics) owns it: it says
    which episodes record what it needs (``record_mask``), folds a generation's evaluations in
    (``update``, after the generation, on every rank alike) and saves it (``state_dict``).
    """

    #: Observation size when the task normalises observations (an env task), else None.
    obs_dim: int | None = None
    #: The most env steps one episode takes (None: the task has no env steps, as a function task).
    episode_steps: int | None = None
    #: Env steps per second this process measured at start-up, if it did (``qe.run.budget``).
    steps_per_s: float | None = None
    #: The BC's dimension, where the task knows it before any episode (an archive over it is checked).
    bc_dim: int | None = None

    @property
    @abstractmethod
    def num_params(self) -> int:
        """D, the number of parameters of a policy (or of the function's input)."""

    @abstractmethod
    def init_params(self, generator: torch.Generator) -> Tensor:
        """θ0, the initial centre μ.

        Args:
            generator: the RNG θ0 is drawn from (``qe.seeding.generator`` on the init stream).

        Returns:
            θ0, a (D,) tensor.
        """

    @abstractmethod
    def evaluate(self, jobs: Jobs, work) -> Evaluation:
        """Evaluate the jobs that ``work.take`` hands this process (the task's state frozen meanwhile).

        Args:
            jobs: the generation's jobs.
            work (LocalWork | StoreWork): hands out the job indices this process evaluates (``LocalWork`` or
                ``StoreWork``): ``work.take(n)``.

        Returns:
            The evaluation of the jobs this process took, in any order (``assemble`` orders them).
        """

    def record_mask(self, seed: int, generation: int, population: int) -> Tensor:
        """Which offspring's episodes record observations this generation (default: none).

        Args:
            seed: the run's seed.
            generation: the generation's number.
            population: the number of offspring P.

        Returns:
            A bool tensor (P,), the same on every rank.
        """
        return torch.zeros(population, dtype=torch.bool)

    def geometry(self) -> dict | None:
        """What the task draws on its BC plots, as plain data, or None: ``{"boxes": [[x_lo, x_hi, y_lo,
        y_hi], ...]}`` (a trap's walls seen from above). Kept in the run directory, so a figure of a
        finished run draws it without building the task.

        Returns:
            The plain data, or None where the task draws nothing.
        """
        return None

    #: what ``memory_bytes`` counts, and the settings that lower it, as ``qe.run.budget`` names them
    memory_items: tuple[str, str] = ("the task's evaluation", "the task's settings")

    def memory_bytes(self) -> int:
        """About how many bytes the task's evaluation holds in one process (``qe.run.budget``).

        Returns:
            The bytes; 0 here.
        """
        return 0
