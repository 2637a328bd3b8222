"""MLP policies held as flat parameter vectors, evaluated for many parameter vectors at once."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np
import torch
from torch import Tensor

from qe import checks

ACTIVATIONS = {"tanh": np.tanh, "relu": lambda x, out: np.maximum(x, 0.0, out=out)}  # numpy, in place


class MLPPolicy:
    """obs → hidden → act → … → actions, linear output (the env clips), as in the paper.

    Parameters are one flat vector per policy: for each layer W (in × out, row-major) then b (out), so a
    layer is one row-vector × matrix product that reads the weights once, contiguously (``python -m
    qe.bench policy`` times it against the out × in form of ``torch.nn.Linear``).
    ``forward`` runs K networks on K observations; the rollout loop keeps K of them loaded (``bind``).
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden: Sequence[int],
        activation: str,
        output_init_scale: float,
    ):
        if not all(checks.is_integer(h) and h >= 1 for h in hidden):
            raise checks.refuse("hidden", list(hidden), "a list of layer sizes >= 1")
        self.activation = checks.choice("activation", activation, sorted(ACTIVATIONS))
        self.output_init_scale = checks.real("output_init_scale", output_init_scale, low=0.0, strict=True)
        self.sizes = [int(obs_dim), *[int(h) for h in hidden], int(act_dim)]
        self.layers: list[tuple[int, int, int, int]] = []
        off = 0
        for n_in, n_out in zip(self.sizes[:-1], self.sizes[1:], strict=True):
            self.layers.append((off, n_in, n_out, off + n_in * n_out))
            off += n_in * n_out + n_out
        self.num_params = off

    @property
    def obs_dim(self) -> int:
        return self.sizes[0]

    @property
    def act_dim(self) -> int:
        return self.sizes[-1]

    def init_params(self, generator: torch.Generator) -> Tensor:
        """torch.nn.Linear's default initialisation, W, b ~ U(−1/√in, 1/√in) (as the QE-ES code), with the
        output layer's bound times ``output_init_scale`` (< 1 starts the policies near zero actions)."""
        theta = torch.empty(self.num_params)
        last = len(self.layers) - 1
        for i, (w_off, n_in, n_out, b_off) in enumerate(self.layers):
            bound = (self.output_init_scale if i == last else 1.0) / math.sqrt(n_in)
            theta[w_off:b_off] = torch.empty(n_in * n_out).uniform_(-bound, bound, generator=generator)
            theta[b_off : b_off + n_out] = torch.empty(n_out).uniform_(-bound, bound, generator=generator)
        return theta

    def forward(self, params: Tensor, obs: Tensor) -> Tensor:
        """Actions (K, act_dim) of K policies ``params`` (K, num_params) on observations (K, obs_dim),
        computed as the rollout loop computes them (``BoundPolicy``), bit for bit."""
        bound = self.bind(params.shape[0], params.dtype)
        bound.load(np.arange(params.shape[0]), params)
        return bound(obs).clone()

    __call__ = forward

    def bind(self, slots: int, dtype: torch.dtype = torch.float32) -> BoundPolicy:
        """``slots`` policies of this shape, each loaded with one parameter vector (``BoundPolicy``)."""
        return BoundPolicy(self, slots, dtype)


class BoundPolicy:
    """K policies for the rollout loop's every step: each slot holds one parameter vector (``load``).

    ``step()`` reads the observations from ``input`` (K, obs_dim, numpy) and writes the actions into
    ``actions`` (K, act_dim, a tensor over numpy memory). A layer is one compiled pass over the K slots'
    weights (``affine``: each weight read once, in memory order), one in-place activation (numpy's), on
    buffers made once. Each output is summed over the inputs in their order, in the dtype, with no fused
    multiply-add, whatever the CPU: the same bits on every machine and for every K, where BLAS picks its
    kernel (and so its rounding) by the CPU. It costs about what one BLAS product per slot costs for the
    point robot's 503 small networks, less for one large one, and far less than torch's batched
    ``baddbmm`` (``python -m qe.bench policy`` and ``point`` measure them).
    """

    def __init__(self, policy: MLPPolicy, slots: int, dtype: torch.dtype = torch.float32) -> None:
        np_dtype = torch.empty(0, dtype=dtype).numpy().dtype
        self.policy, self.slots = policy, int(slots)
        k = self.slots
        self.input = np.zeros((k, policy.obs_dim), np_dtype)
        # per layer: W (K, in, out), b (K, out), the layer's output (K, out)
        self._layers = [
            (np.zeros((k, n_in, n_out), np_dtype), *(np.zeros((k, n_out), np_dtype) for _ in range(2)))
            for _, n_in, n_out, _ in policy.layers
        ]
        self.actions = torch.from_numpy(self._layers[-1][2])
        self._act = ACTIVATIONS[policy.activation]

    def load(self, slots: np.ndarray, params: Tensor) -> None:
        """Copy the parameter vectors ``params`` (n, num_params) into the n ``slots``."""
        flat = params.detach().to("cpu").numpy()
        n = len(flat)
        for (w_off, n_in, n_out, b_off), (w, b, _) in zip(self.policy.layers, self._layers, strict=True):
            w[slots] = flat[:, w_off:b_off].reshape(n, n_in, n_out)
            b[slots] = flat[:, b_off : b_off + n_out]

    def step(self) -> Tensor:
        """Actions (K, act_dim) for the observations in ``input``."""
        h = self.input
        last = len(self._layers) - 1
        for i, (w, b, out) in enumerate(self._layers):
            affine(h, w, b, out)
            if i < last:
                self._act(out, out=out)
            h = out
        return self.actions

    def __call__(self, obs: Tensor) -> Tensor:
        """Actions (K, act_dim) for observations (K, obs_dim), written into ``actions``."""
        self.input[...] = obs.reshape(self.slots, -1).numpy()
        return self.step()


@numba.njit(cache=True, nogil=True, boundscheck=False)
def affine(x: np.ndarray, w: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out[k] = x[k] @ w[k] + b[k] for every slot k: x (K, in), w (K, in, out), b and out (K, out).

    Each output accumulates x[k, i] · w[k, i, j] for i = 0, 1, … in the arrays' dtype, then adds the bias:
    the summation order is fixed (the compiler vectorises across outputs, never across the sum), so the
    result does not depend on the CPU's vector width or on K."""
    n_in, n_out = w.shape[1], w.shape[2]
    acc = np.empty(n_out, w.dtype)  # one slot's sums: a buffer the compiler knows aliases nothing
    for k in range(w.shape[0]):
        acc[:] = 0
        for i in range(n_in):
            xi = x[k, i]
            for j in range(n_out):
                acc[j] += xi * w[k, i, j]
        for j in range(n_out):
            out[k, j] = acc[j] + b[k, j]
