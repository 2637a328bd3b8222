"""Entropy evolvability (E-ES "MaxEnt"): each offspring's weight in the ascent of a KDE entropy."""

from __future__ import annotations

import torch
from torch import Tensor

from qe import checks
from qe.shaping import centered_ranks

from .base import Objective


def kde_entropy(bc_ranks: Tensor, bandwidth: float, weights: Tensor | None = None) -> Tensor:
    """The (optionally weighted) Gaussian-KDE entropy estimate H of a set of behaviours.

    p_i = (1/P) Σ_j w_j K_ij with K_ij = exp(−‖b_i − b_j‖² / h²); H = −(1/P) Σ_i w_i log p_i.
    With w = 1 this is the estimate E-ES ascends; the weights are the log-likelihood-trick
    perturbation whose derivative at w = 1 gives ``EntropyEvolvability``'s scores (times 1/P).

    Args:
        bc_ranks: the behaviours b, a (P, d) tensor (E-ES: per-dimension centered ranks of BC).
        bandwidth: the kernel's bandwidth h, above 0.
        weights: the weights w, a (P,) tensor of ``bc_ranks``' dtype; None: all 1.

    Returns:
        H, a 0-dimensional tensor.
    """
    p = bc_ranks.shape[0]
    w = torch.ones(p, dtype=bc_ranks.dtype) if weights is None else weights
    k = torch.exp(-torch.cdist(bc_ranks, bc_ranks).pow(2) / bandwidth**2)
    dens = (k * w[None, :]).sum(dim=1) / p
    return -(w * torch.log(dens)).sum() / p


class EntropyEvolvability(Objective):
    """w_m = −log p_m − mean_i(K_im / p_i), over per-dimension centered ranks b̃ of BC.

    K_ij = exp(−‖b̃_i − b̃_j‖² / h²) with self-pairs, p_i = mean_j K_ij. w_m = P ∂H/∂δ_m, the weight
    that ascends the KDE entropy H of the offspring's behaviours. The E-ES code uses w directly as
    utilities (``ScalarRanker(mode="raw")``).

    Args:
        bandwidth: the kernel's bandwidth h, above 0 (on ranks in [−0.5, 0.5]).
    """

    def __init__(self, bandwidth: float = 1.0) -> None:
        self.bandwidth = checks.real("bandwidth", bandwidth, low=0.0, strict=True)

    def __call__(self, *, fitness: Tensor, bc: Tensor, **extras: Tensor) -> Tensor:
        b = centered_ranks(bc.double().reshape(bc.shape[0], -1))
        k = torch.exp(-torch.cdist(b, b).pow(2) / self.bandwidth**2)
        dens = k.mean(dim=1)
        return -torch.log(dens) - (k / dens[:, None]).mean(dim=0)
