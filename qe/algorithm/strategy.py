"""The Strategy interface: the generation as a protocol of pure methods over the strategy's state.

A strategy owns the search distribution and everything that moves it: the centre (or centres) μ, the
optimizer, and how each generation's parent is chosen. It never runs an episode; it says what it wants
measured and is given the evaluations. The trainer's loop is, for any strategy (``qe.run.trainer``),

    measured = evaluate(strategy.measurements(g));  strategy.measured(those, measured)
    request = strategy.ask(g) → evaluate(request) → u = selection.utilities(...)
    g_t = strategy.tell(request, u, evaluation)
    ... the selection's and the task's updates; then generation g + 1's measurements (a stepped centre)

so a strategy is unit-tested with evaluations made by hand, no task and no process. ``measurements`` names
the centres a strategy must know before it can draw (an agent's centre, whose novelty chooses the next
parent; a new policy offered to an archive); a centre measured beside its own offspring (OpenES's μ) is
part of the request instead. A new strategy (an archive of policies choosing each generation's parent, as
MAP-Elites does) is one subclass and one YAML in ``conf/strategy/``: ``qe.run.build`` gives its constructor
the ``Sampling``, the optimizer factory and the task's initial parameters, and, for each name in
``objective_arguments``, the objective of that name from the method's ``objectives``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, ClassVar

from torch import Tensor

from qe.evaluation.records import Evaluation
from qe.parts import Part

from .es import Measurement, Request, Sampling

if TYPE_CHECKING:
    from ribs.archives import ArchiveBase


class Strategy(Part, ABC):
    """``ask`` a generation's offspring; ``tell`` turns their utilities into a step of the searched centre.

    A subclass sets ``sampling`` (the ``Sampling`` it draws with) in its constructor.
    """

    #: Constructor arguments whose config value names an objective; the builder passes the objective.
    objective_arguments: ClassVar[tuple[str, ...]] = ()
    #: The phases its offspring may be in (``Request.phase``): the method's ``phases`` must rank each.
    phases: tuple[str, ...] = ()
    #: The archive over the BC it keeps, if any (ME-ES's grid): its dimensions are checked against the task's.
    archive: ArchiveBase | None = None
    sampling: Sampling

    @classmethod
    def centers_kept(cls, settings: dict) -> int:
        """How many centres (each with an optimizer state) a strategy of these settings keeps, for the memory
        estimate made before it is built.

        Args:
            settings: the strategy's own settings (its config node, as a dict).

        Returns:
            1 here.
        """
        return 1

    def measurements(self, generation: int) -> list[Measurement]:
        """The centres to measure before ``ask(generation)`` (and, after a ``tell``, the stepped centre,
        seeded as the next generation's); none here.

        Args:
            generation: the generation whose centre-episode seeds they use.

        Returns:
            The measurements wanted, in the order ``measured`` is given their episodes.
        """
        return []

    def measured(self, measurements: list[Measurement], evaluations: list[Evaluation]) -> None:  # noqa: B027
        """The episodes of what ``measurements`` asked for, in its order (a hook: nothing here).

        Args:
            measurements: what ``measurements`` returned.
            evaluations: each one's episodes.
        """

    @abstractmethod
    def ask(self, generation: int) -> Request:
        """Generation ``generation``'s request, a pure function of the run's seed and the state.

        Args:
            generation: the generation's number, from 0.

        Returns:
            The offspring and how their centre is measured (``Request``).
        """

    @abstractmethod
    def tell(self, request: Request, utilities: Tensor, evaluation: Evaluation) -> Tensor:
        """Step the centre the offspring were drawn around; returns the gradient g it ascended.

        Args:
            request: what ``ask`` returned for this generation.
            utilities: the ranker's u, a (P,) tensor.
            evaluation: the offspring's episodes, one row per offspring.

        Returns:
            g, the (D,) ascent direction the centre was stepped along.
        """

    @property
    @abstractmethod
    def center(self) -> Tensor:
        """The policy that represents the search now (the one to show, render or deploy)."""
