"""The Objective interface: one generation's evaluations -> one score per offspring."""

from __future__ import annotations

from abc import ABC, abstractmethod

from torch import Tensor


class Objective(ABC):
    """Maps a generation's evaluations to per-offspring scores (P,), higher is better.

    Called as ``obj(fitness=Tensor(P,), bc=Tensor(P, d), **extras)``; ``extras`` holds anything else a
    task reports per offspring (for example ``escaped``), so new objectives can use it.
    """

    name: str = "objective"

    @abstractmethod
    def __call__(self, *, fitness: Tensor, bc: Tensor, **extras: Tensor) -> Tensor: ...

    def __repr__(self) -> str:
        fields = ", ".join(f"{k}={v!r}" for k, v in vars(self).items())
        return f"{type(self).__name__}({fields})"
