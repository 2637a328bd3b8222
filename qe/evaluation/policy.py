"""MLP policies held as flat parameter vectors, evaluated for many parameter vectors at once."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import threadpoolctl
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
        with one_blas_thread():
            return bound(obs).clone()

    __call__ = forward

    def bind(self, slots: int, dtype: torch.dtype = torch.float32) -> BoundPolicy:
        """``slots`` policies of this shape, each loaded with one parameter vector (``BoundPolicy``)."""
        return BoundPolicy(self, slots, dtype)


class BoundPolicy:
    """K policies for the rollout loop's every step: each slot holds one parameter vector (``load``).

    ``step()`` reads the observations from ``input`` (K, obs_dim, numpy) and writes the actions into
    ``actions`` (K, act_dim, a tensor over numpy memory). A layer is one stacked numpy ``matmul`` of K
    row vectors by K matrices (in C, one BLAS vector × matrix product per slot), one bias add and one
    in-place activation, on buffers made once: it adds less to an env step than torch's batched
    ``baddbmm`` on the same weights, whose per-op dispatch runs far more code, and it is faster alone too,
    at any K (``python -m qe.bench policy`` measures both).
    Every slot is computed alike whatever K: the same product per slot, each slot's weights starting on
    a 64-byte boundary (BLAS kernels may treat a misaligned head with other code), on one BLAS thread
    (``one_blas_thread``; a threaded product splits the work by thread count). Measured here, neither
    alignment nor threads change OpenBLAS's bits; nothing promises it elsewhere.
    """

    def __init__(self, policy: MLPPolicy, slots: int, dtype: torch.dtype = torch.float32) -> None:
        np_dtype = torch.empty(0, dtype=dtype).numpy().dtype
        self.policy, self.slots = policy, int(slots)
        k = self.slots
        self._input = np.zeros((k, 1, policy.obs_dim), np_dtype)
        self.input = self._input.reshape(k, policy.obs_dim)
        # per layer: W (K, in, out), b (K, 1, out), the layer's output (K, 1, out)
        self._layers = [
            (stacked(k, n_in, n_out, np_dtype), *(np.zeros((k, 1, n_out), np_dtype) for _ in range(2)))
            for _, n_in, n_out, _ in policy.layers
        ]
        self.actions = torch.from_numpy(self._layers[-1][2].reshape(k, policy.act_dim))
        self._act = ACTIVATIONS[policy.activation]

    def load(self, slots: np.ndarray, params: Tensor) -> None:
        """Copy the parameter vectors ``params`` (n, num_params) into the n ``slots``."""
        flat = params.detach().to("cpu").numpy()
        n = len(flat)
        for (w_off, n_in, n_out, b_off), (w, b, _) in zip(self.policy.layers, self._layers, strict=True):
            w[slots] = flat[:, w_off:b_off].reshape(n, n_in, n_out)
            b[slots, 0] = flat[:, b_off : b_off + n_out]

    def step(self) -> Tensor:
        """Actions (K, act_dim) for the observations in ``input``."""
        h = self._input
        last = len(self._layers) - 1
        for i, (w, b, out) in enumerate(self._layers):
            np.matmul(h, w, out=out)
            np.add(out, b, out=out)
            if i < last:
                self._act(out, out=out)
            h = out
        return self.actions

    def __call__(self, obs: Tensor) -> Tensor:
        """Actions (K, act_dim) for observations (K, obs_dim), written into ``actions``."""
        self.input[...] = obs.reshape(self.slots, -1).numpy()
        return self.step()


def stacked(slots: int, rows: int, cols: int, dtype: np.dtype) -> np.ndarray:
    """A zeroed (slots, rows, cols) array whose every slot's matrix starts on a 64-byte boundary."""
    size, itemsize = rows * cols, np.dtype(dtype).itemsize
    stride = -(-size * itemsize // 64) * 64 // itemsize
    return aligned((slots, stride), dtype)[:, :size].reshape(slots, rows, cols)  # a view: splits an axis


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
