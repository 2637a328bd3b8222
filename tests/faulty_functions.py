"""Function tasks that fail in the ways a user's callable can."""

import torch


def all_nan(params):
    """Every parameter vector's episode is non-finite."""
    n = params.shape[0]
    return {"fitness": torch.full((n,), float("nan")), "bc": torch.zeros(n, 2)}


def raises(params):
    """Fails whenever called, the start-up probe included."""
    raise RuntimeError("the simulator licence has expired")


def wrong_extra(params):
    """An extra with one value in all, not one per parameter vector."""
    return {"fitness": params.sum(dim=1), "bc": params[:, :2], "cost": torch.zeros(1)}
