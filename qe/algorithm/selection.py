"""Selection: objectives + ranker, from a generation's evaluations to utilities.

The data path of one generation is evaluation → scores S (P × k, one column per objective) → utilities u
(P,). ``Selection`` is a part (``qe.parts``) made of parts: it hands every hook to its objectives, in
order, then to its ranker, names their metrics after them and composes their states, so an objective or a
ranker that keeps state (a novelty archive, an adaptive weight) keeps it through a resume.
"""

from __future__ import annotations

from collections.abc import Mapping

import torch
from torch import Tensor

from objectives import Objective
from qe.evaluation.records import Evaluation, valid_mask
from qe.parts import Generation, Part, Run, RunEnd

from .rankers.base import Ranker


def objective_count(low: int, high: int | None) -> str:
    """How many objectives a ranker takes, in words: "exactly 1 objective", "at least 2 objectives"."""
    if high is None:
        return f"at least {low} objectives"
    if low == high:
        return f"exactly {low} objective{'s' if low != 1 else ''}"
    return f"{low} to {high} objectives"


class Selection(Part):
    """Scores offspring with ``objectives`` (in order) and ranks them with ``ranker``."""

    def __init__(self, objectives: Mapping[str, Objective], ranker: Ranker) -> None:
        if not objectives:
            raise ValueError("objectives={} is not allowed; it must name at least one objective")
        for name, obj in objectives.items():
            if not isinstance(obj, Objective):
                raise ValueError(f"objectives.{name} is a {type(obj).__name__}, not an objectives.Objective")
        if not isinstance(ranker, Ranker):
            raise ValueError(f"ranker is a {type(ranker).__name__}, not a qe.algorithm.rankers.Ranker")
        self.objectives, self.ranker = dict(objectives), ranker
        low, high = ranker.objectives
        k = len(self.objectives)
        if k < low or (high is not None and k > high):
            wants = objective_count(low, high)
            raise ValueError(f"{type(ranker).__name__} ranks {wants}, got {k}: {list(self.objectives)}")

    @property
    def parts(self) -> list[Part]:
        return [*self.objectives.values(), self.ranker]

    def scores(self, ev: Evaluation) -> Tensor:
        """S (P × k): one column per objective, in the configured order."""
        cols = [obj(fitness=ev.fitness, bc=ev.bc, **ev.extras) for obj in self.objectives.values()]
        return torch.stack([c.double().reshape(-1) for c in cols], dim=1)

    def utilities(self, ev: Evaluation) -> Tensor:
        """u (P,): the valid offspring ranked among themselves; invalid ones (non-finite physics) get the
        lowest utility handed out, so the update moves away from them, and no NaN reaches the ranking."""
        valid = valid_mask(ev)
        if bool(valid.all()):
            return self.ranker(self.scores(ev)).double()
        utilities = torch.zeros(ev.fitness.numel(), dtype=torch.float64)
        if int(valid.sum()) >= 2:
            ranked = self.ranker(self.scores(ev.where(valid))).double()
            utilities[valid] = ranked
            utilities[~valid] = ranked.min()
        return utilities

    def start(self, run: Run) -> None:
        for part in self.parts:
            part.start(run)

    def observe(self, center: Evaluation, generation: int) -> None:
        for part in self.parts:
            part.observe(center, generation)

    def update(self, gen: Generation) -> None:
        for part in self.parts:
            part.update(gen)

    def metrics(self) -> dict[str, float]:
        """The parts' logged scalars (an archive's size, an adaptive weight), each under its own name."""
        out = {
            f"{name}_{key}": value
            for name, obj in self.objectives.items()
            for key, value in obj.metrics().items()
        }
        out.update({f"ranker_{key}": value for key, value in self.ranker.metrics().items()})
        return out

    def finish(self, end: RunEnd) -> None:
        for part in self.parts:
            part.finish(end)

    def state_dict(self) -> dict:
        return {
            "objectives": {name: obj.state_dict() for name, obj in self.objectives.items()},
            "ranker": self.ranker.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        if set(state["objectives"]) != set(self.objectives):
            held, ours = sorted(state["objectives"]), sorted(self.objectives)
            raise ValueError(f"the state holds objectives {held}, not {ours}")
        for name, obj in self.objectives.items():
            obj.load_state_dict(state["objectives"][name])
        self.ranker.load_state_dict(state["ranker"])
