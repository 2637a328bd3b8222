"""Example function tasks: callables from (P, D) parameter vectors to fitness (P,) and BC (P, d).

Use one with ``env=function env.fn=qe.envs.functions:sphere env.dim=10``, or write your own with the
same signature.
"""

from __future__ import annotations

import torch
from torch import Tensor


def sphere(params: Tensor) -> dict[str, Tensor]:
    """Fitness −‖θ − 1‖² (best at θ = 1); BC the first two coordinates.

    Args:
        params: θ, a (P, D) tensor with D ≥ 2.

    Returns:
        ``{"fitness": (P,), "bc": (P, 2)}``.
    """
    return {"fitness": -((params - 1.0) ** 2).sum(dim=1), "bc": params[:, :2].clone()}


def rastrigin(params: Tensor) -> dict[str, Tensor]:
    """Negated Rastrigin (many local optima, best 0 at θ = 0); BC the first two coordinates.

    Args:
        params: θ, a (P, D) tensor with D ≥ 2.

    Returns:
        ``{"fitness": (P,), "bc": (P, 2)}``.
    """
    a = 10.0
    value = a * params.shape[1] + (params**2 - a * torch.cos(2 * torch.pi * params)).sum(dim=1)
    return {"fitness": -value, "bc": params[:, :2].clone()}
