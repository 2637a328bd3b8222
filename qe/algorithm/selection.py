"""Selection: objectives + ranker, from a generation's evaluations to utilities.

The data path of one generation is evaluation → scores S (P × k, one column per objective) → utilities u
(P,). ``Selection`` is a part (``qe.parts``) made of parts: it hands every hook to its objectives, in
order, then to its ranker, names their metrics after them and composes their states, so an objective or a
ranker that keeps state (a novelty archive, an adaptive weight) keeps it through a resume.

A method may name ``phases``: for each phase a strategy can be in (ME-ES's ``explore`` and ``exploit``),
the objectives whose columns the ranker ranks then. Every objective still scores every generation (a
novelty archive keeps growing in an exploit phase); the phase chooses the columns.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch
from torch import Tensor

from qe.evaluation.records import Evaluation, valid_mask
from qe.objectives import Objective
from qe.parts import Generation, Part, Run, RunEnd

from .rankers.base import Ranker


def objective_count(low: int, high: int | None) -> str:
    """How many objectives a ranker takes, in words: "exactly 1 objective", "at least 2 objectives".

    Args:
        low: the fewest objectives.
        high: the most; None: no bound.

    Returns:
        The phrase.
    """
    if high is None:
        return f"at least {low} objectives"
    if low == high:
        return f"exactly {low} objective{'s' if low != 1 else ''}"
    return f"{low} to {high} objectives"


class Selection(Part):
    """Scores offspring with ``objectives`` (in order) and ranks them with ``ranker``: all of them, or in
    a phase the objectives ``phases`` names for it.

    Args:
        objectives: the method's objectives, name → objective, in the order of the score columns.
        ranker: turns the score columns into utilities.
        phases: for each phase a strategy may be in, the names of the objectives ranked then; None: no phases,
            every objective ranked.

    Raises:
        ValueError: no objectives, a part of the wrong kind, a phase naming unknown or repeated objectives, or
            a number of objectives the ranker does not rank.
    """

    def __init__(
        self,
        objectives: Mapping[str, Objective],
        ranker: Ranker,
        phases: Mapping[str, Sequence[str]] | None = None,
    ) -> None:
        if not objectives:
            raise ValueError("objectives={} is not allowed; it must name at least one objective")
        for name, obj in objectives.items():
            if not isinstance(obj, Objective):
                raise ValueError(
                    f"objectives.{name} is a {type(obj).__name__}, not a qe.objectives.Objective"
                )
        if not isinstance(ranker, Ranker):
            raise ValueError(f"ranker is a {type(ranker).__name__}, not a qe.algorithm.rankers.Ranker")
        self.objectives, self.ranker = dict(objectives), ranker
        self.phases = {str(phase): list(names) for phase, names in (phases or {}).items()}
        for phase, names in self.phases.items():
            unknown = [name for name in names if name not in self.objectives]
            if unknown or not names or len(set(names)) != len(names):
                raise ValueError(
                    f"phases.{phase}={names} is not allowed; it must name distinct objectives of the method "
                    f"{list(self.objectives)}"
                )
        for names in [list(self.objectives)] if not self.phases else self.phases.values():
            low, high = ranker.objectives
            if len(names) < low or (high is not None and len(names) > high):
                wants = objective_count(low, high)
                raise ValueError(f"{type(ranker).__name__} ranks {wants}, got {len(names)}: {names}")

    @property
    def parts(self) -> list[Part]:
        """The objectives, in order, then the ranker: the parts each hook is handed to."""
        return [*self.objectives.values(), self.ranker]

    def scores(self, ev: Evaluation) -> Tensor:
        """S (P × k): one column per objective, in the configured order.

        Args:
            ev: the offspring's episodes.

        Returns:
            A float64 tensor (P, k).
        """
        cols = [obj(fitness=ev.fitness, bc=ev.bc, **ev.extras) for obj in self.objectives.values()]
        return torch.stack([c.double().reshape(-1) for c in cols], dim=1)

    def columns(self, phase: str | None) -> list[int]:
        """Which score columns the ranker ranks in ``phase`` (None: every objective's).

        Args:
            phase: the strategy's phase; None for a method without phases.

        Returns:
            The indices of those columns in ``scores``.

        Raises:
            ValueError: a phase for a method without phases, or none for a method with them, or one it does
                not rank.
        """
        if phase is None:
            if self.phases:
                raise ValueError(f"the method ranks by phase ({list(self.phases)}); its strategy names none")
            return list(range(len(self.objectives)))
        if phase not in self.phases:
            raise ValueError(f"phase {phase!r} is not one the method ranks: {list(self.phases)}")
        names = list(self.objectives)
        return [names.index(name) for name in self.phases[phase]]

    def utilities(self, ev: Evaluation, phase: str | None = None) -> Tensor:
        """u (P,): the valid offspring ranked among themselves (on ``phase``'s objectives); invalid ones
        (non-finite physics) get the lowest utility handed out, so the update moves away from them, and
        no NaN reaches the ranking.

        Args:
            ev: the offspring's episodes.
            phase: the phase that ranks the offspring (``Request.phase``); None: every objective.

        Returns:
            A float64 tensor (P,); zeros where fewer than 2 offspring are valid.
        """
        columns = self.columns(phase)
        valid = valid_mask(ev)
        if bool(valid.all()):
            return self.ranker(self.scores(ev)[:, columns]).double()
        utilities = torch.zeros(ev.fitness.numel(), dtype=torch.float64)
        if int(valid.sum()) >= 2:
            ranked = self.ranker(self.scores(ev.where(valid))[:, columns]).double()
            utilities[valid] = ranked
            utilities[~valid] = ranked.min()
        return utilities

    def start(self, run: Run) -> None:
        """``start`` of each part.

        Args:
            run: the run.
        """
        for part in self.parts:
            part.start(run)

    def observe(self, center: Evaluation, generation: int) -> None:
        """``observe`` of each part.

        Args:
            center: a policy's centre episodes.
            generation: the generation it is measured for.
        """
        for part in self.parts:
            part.observe(center, generation)

    def update(self, gen: Generation) -> None:
        """``update`` of each part.

        Args:
            gen: the generation.
        """
        for part in self.parts:
            part.update(gen)

    def metrics(self) -> dict[str, float]:
        """The parts' logged scalars (an archive's size, an adaptive weight), each under its own name.

        Returns:
            ``{objective name_key: value}`` and ``{ranker_key: value}``.
        """
        out = {
            f"{name}_{key}": value
            for name, obj in self.objectives.items()
            for key, value in obj.metrics().items()
        }
        out.update({f"ranker_{key}": value for key, value in self.ranker.metrics().items()})
        return out

    def finish(self, end: RunEnd) -> None:
        """``finish`` of each part.

        Args:
            end: how the run ended.
        """
        for part in self.parts:
            part.finish(end)

    def state_dict(self) -> dict:
        """The parts' states.

        Returns:
            ``{"objectives": {name: state}, "ranker": state}``.
        """
        return {
            "objectives": {name: obj.state_dict() for name, obj in self.objectives.items()},
            "ranker": self.ranker.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        """Restores each part's state.

        Args:
            state: what ``state_dict`` returned.

        Raises:
            ValueError: the state holds other objectives than the method's.
        """
        if set(state["objectives"]) != set(self.objectives):
            held, ours = sorted(state["objectives"]), sorted(self.objectives)
            raise ValueError(f"the state holds objectives {held}, not {ours}")
        for name, obj in self.objectives.items():
            obj.load_state_dict(state["objectives"][name])
        self.ranker.load_state_dict(state["ranker"])
