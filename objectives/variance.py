"""Variance evolvability (E-ES "MaxVar"): each offspring's contribution to the BC variance."""

from __future__ import annotations

from torch import Tensor

from qe import checks
from qe.shaping import centered_ranks

from .base import Objective


class VarianceEvolvability(Objective):
    """EVO_i = Σ_d (BC_i,d − mean_j BC_j,d)².

    Its population mean is the trace of the BC covariance, the parent's evolvability. With
    ``centered_bc_ranks=True`` it is Σ_d r̃_i,d² over per-dimension centered ranks of BC instead, as the
    E-ES code does (there used directly as utilities: pair it with ``ScalarRanker(mode="raw")``).

    Args:
        centered_bc_ranks: whether to score per-dimension centered ranks of BC (the E-ES code) rather than the
            BC itself.
    """

    def __init__(self, centered_bc_ranks: bool = False) -> None:
        self.centered_bc_ranks = checks.boolean("centered_bc_ranks", centered_bc_ranks)

    def __call__(self, *, fitness: Tensor, bc: Tensor, **extras: Tensor) -> Tensor:
        b = bc.double().reshape(bc.shape[0], -1)
        if self.centered_bc_ranks:
            return (centered_ranks(b) ** 2).sum(dim=1)
        return ((b - b.mean(dim=0)) ** 2).sum(dim=1)
