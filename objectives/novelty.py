"""Novelty (Conti et al. 2018, NS-ES): how far a BC lies from the behaviours an archive has seen."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch
from scipy.spatial import cKDTree
from torch import Tensor

from qe import checks

from .base import Objective

if TYPE_CHECKING:
    from qe.evaluation.records import Evaluation
    from qe.parts import Generation

ARCHIVE_RULES = ("center", "offspring", "none")
DISTANCES = ("plain", "squared")


class Novelty(Objective):
    """N(BC_i) = mean Euclidean distance from BC_i to its k nearest archive entries (k = min(k, N)); zeros
    for an empty archive. ``distance: squared`` averages the squared distances instead, as ME-ES's code
    does (Conti et al.'s and QDax's are plain).

    The archive is this objective's state (checkpointed). ``archive_add`` decides what joins it:
    ``center`` (Conti et al.'s, as the configs set it) the BC of each new policy (the mean of its centre
    episodes' BCs) when it is first measured: θ_t before its offspring are scored, and with a
    meta-population each agent's initial and updated centre, as Conti et al.'s code and the QE authors'
    later code do; ``offspring`` every offspring's BC after the generation; ``none`` nothing (``add`` by
    hand).
    The k-nearest search is scipy's exact k-d tree (``cKDTree``): ``python -m qe.bench novelty`` measures
    it against chunked ``torch.cdist`` + ``topk`` at paper scale.

    Args:
        k: the number of nearest archive entries averaged, at least 1 (Conti et al.'s 10).
        archive_add: what joins the archive: ``center``, ``offspring`` or ``none``.
        distance: ``plain`` or ``squared``.
    """

    def __init__(self, k: int = 10, archive_add: str = "center", distance: str = "plain") -> None:
        self.k = checks.integer("k", k, low=1)
        self.archive_add = checks.choice("archive_add", archive_add, ARCHIVE_RULES)
        self.distance = checks.choice("distance", distance, DISTANCES)
        self.archive = torch.zeros(0, 0, dtype=torch.float64)

    def add(self, bc: Tensor) -> None:
        """Append BCs (n, d) to the archive.

        Args:
            bc: the BCs, a (n, d) tensor (flattened to that from (n, ...)).

        Raises:
            ValueError: BCs of another dimension than the archive's.
        """
        bc = bc.detach().double().reshape(bc.shape[0], -1)
        if not len(self.archive):
            self.archive = torch.zeros(0, bc.shape[1], dtype=torch.float64)
        if bc.shape[1] != self.archive.shape[1]:
            raise ValueError(
                f"BCs of dimension {bc.shape[1]} added to an archive of dimension {self.archive.shape[1]}"
            )
        self.archive = torch.cat([self.archive, bc])

    def __call__(self, *, fitness: Tensor, bc: Tensor, **extras: Tensor) -> Tensor:
        """N (P,) for BCs (P, d) against the archive."""
        return self.novelty(bc)

    def novelty(self, bc: Tensor, members: bool = False) -> Tensor:
        """N (P,) for BCs (P, d). ``members``: BCs that are archive entries themselves (MAP-Elites'
        elites), as ME-ES's code scores them: of the k nearest, an entry at distance 0 (itself) is left
        out, so the mean is over the k − 1 others (0 where there are none).

        Args:
            bc: the BCs, a (P, d) tensor.
            members: whether the BCs are archive entries themselves.

        Returns:
            A float64 tensor (P,), each value at least 0.
        """
        b = bc.detach().double().reshape(bc.shape[0], -1)
        n = len(self.archive)
        if n == 0:
            return torch.zeros(b.shape[0], dtype=torch.float64)
        k = min(self.k, n)
        dist, _ = cKDTree(self.archive.numpy()).query(b.numpy(), k=k)
        dist = np.asarray(dist, dtype=np.float64).reshape(b.shape[0], k)
        if self.distance == "squared":
            dist = dist**2
        if not members:
            return torch.from_numpy(dist.mean(axis=1))
        rows = [row[1:] if row[0] == 0 else row for row in dist]
        return torch.tensor([row.mean() if len(row) else 0.0 for row in rows], dtype=torch.float64)

    def observe(self, center: Evaluation, generation: int) -> None:
        """Conti et al.: each policy's BC joins the archive when it is first measured, so the current policy
        θ_t's BC is in the archive when its offspring are scored.

        Args:
            center: the policy's centre episodes, whose mean BC is added (with ``archive_add: center``).
            generation: the generation the policy is measured for.
        """
        if self.archive_add == "center" and center.bc.numel():
            self.add(center.bc.double().mean(dim=0, keepdim=True))

    def update(self, gen: Generation) -> None:
        """With ``archive_add: offspring``, every offspring's BC joins the archive after the generation.

        Args:
            gen: the generation.
        """
        if self.archive_add == "offspring":
            self.add(gen.evaluation.bc)

    def metrics(self) -> dict[str, float]:
        """The archive's size for the generation's row.

        Returns:
            ``{"archive_size": N}``.
        """
        return {"archive_size": float(len(self.archive))}

    def state_dict(self) -> dict:
        """The archive.

        Returns:
            ``{"archive": a copy of the (N, d) float64 archive}``.
        """
        return {"archive": self.archive.clone()}

    def load_state_dict(self, state: dict) -> None:
        """Restores the archive ``state_dict`` returned.

        Args:
            state: a ``Novelty.state_dict``.
        """
        self.archive = state["archive"].clone().double()

    def __repr__(self) -> str:
        rules = f"k={self.k}, archive_add={self.archive_add!r}, distance={self.distance!r}"
        return f"Novelty({rules}, archive={len(self.archive)} entries)"
