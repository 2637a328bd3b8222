"""The Objective interface: one generation's evaluations -> one score per offspring."""

from __future__ import annotations

from abc import ABC, abstractmethod

from torch import Tensor

from qe.parts import Part


class Objective(Part, ABC):
    """Maps a generation's evaluations to per-offspring scores (P,), higher is better.

    Called as ``obj(fitness=Tensor(P,), bc=Tensor(P, d), **extras)``; ``extras`` holds anything else a
    task reports per offspring (for example ``escaped``), so new objectives can use it. An objective that
    keeps state across generations (an archive) keeps it through the ``qe.parts`` hooks: ``observe`` sees
    each new policy's centre episodes before any of its offspring are scored, ``update`` the generation
    once it is done.
    """

    @abstractmethod
    def __call__(self, *, fitness: Tensor, bc: Tensor, **extras: Tensor) -> Tensor: ...
