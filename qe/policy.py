"""MLP policies held as flat parameter vectors, evaluated for many parameter vectors at once."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor

ACTIVATIONS = {"tanh": torch.tanh, "relu": torch.relu}
IN_PLACE = {"tanh": torch.Tensor.tanh_, "relu": torch.Tensor.relu_}


class MLPPolicy:
    """obs → hidden → act → … → actions, linear output (the env clips), as in the paper.

    Parameters are one flat vector per policy: for each layer W (in × out, row-major) then b (out).
    ``forward`` takes K parameter vectors and K observations and runs all K networks with batched
    row-vector × matrix products: with W stored in × out this reads each offspring's weights once,
    contiguously, and is twice as fast as the out × in matrix-vector form (``python -m qe.bench policy``).
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden: Sequence[int] = (256, 256),
        activation: str = "tanh",
        output_init_scale: float = 1.0,
    ):
        if activation not in ACTIVATIONS:
            raise ValueError(f"unknown activation {activation!r}; choose one of {sorted(ACTIVATIONS)}")
        self.sizes = [int(obs_dim), *[int(h) for h in hidden], int(act_dim)]
        self.activation = activation
        self.output_init_scale = float(output_init_scale)
        self._act = ACTIVATIONS[activation]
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
        """Actions (K, act_dim) of K policies ``params`` (K, num_params) on observations (K, obs_dim)."""
        h = obs.unsqueeze(1).to(params.dtype)
        last = len(self.layers) - 1
        for i, (w_off, n_in, n_out, b_off) in enumerate(self.layers):
            w = params[:, w_off:b_off].reshape(-1, n_in, n_out)
            b = params[:, b_off : b_off + n_out].unsqueeze(1)
            h = torch.baddbmm(b, h, w)
            if i < last:
                h = self._act(h)
        return h.squeeze(1)

    __call__ = forward

    def bind(self, params: Tensor) -> BoundPolicy:
        """The K policies of the (K, num_params) buffer ``params`` as a ``BoundPolicy`` (see there)."""
        return BoundPolicy(self, params)


class BoundPolicy:
    """``MLPPolicy.forward`` for a fixed (K, num_params) buffer, for the rollout loop's every step.

    The per-layer weight (K, in, out) and bias (K, 1, out) views of ``params`` and the activations are
    made once, so a step is one ``baddbmm`` into a preallocated buffer and an in-place activation per
    layer: the same kernels as ``forward`` (bit-identical actions) without its ~20 small tensor ops.
    Writing new rows into ``params`` changes the policies the views see. ``step()`` reads the
    observations from ``input`` (K, 1, obs_dim) and writes the actions into ``actions`` (K, act_dim).
    """

    def __init__(self, policy: MLPPolicy, params: Tensor) -> None:
        k = params.shape[0]
        self.input = torch.empty(k, 1, policy.obs_dim, dtype=params.dtype)
        self.layers = []
        for w_off, n_in, n_out, b_off in policy.layers:
            w = params[:, w_off:b_off].view(k, n_in, n_out)
            b = params[:, b_off : b_off + n_out].view(k, 1, n_out)
            self.layers.append((w, b, torch.empty(k, 1, n_out, dtype=params.dtype)))
        self._act = IN_PLACE[policy.activation]
        self.actions = self.layers[-1][2].view(k, policy.act_dim)

    def step(self) -> Tensor:
        """Actions (K, act_dim) for the observations in ``input``."""
        h = self.input
        last = len(self.layers) - 1
        for i, (w, b, out) in enumerate(self.layers):
            torch.baddbmm(b, h, w, out=out)
            if i < last:
                self._act(out)
            h = out
        return self.actions

    def __call__(self, obs: Tensor) -> Tensor:
        """Actions (K, act_dim) for observations (K, obs_dim), written into ``actions``."""
        self.input.view(obs.shape).copy_(obs)
        return self.step()
