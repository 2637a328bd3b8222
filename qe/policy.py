"""MLP policies held as flat parameter vectors, evaluated for many parameter vectors at once."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import threadpoolctl
import torch
from torch import Tensor

ACTIVATIONS = {"tanh": np.tanh, "relu": lambda x, out: np.maximum(x, 0.0, out=out)}  # numpy, in place


class MLPPolicy:
    """obs → hidden → act → … → actions, linear output (the env clips), as in the paper.

    Parameters are one flat vector per policy: for each layer W (in × out, row-major) then b (out), so a
    layer is one row-vector × matrix product that reads the weights once, contiguously (twice as fast
    as the out × in matrix-vector form of ``torch.nn.Linear``: ``python -m qe.bench policy``).
    ``forward`` runs K networks on K observations; the rollout loop keeps K of them loaded (``bind``).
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
        for slot, theta in enumerate(params):
            bound.load(slot, theta)
        with one_blas_thread():
            return bound(obs).clone()

    __call__ = forward

    def bind(self, slots: int, dtype: torch.dtype = torch.float32) -> BoundPolicy:
        """``slots`` policies of this shape, each loaded with one parameter vector (``BoundPolicy``)."""
        return BoundPolicy(self, slots, dtype)


class BoundPolicy:
    """K policies for the rollout loop's every step: slot i holds one parameter vector (``load``).

    ``step()`` reads the observations from ``input`` (K, obs_dim, numpy) and writes the actions into
    ``actions`` (K, act_dim, a tensor over numpy memory). Each slot is its own chain of numpy row-vector
    × matrix products and in-place activations on buffers made once: interleaved with the physics this
    costs the Ant about 17 µs per step against about 30 µs for torch's batched ``baddbmm`` on the same
    weights (``README.md``; torch's per-op dispatch evicts more of the physics' working set), and it
    computes every slot alike. That needs the same kernel path for every slot whatever K: every buffer
    starts on a 64-byte boundary (BLAS kernels treat a misaligned head with other code) and the products
    run on one BLAS thread (``one_blas_thread``; a threaded product splits the rows by thread count).
    """

    def __init__(self, policy: MLPPolicy, slots: int, dtype: torch.dtype = torch.float32) -> None:
        np_dtype = torch.empty(0, dtype=dtype).numpy().dtype
        self.policy, self.slots = policy, int(slots)
        width = -(-policy.obs_dim // 16) * 16  # input rows padded so that each starts aligned
        self._input = aligned((self.slots, width), np_dtype)
        self.input = self._input[:, : policy.obs_dim]
        # per slot and layer: W (in, out), b (out,), the layer's output (out,)
        self._weights = [
            [
                (aligned((n_in, n_out), np_dtype), aligned((n_out,), np_dtype), aligned((n_out,), np_dtype))
                for _, n_in, n_out, _ in policy.layers
            ]
            for _ in range(self.slots)
        ]
        self._actions = np.zeros((self.slots, policy.act_dim), np_dtype)
        self.actions = torch.from_numpy(self._actions)
        self._act = ACTIVATIONS[policy.activation]

    def load(self, slot: int, theta: Tensor) -> None:
        """Copy one parameter vector (num_params,) into ``slot``."""
        flat = theta.detach().to("cpu").numpy()
        layers = zip(self.policy.layers, self._weights[slot], strict=True)
        for (w_off, n_in, n_out, b_off), (w, b, _) in layers:
            w[...] = flat[w_off:b_off].reshape(n_in, n_out)
            b[...] = flat[b_off : b_off + n_out]

    def step(self) -> Tensor:
        """Actions (K, act_dim) for the observations in ``input``."""
        last = len(self.policy.layers) - 1
        for slot, layers in enumerate(self._weights):
            h = self._input[slot, : self.policy.obs_dim]
            for i, (w, b, out) in enumerate(layers):
                np.matmul(h, w, out=out)
                np.add(out, b, out=out)
                if i < last:
                    self._act(out, out=out)
                h = out
            self._actions[slot] = h
        return self.actions

    def __call__(self, obs: Tensor) -> Tensor:
        """Actions (K, act_dim) for observations (K, obs_dim), written into ``actions``."""
        self.input[...] = obs.reshape(self.slots, -1).numpy()
        return self.step()


def aligned(shape: tuple[int, ...], dtype: np.dtype) -> np.ndarray:
    """A zeroed C-contiguous array whose data starts on a 64-byte boundary."""
    size = int(np.prod(shape)) * np.dtype(dtype).itemsize
    raw = np.zeros(size + 64, np.uint8)
    start = -raw.ctypes.data % 64
    return raw[start : start + size].view(dtype).reshape(shape)


_BLAS = None


def one_blas_thread():
    """A context in which numpy's BLAS runs on one thread (``BoundPolicy``'s products need it to give
    the same bits whatever the machine's cores; one worker per core wants it anyway)."""
    global _BLAS
    if _BLAS is None:
        _BLAS = threadpoolctl.ThreadpoolController()
    return _BLAS.limit(limits=1, user_api="blas")
