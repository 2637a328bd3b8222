"""Weighted sums of centered ranks (Conti et al. 2018: NSR-ES, and NSRA-ES's adaptive weight)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor

from qe import checks
from qe.evaluation.records import valid_mask
from qe.parts import Generation
from qe.shaping import centered_ranks

from .base import Ranker


class WeightedRanker(Ranker):
    """u = Σ_j w_j · centered_ranks(S_:,j): each objective ranked over the offspring, ranks combined.

    NSR-ES is fitness and novelty at 0.5 each. ``weights`` must be finite and non-negative with a positive
    sum; one weight per objective.

    Args:
        weights: w_j, one per objective, in the order of the method's objectives.
    """

    def __init__(self, weights: Sequence[float] = (0.5, 0.5)) -> None:
        w = torch.as_tensor(list(weights), dtype=torch.float64)
        if w.ndim != 1 or not len(w) or not torch.isfinite(w).all() or (w < 0).any() or w.sum() <= 0:
            raise checks.refuse("weights", list(weights), "finite numbers >= 0 with a positive sum")
        self.weights = w
        self.objectives = (len(w), len(w))

    def __call__(self, scores: Tensor) -> Tensor:
        s = self._as_matrix(scores)
        if s.shape[1] != len(self.weights):
            raise ValueError(f"WeightedRanker has {len(self.weights)} weights, got {s.shape[1]} objectives")
        return centered_ranks(s) @ self.weights

    def __repr__(self) -> str:
        return f"WeightedRanker(weights={self.weights.tolist()})"


class AdaptiveWeightedRanker(Ranker):
    """NSRA-ES (Conti et al. 2018): u = w · ranks(fitness) + (1 − w) · ranks(novelty), w adapted.

    Scores are (fitness, novelty), in that order. w starts at ``initial_weight`` (1: fitness only). After each
    generation the centre's fitness (the mean of its centre episodes) is compared with the best seen: an
    improvement moves w up by ``delta`` (at most 1) and restarts the count; ``patience`` generations in a row
    without one move w down by ``delta`` (at least 0), towards novelty, and restart the count. w, the best
    fitness and the count are the ranker's state (checkpointed). Its config
    (``conf/objective/ranker/adaptive_weighted.yaml``) sets δ and t_max as public NSRA-ES code does.

    Args:
        delta: δ, the step of w, in (0, 1].
        patience: t_max, the generations without improvement before w moves towards novelty, at least 1.
        initial_weight: w's first value, in [0, 1].
    """

    objectives = (2, 2)

    def __init__(self, delta: float = 0.05, patience: int = 10, initial_weight: float = 1.0) -> None:
        if not 0.0 < checks.real("delta", delta) <= 1.0:
            raise checks.refuse("delta", delta, "a number in (0, 1]")
        self.patience = checks.integer("patience", patience, low=1)
        if not 0.0 <= checks.real("initial_weight", initial_weight) <= 1.0:
            raise checks.refuse("initial_weight", initial_weight, "a number in [0, 1]")
        self.delta = float(delta)
        self.weight, self.best, self.stale = float(initial_weight), -math.inf, 0

    def __call__(self, scores: Tensor) -> Tensor:
        s = self._as_matrix(scores)
        if s.shape[1] != 2:
            raise ValueError(f"AdaptiveWeightedRanker ranks (fitness, novelty), got {s.shape[1]} objectives")
        ranks = centered_ranks(s)
        return self.weight * ranks[:, 0] + (1.0 - self.weight) * ranks[:, 1]

    def adapt(self, fitness: float) -> None:
        """One generation's centre fitness: the weight schedule's step.

        Args:
            fitness: the centre's mean fitness over its valid episodes.
        """
        if fitness > self.best:
            self.best, self.stale = fitness, 0
            self.weight = min(1.0, self.weight + self.delta)
            return
        self.stale += 1
        if self.stale >= self.patience:
            self.weight, self.stale = max(0.0, self.weight - self.delta), 0

    def update(self, gen: Generation) -> None:
        """``adapt`` with the mean fitness of the generation's valid centre episodes (none valid: no step).

        Args:
            gen: the generation.
        """
        fitness = gen.center.fitness[valid_mask(gen.center)]
        if fitness.numel():
            self.adapt(float(fitness.double().mean()))

    def metrics(self) -> dict[str, float]:
        """The weight w for the generation's row.

        Returns:
            ``{"fitness_weight": w}``.
        """
        return {"fitness_weight": self.weight}

    def state_dict(self) -> dict:
        """The weight, the best centre fitness seen and the count of generations without improvement.

        Returns:
            ``{"weight", "best", "stale"}``.
        """
        return {"weight": self.weight, "best": self.best, "stale": self.stale}

    def load_state_dict(self, state: dict) -> None:
        """Restores what ``state_dict`` returned.

        Args:
            state: an ``AdaptiveWeightedRanker.state_dict``.
        """
        self.weight, self.best, self.stale = float(state["weight"]), float(state["best"]), int(state["stale"])

    def __repr__(self) -> str:
        return f"AdaptiveWeightedRanker(delta={self.delta}, patience={self.patience}, weight={self.weight})"
