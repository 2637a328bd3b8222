"""The Ranker interface: a (P, k) score matrix -> utilities (P,), best highest."""

from __future__ import annotations

from abc import ABC, abstractmethod

from torch import Tensor

from qe.parts import Part


class Ranker(Part, ABC):
    """Turns per-offspring scores S (P × k, higher is better) into utilities u (P,): ``ranker(scores)``.

    Utilities lie in [−0.5, 0.5] with the best offspring highest, except for rankers that pass raw
    weights through on purpose. ``objectives`` is how many columns k it ranks: (least, most), None for no
    upper bound. A ranker that adapts across generations keeps its state through the ``qe.parts`` hooks.
    """

    objectives: tuple[int, int | None] = (1, 1)

    @abstractmethod
    def __call__(self, scores: Tensor) -> Tensor: ...

    @staticmethod
    def _as_matrix(scores: Tensor) -> Tensor:
        if scores.ndim == 1:
            scores = scores[:, None]
        if scores.ndim != 2:
            raise ValueError(f"scores must be (P,) or (P, k), got shape {tuple(scores.shape)}")
        return scores.double()
