"""Pareto utilities (QE-ES): NSGA-II fronts from pymoo, then crowding distance inside each front."""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from qe import checks

from .base import Ranker

NORMALIZATIONS = ("population", "front")


def pareto_fronts(scores: np.ndarray) -> np.ndarray:
    """Front index (0 = non-dominated) of each row of ``scores`` under maximisation, via pymoo.

    Args:
        scores: a (P, k) array, higher better in every column.

    Returns:
        An int64 array (P,) of front indices.
    """
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting  # here: workers never sort

    fronts = NonDominatedSorting().do(-scores)
    rank = np.empty(scores.shape[0], dtype=np.int64)
    for i, front in enumerate(fronts):
        rank[front] = i
    return rank


def crowding_distance(scores: np.ndarray, front: np.ndarray, normalization: str) -> np.ndarray:
    """NSGA-II crowding distance of every point within its own front.

    Per objective, a front's points are sorted by value (ties by index); the two ends get ∞ and the
    others the gap between their neighbours, divided by the objective's range over the whole
    population (the QE-ES code) or over the front (textbook NSGA-II); a zero range contributes 0.

    Args:
        scores: a (P, k) array of the objectives.
        front: each point's front index, a (P,) array (``pareto_fronts``).
        normalization: the range each objective's gaps are divided by: ``population`` or ``front``.

    Returns:
        A float array (P,), ∞ at each front's ends in any objective.
    """
    p, k = scores.shape
    idx = np.arange(p)
    dist = np.zeros(p)
    for m in range(k):
        v = scores[:, m]
        order = np.lexsort((idx, v, front))
        vs, fs = v[order], front[order]
        first = np.r_[True, fs[1:] != fs[:-1]]
        last = np.r_[fs[1:] != fs[:-1], True]
        if normalization == "population":
            span = np.full(p, v.max() - v.min())
        else:
            lo = np.minimum.reduceat(vs, np.flatnonzero(first))
            hi = np.maximum.reduceat(vs, np.flatnonzero(first))
            span = (hi - lo)[np.cumsum(first) - 1]
        gap = np.zeros(p)
        inner = ~(first | last)
        gap[inner] = vs[2:][inner[1:-1]] - vs[:-2][inner[1:-1]]
        with np.errstate(invalid="ignore", divide="ignore"):
            contrib = np.where(span > 0, gap / np.where(span > 0, span, 1.0), 0.0)
        contrib[first | last] = np.inf
        dist[order] += contrib
    return dist


class NSGA2Ranker(Ranker):
    """Order by front ascending, then crowding distance descending, then index; u = linspace(+0.5, −0.5).

    Each offspring (both mirrors) is its own point. ``normalization`` chooses the range that crowding
    distances are divided by: ``population`` (the QE-ES code's, as the configs set it) or ``front``
    (textbook NSGA-II). ``crowding=False`` orders each front by index alone (an ablation: what the
    fronts decide without the crowding order inside them).

    Args:
        normalization: ``population`` or ``front``.
        crowding: whether a front is ordered by crowding distance (False: by index alone).
    """

    objectives = (2, None)

    def __init__(self, normalization: str = "population", crowding: bool = True) -> None:
        self.normalization = checks.choice("normalization", normalization, NORMALIZATIONS)
        self.crowding = checks.boolean("crowding", crowding)

    def order(self, scores: Tensor) -> np.ndarray:
        """Offspring indices from best to worst.

        Args:
            scores: S, a (P, k) tensor with k ≥ 2.

        Returns:
            An int64 array (P,), a permutation of 0..P − 1.

        Raises:
            ValueError: ``scores`` has fewer than 2 columns.
        """
        s = self._as_matrix(scores).numpy()
        if s.shape[1] < 2:
            raise ValueError(
                f"NSGA2Ranker needs at least 2 objectives, got {s.shape[1]}; use ScalarRanker for one"
            )
        front = pareto_fronts(s)
        if not self.crowding:
            return np.lexsort((np.arange(s.shape[0]), front))
        crowd = crowding_distance(s, front, self.normalization)
        return np.lexsort((np.arange(s.shape[0]), -crowd, front))

    def __call__(self, scores: Tensor) -> Tensor:
        order = self.order(scores)
        u = torch.empty(len(order), dtype=torch.float64)
        u[torch.from_numpy(order)] = torch.linspace(0.5, -0.5, len(order), dtype=torch.float64)
        return u
