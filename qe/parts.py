"""The one protocol every part of a run follows: the strategy, the task, each objective, the ranker, the
logger.

A part may keep state across generations; whoever keeps it owns it, saves it (``state_dict``) and loads
it (``load_state_dict``), and the trainer's checkpoint is composed of the parts' states. The trainer calls
the same hooks on every part, all no-ops here, so a part overrides only those it needs:

- ``start(run)``: once per process, before its first generation (after ``load_state_dict`` on resume);
  ``run`` says where the run is.
- ``observe(center, generation)``: a policy's centre episodes, when that policy is first measured and
  before any of its offspring are scored (a novelty archive takes the policy's BC here).
- ``update(gen)``: after generation ``gen.index``'s ``tell``, with everything the generation produced; the
  logger's comes last, once the generation's metrics row is made.
- ``metrics()``: scalars for the generation's row, read after ``update``.
- ``finish(end)``: once, when the run ends.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from torch import Tensor

    from qe.algorithm.es import Offspring
    from qe.evaluation.records import Evaluation


@dataclass
class Run:
    """What a part learns of the run it is in, at ``start``.

    Args:
        dir: the run directory; None for a run that writes nothing.
        config: the run's resolved config, as a plain dict.
        is_main: whether this process writes the outputs (rank 0).
        geometry: what the task draws on plots (``Task.geometry``); None where it draws nothing.
    """

    dir: Path | None  # the run directory (None: a run that writes nothing)
    config: dict  # the resolved config
    is_main: bool  # this process writes the outputs (rank 0)
    geometry: dict | None = None  # what the task draws on plots (``Task.geometry``)


@dataclass
class Generation:
    """One generation as its parts see it in ``update``.

    ``evaluation`` holds the offspring's episodes, ``center`` the episodes of the centre they were drawn
    around, ``utilities`` the ranker's u (P,), ``gradient`` the strategy's step direction, ``row`` the
    metrics row (set before the logger's ``update``), ``snapshot`` whether the run keeps this
    generation's population and ``images`` what a part drew of it in the run directory (key → path),
    which the logger records.

    Args:
        index: the generation's number, from 0.
        offspring: the population drawn around the centre (``Offspring``).
        evaluation: the offspring's episodes, one row per offspring.
        center: the episodes of the centre the offspring were drawn around.
        utilities: the ranker's u, a (P,) tensor; None until the ranker has run.
        gradient: the strategy's step direction, a (D,) tensor; None until the strategy's ``tell``.
        row: the generation's metrics row, filled before the logger's ``update``.
        snapshot: whether the run keeps this generation's population.
        images: what a part drew of the generation in the run directory, key → path.
    """

    index: int
    offspring: Offspring
    evaluation: Evaluation
    center: Evaluation
    utilities: Tensor | None = None
    gradient: Tensor | None = None
    row: dict = field(default_factory=dict)
    snapshot: bool = False
    images: dict[str, Path] = field(default_factory=dict)


@dataclass
class RunEnd:
    """How the run ended, for ``finish``: its exit code (0: finished), the last generation run, the
    final checkpoint and the images it wrote at the end (key → path).

    Args:
        exit_code: the run's exit code; 0 when it finished.
        generation: the last generation run.
        checkpoint: the final checkpoint; None where none was written.
        images: the images written at the end, key → path.
    """

    exit_code: int
    generation: int
    checkpoint: Path | None = None
    images: dict[str, Path] = field(default_factory=dict)


class Part:
    """The hooks and state of a part of a run (module docstring); every method is a no-op here."""

    def start(self, run: Run) -> None:  # noqa: B027 (a hook)
        """Once per process, before its first generation.

        Args:
            run: where the run is and what it offers (``Run``).
        """

    def observe(self, center: Evaluation, generation: int) -> None:  # noqa: B027 (a hook)
        """A policy's centre episodes, when the policy is first measured (for ``generation``).

        Args:
            center: the policy's centre episodes.
            generation: the generation the policy is measured for.
        """

    def update(self, gen: Generation) -> None:  # noqa: B027 (a hook)
        """After generation ``gen.index``'s ``tell``.

        Args:
            gen: everything the generation produced (``Generation``).
        """

    def metrics(self) -> dict[str, Any]:
        """Scalars for the generation's row, read after ``update``.

        Returns:
            {name: scalar} for the row; empty here.
        """
        return {}

    def finish(self, end: RunEnd) -> None:  # noqa: B027 (a hook)
        """Once, when the run ends.

        Args:
            end: how the run ended (``RunEnd``).
        """

    def state_dict(self) -> dict:
        """The part's state, for the checkpoint: what ``load_state_dict`` restores. A part that keeps none
        returns ``{}``.

        Returns:
            The state, a dict of plain values and tensors; empty here.
        """
        return {}

    def load_state_dict(self, state: dict) -> None:
        """Restores the state ``state_dict`` returned, on resume, before ``start``.

        Args:
            state: a ``state_dict`` of this part.

        Raises:
            ValueError: ``state`` is not empty, for a part that keeps no state.
        """
        if state:
            raise ValueError(f"{type(self).__name__} keeps no state, got {sorted(state)}")

    def __repr__(self) -> str:
        fields = ", ".join(f"{k}={v!r}" for k, v in vars(self).items() if not k.startswith("_"))
        return f"{type(self).__name__}({fields})"
