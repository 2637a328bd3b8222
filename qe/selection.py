"""Selection: objectives + ranker, from a generation's evaluations to utilities, and their state.

The data path of one generation is evaluation → scores S (P × k, one column per objective) → utilities u
(P,). ``Selection`` is the one place that state lives across generations on this path: an objective or
ranker that keeps any (a novelty archive, an adaptive weight) returns it from ``state_dict``, gets it back
from ``load_state_dict``, sees each new policy's centre episodes before its offspring are scored
(``observe``) and updates after the generation's ES step (``update``). The trainer's checkpoint holds
``Selection.state_dict()``, so such state survives a resume.
"""

from __future__ import annotations

from collections.abc import Mapping

import torch
from torch import Tensor

from objectives import Objective

from .evaluation import Evaluation, valid_mask
from .rankers import Ranker


def objective_count(low: int, high: int | None) -> str:
    """How many objectives a ranker takes, in words: "exactly 1 objective", "at least 2 objectives"."""
    if high is None:
        return f"at least {low} objectives"
    if low == high:
        return f"exactly {low} objective{'s' if low != 1 else ''}"
    return f"{low} to {high} objectives"


class Selection:
    """Scores offspring with ``objectives`` (in order) and ranks them with ``ranker``."""

    def __init__(self, objectives: Mapping[str, Objective], ranker: Ranker) -> None:
        self.objectives, self.ranker = dict(objectives), ranker
        low, high = ranker.objectives
        k = len(self.objectives)
        if k < low or (high is not None and k > high):
            wants = objective_count(low, high)
            raise ValueError(f"{type(ranker).__name__} ranks {wants}, got {k}: {list(self.objectives)}")

    def scores(self, ev: Evaluation, generation: int) -> Tensor:
        """S (P × k): one column per objective, in the configured order."""
        cols = [obj.score(ev, generation) for obj in self.objectives.values()]
        return torch.stack([c.double().reshape(-1) for c in cols], dim=1)

    def utilities(self, ev: Evaluation, generation: int) -> Tensor:
        """u (P,): the valid offspring ranked among themselves; invalid ones (non-finite physics) get the
        lowest utility handed out, so the update moves away from them, and no NaN reaches the ranking."""
        valid = valid_mask(ev)
        if bool(valid.all()):
            return self.ranker.rank(self.scores(ev, generation), generation).double()
        utilities = torch.zeros(ev.fitness.numel(), dtype=torch.float64)
        if int(valid.sum()) >= 2:
            ranked = self.ranker.rank(self.scores(ev.where(valid), generation), generation).double()
            utilities[valid] = ranked
            utilities[~valid] = ranked.min()
        return utilities

    def observe(self, center: Evaluation, generation: int) -> None:
        """A new policy's centre episodes, when it is first measured and before any of its offspring are
        scored: the generation's centre with one agent, each agent's initial and updated centre with a
        meta-population (a novelty archive takes the policy's BC here)."""
        for obj in self.objectives.values():
            obj.observe(center, generation)

    def metrics(self) -> dict[str, float]:
        """The parts' logged scalars (an archive's size, an adaptive weight), each under its own name."""
        out = {
            f"{name}_{key}": value
            for name, obj in self.objectives.items()
            for key, value in obj.metrics().items()
        }
        out.update({f"ranker_{key}": value for key, value in self.ranker.metrics().items()})
        return out

    def update(self, ev: Evaluation, center: Evaluation, generation: int) -> None:
        """After generation ``generation``'s ES step: every part updates its state (default: none)."""
        for obj in self.objectives.values():
            obj.update(ev, center, generation)
        self.ranker.update(ev, center, generation)

    def describe(self) -> dict:
        """What the method is: the class of each objective and of the ranker (a resume compares it)."""
        return {
            "objectives": {name: _qualified(obj) for name, obj in self.objectives.items()},
            "ranker": _qualified(self.ranker),
        }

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


def _qualified(obj: object) -> str:
    return f"{type(obj).__module__}.{type(obj).__qualname__}"
