"""The Ranker interface: a (P, k) score matrix -> utilities (P,), best highest."""

from __future__ import annotations

from abc import ABC, abstractmethod

from torch import Tensor


class Ranker(ABC):
    """Turns per-offspring scores S (P × k, higher is better) into utilities u (P,).

    Utilities lie in [−0.5, 0.5] with the best offspring highest, except for rankers that pass raw
    weights through on purpose.
    """

    @abstractmethod
    def __call__(self, scores: Tensor) -> Tensor: ...

    @staticmethod
    def _as_matrix(scores: Tensor) -> Tensor:
        if scores.ndim == 1:
            scores = scores[:, None]
        if scores.ndim != 2:
            raise ValueError(f"scores must be (P,) or (P, k), got shape {tuple(scores.shape)}")
        return scores.double()

    def __repr__(self) -> str:
        fields = ", ".join(f"{k}={v!r}" for k, v in vars(self).items())
        return f"{type(self).__name__}({fields})"
