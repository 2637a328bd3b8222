"""Single-objective utilities: centered ranks (ES, E-ES) or the raw scores (E-ES MaxEnt weights)."""

from __future__ import annotations

from torch import Tensor

from qe import checks
from qe.shaping import centered_ranks

from .base import Ranker

MODES = ("centered_ranks", "raw")


class ScalarRanker(Ranker):
    """u = centered_ranks(S) over all P offspring jointly, or u = S in ``raw`` mode (k must be 1).

    Args:
        mode: ``centered_ranks`` or ``raw``.
    """

    def __init__(self, mode: str = "centered_ranks") -> None:
        self.mode = checks.choice("mode", mode, MODES)

    def __call__(self, scores: Tensor) -> Tensor:
        s = self._as_matrix(scores)
        if s.shape[1] != 1:
            raise ValueError(
                f"ScalarRanker needs exactly one objective, got {s.shape[1]}; use NSGA2Ranker for several"
            )
        s = s[:, 0]
        return s.clone() if self.mode == "raw" else centered_ranks(s)
