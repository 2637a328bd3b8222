"""Running observation statistics (OpenAI ES / E-ES): sum, sum of squares and count."""

from __future__ import annotations

import numba
import numpy as np
import torch
from torch import Tensor

from qe import checks


class ObsNormalizer:
    """mean = sum / count, std = sqrt(max(sumsq / count − mean², min_var)); obs ↦ clip((o − mean) / std).

    The counters start at (0, ε, ε) so the initial mean is 0 and std 1. Updates from generation g are
    applied after g, so generation g normalises with statistics gathered through g − 1.

    Args:
        dim: The observation's length.
        clip: The bound of a normalised entry, above 0.
        min_var: The least variance used, above 0.
        eps: The count and the Σ obs² the counters start at.
    """

    def __init__(self, dim: int, clip: float = 5.0, min_var: float = 0.01, eps: float = 1e-2) -> None:
        self.dim = dim
        self.clip = checks.real("clip", clip, low=0.0, strict=True)
        self.min_var = checks.real("min_var", min_var, low=0.0, strict=True)
        self.sum = torch.zeros(dim, dtype=torch.float64)
        self.sumsq = torch.full((dim,), eps, dtype=torch.float64)
        self.count = torch.tensor(eps, dtype=torch.float64)

    @property
    def mean(self) -> Tensor:
        """The mean of the observations so far, a float64 tensor (dim,)."""
        return self.sum / self.count

    @property
    def std(self) -> Tensor:
        """The standard deviation of the observations so far, its variance at least ``min_var``, a float64
        tensor (dim,)."""
        var = self.sumsq / self.count - self.mean**2
        return torch.sqrt(torch.clamp(var, min=self.min_var))

    def increment(self, obs_sum: Tensor, obs_sumsq: Tensor, count: float) -> None:
        """Adds a generation's recorded observation sums to the counters.

        Args:
            obs_sum: Σ obs, a (dim,) tensor.
            obs_sumsq: Σ obs², a (dim,) tensor.
            count: The number of observations summed.
        """
        self.sum += obs_sum.double()
        self.sumsq += obs_sumsq.double()
        self.count += float(count)

    def frozen(self) -> tuple[Tensor, Tensor]:
        """(mean, std) as float32, fixed for one generation.

        Returns:
            Two float32 tensors (dim,).
        """
        return self.mean.float(), self.std.float()

    def normalize(self, obs: Tensor, mean: Tensor, std: Tensor) -> Tensor:
        """clip((obs − mean) / std) with statistics ``frozen`` returned.

        Args:
            obs: Observations, a (..., dim) tensor.
            mean: The means, (dim,).
            std: The standard deviations, (dim,).

        Returns:
            A tensor of ``obs``' shape, each entry in [−clip, clip].
        """
        return torch.clamp((obs - mean) / std, -self.clip, self.clip)

    def state_dict(self) -> dict:
        """The counters, for the checkpoint.

        Returns:
            ``{"sum", "sumsq", "count"}``, copies of float64 tensors.
        """
        return {"sum": self.sum.clone(), "sumsq": self.sumsq.clone(), "count": self.count.clone()}

    def load_state_dict(self, state: dict) -> None:
        """Restores the counters ``state_dict`` returned.

        Args:
            state: An ``ObsNormalizer.state_dict``.
        """
        self.sum, self.sumsq, self.count = (
            state["sum"].clone(),
            state["sumsq"].clone(),
            state["count"].clone(),
        )


def check_rows(obs: np.ndarray, mean: np.ndarray, std: np.ndarray, out: np.ndarray) -> None:
    """Refuse arrays ``normalize_rows`` would read or write out of bounds (it runs without bounds checks);
    the rollout loop checks each new view of the observations, not every step.

    Args:
        obs: The observations, (K, dim), of a numeric dtype.
        mean: The means, (dim,), floating-point.
        std: The standard deviations, (dim,), floating-point.
        out: Where the normalised rows go, (K, dim), floating-point and writeable.

    Raises:
        ValueError: One line naming the array whose shape or dtype does not fit, and what it must be.
    """
    if obs.ndim != 2 or obs.dtype.kind not in "biuf":
        raise ValueError(
            f"normalize_rows: obs is {obs.dtype} of shape {obs.shape}; it must be numeric, (K, dim)"
        )
    k, dim = obs.shape
    for name, array, shape in (("mean", mean, (dim,)), ("std", std, (dim,)), ("out", out, (k, dim))):
        if array.shape != shape:
            raise ValueError(
                f"normalize_rows: {name} has shape {array.shape}; with obs of shape {obs.shape} it must be"
                f" {shape}"
            )
        if array.dtype.kind != "f":
            raise ValueError(f"normalize_rows: {name} is {array.dtype}; it must be floating-point")
    if not out.flags.writeable:
        raise ValueError("normalize_rows: out is read-only; it must be writeable")


@numba.njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")
def normalize_rows(obs: np.ndarray, mean: np.ndarray, std: np.ndarray, clip: float, out: np.ndarray) -> bool:
    """out = clamp((obs − mean) / std, −clip, clip), NaN → 0, for every row of obs (K, dim); returns
    whether every entry of obs is finite (the rollout loop's one pass over a step's observations).

    ``mean``, ``std``, ``clip`` and ``out`` are in the dtype obs and the statistics promote to, so the result
    is ``ObsNormalizer.normalize``'s, bit for bit, where that has no NaN (each entry's subtraction and
    division are IEEE operations in that dtype).

    Args:
        obs: The observations, (K, dim), of a numeric dtype.
        mean: The means, (dim,).
        std: The standard deviations, (dim,).
        clip: The bound of a normalised entry.
        out: Where the normalised rows go, (K, dim), written in place.

    Returns:
        Whether every entry of ``obs`` is finite.
    """
    finite, zero = True, out.dtype.type(0)
    for k in range(obs.shape[0]):
        for i in range(obs.shape[1]):
            o = obs[k, i]
            finite &= np.isfinite(o)
            v = (o - mean[i]) / std[i]
            if v != v:
                v = zero
            elif v > clip:
                v = clip
            elif v < -clip:
                v = -clip
            out[k, i] = v
    return finite
