"""MLP policies held as flat parameter vectors, evaluated for many parameter vectors at once."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np
import torch
from numba import types
from numba.extending import overload
from torch import Tensor

from qe import checks

IDENTITY, TANH, RELU = 0, 1, 2  # ``affine``'s activation codes
ACTIVATIONS = {"tanh": TANH, "relu": RELU}  # the hidden layers' activation by its config name
NARROW = 4  # a layer with at most this many outputs sums each one alone (``affine``)
# float32 tanh(v) ≈ v · p(v²) / q(v²) (``tanh``): p's coefficients of v⁰, v², …, v¹², then q's of v⁰ … v⁶
TANH_NUMERATOR = (
    4.89352455891786e-03,
    6.37261928875436e-04,
    1.48572235717979e-05,
    5.12229709037114e-08,
    -8.60467152213735e-11,
    2.00018790482477e-13,
    -2.76076847742355e-16,
)
TANH_DENOMINATOR = (4.89352518554385e-03, 2.26843463243900e-03, 1.18534705686654e-04, 1.19825839466702e-06)


class MLPPolicy:
    """obs → hidden → act → … → actions, linear output (the env clips), as in the paper.

    Parameters are one flat vector per policy: for each layer W (in × out, row-major) then b (out), so a
    layer is one row-vector × matrix product that reads the weights once, contiguously (``python -m
    qe.bench policy`` times it against the out × in form of ``torch.nn.Linear``).
    ``forward`` runs K networks on K observations; the rollout loop keeps K of them loaded (``bind``).

    Args:
        obs_dim: The observation's length.
        act_dim: The action's length.
        hidden: The hidden layers' sizes, each at least 1 (the paper's: two of 256).
        activation: The hidden layers' activation, ``tanh`` or ``relu``.
        output_init_scale: The factor of the output layer's initial bound, above 0.
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden: Sequence[int] = (256, 256),
        activation: str = "tanh",
        output_init_scale: float = 1.0,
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
        """The observation's length, the first layer's inputs."""
        return self.sizes[0]

    @property
    def act_dim(self) -> int:
        """The action's length, the last layer's outputs."""
        return self.sizes[-1]

    def init_params(self, generator: torch.Generator) -> Tensor:
        """torch.nn.Linear's default initialisation, W, b ~ U(−1/√in, 1/√in) (as the QE-ES code), with the
        output layer's bound times ``output_init_scale`` (< 1 starts the policies near zero actions).

        Args:
            generator: The RNG the parameters are drawn from (``qe.seeding.generator`` on the init stream).

        Returns:
            θ_0, a float32 tensor (num_params,).
        """
        theta = torch.empty(self.num_params)
        last = len(self.layers) - 1
        for i, (w_off, n_in, n_out, b_off) in enumerate(self.layers):
            bound = (self.output_init_scale if i == last else 1.0) / math.sqrt(n_in)
            theta[w_off:b_off] = torch.empty(n_in * n_out).uniform_(-bound, bound, generator=generator)
            theta[b_off : b_off + n_out] = torch.empty(n_out).uniform_(-bound, bound, generator=generator)
        return theta

    def forward(self, params: Tensor, obs: Tensor) -> Tensor:
        """Actions (K, act_dim) of K policies ``params`` (K, num_params) on observations (K, obs_dim),
        computed as the rollout loop computes them (``BoundPolicy``), bit for bit.

        Args:
            params: The parameter vectors, (K, num_params), float32 or float64.
            obs: The observations, (K, obs_dim).

        Returns:
            A new tensor (K, act_dim) of ``params``' dtype.
        """
        bound = self.bind(params.shape[0], params.dtype)
        bound.load(np.arange(params.shape[0]), params)
        return bound(obs).clone()

    __call__ = forward

    def bind(self, slots: int, dtype: torch.dtype = torch.float32) -> BoundPolicy:
        """``slots`` policies of this shape, each loaded with one parameter vector (``BoundPolicy``).

        Args:
            slots: K, the number of policies.
            dtype: ``torch.float32`` or ``torch.float64``.

        Returns:
            A ``BoundPolicy`` whose slots are all zeros until loaded.
        """
        return BoundPolicy(self, slots, dtype)


class BoundPolicy:
    """K policies for the rollout loop's every step: each slot holds one parameter vector (``load``).

    ``step()`` reads the observations from ``input`` (K, obs_dim, numpy) and writes the actions into
    ``actions`` (K, act_dim, a tensor over numpy memory). A layer is one compiled pass over the K slots'
    weights with its activation applied as each slot's outputs are made (``affine``: each weight read
    once, in memory order), on buffers made once. Each output is summed over the inputs in their order, in
    the dtype, with no fused multiply-add, and tanh is one fixed formula (``tanh``), whatever the CPU: the
    same bits on every machine and for every K, where BLAS and numpy pick their kernels (and so their
    rounding) by the CPU. ``python -m qe.bench policy`` and ``point`` time it against numpy's and torch's
    batched products and against one pass reading the weights.

    Args:
        policy: The network's shape.
        slots: K, the number of policies run at once.
        dtype: The layers' dtype, ``torch.float32`` or ``torch.float64``.

    Raises:
        ValueError: Another dtype.
    """

    def __init__(self, policy: MLPPolicy, slots: int, dtype: torch.dtype = torch.float32) -> None:
        if dtype not in (torch.float32, torch.float64):
            raise checks.refuse(
                "dtype", dtype, "torch.float32 or torch.float64 (the compiled layers' dtypes)"
            )
        np_dtype = torch.empty(0, dtype=dtype).numpy().dtype
        self.policy, self.slots = policy, int(slots)
        k = self.slots
        self._input = np.zeros((k, policy.obs_dim), np_dtype)
        # per layer: W (K, in, out), b (K, out), the layer's output (K, out)
        self._layers = [
            (np.zeros((k, n_in, n_out), np_dtype), *(np.zeros((k, n_out), np_dtype) for _ in range(2)))
            for _, n_in, n_out, _ in policy.layers
        ]
        h = self._input
        for w, b, out in self._layers:  # the buffers ``step`` hands ``affine``, checked once, never replaced
            check_affine(h, w, b, out)
            h = out
        self.actions = torch.from_numpy(self._layers[-1][2])
        self._act = ACTIVATIONS[policy.activation]

    @property
    def input(self) -> np.ndarray:
        """The observations (K, obs_dim) ``step`` reads: written in place (``input[...] = ...``), never
        replaced, so the compiled layers always get the buffer checked when it was made."""
        return self._input

    def load(self, slots: np.ndarray, params: Tensor) -> None:
        """Copy the parameter vectors ``params`` (n, num_params) into the n ``slots``.

        Args:
            slots: The slots' indices, an integer array (n,).
            params: The parameter vectors, a (n, num_params) tensor.

        Raises:
            ValueError: ``params`` is not of shape (n, num_params).
        """
        flat = params.detach().to("cpu").numpy()
        n, size = len(slots), self.policy.num_params
        if flat.shape != (n, size):
            raise ValueError(
                f"parameters of shape {flat.shape} for {n} slots; they must be of shape ({n}, {size})"
            )
        for (w_off, n_in, n_out, b_off), (w, b, _) in zip(self.policy.layers, self._layers, strict=True):
            w[slots] = flat[:, w_off:b_off].reshape(n, n_in, n_out)
            b[slots] = flat[:, b_off : b_off + n_out]

    def step(self) -> Tensor:
        """Actions (K, act_dim) for the observations in ``input``.

        Returns:
            ``actions``, the same tensor at every step, overwritten by the next.
        """
        h = self._input
        last = len(self._layers) - 1
        for i, (w, b, out) in enumerate(self._layers):
            affine(h, w, b, out, self._act if i < last else IDENTITY)
            h = out
        return self.actions

    def __call__(self, obs: Tensor) -> Tensor:
        """Actions (K, act_dim) for observations (K, obs_dim), written into ``actions``."""
        rows = obs.reshape(self.slots, -1)
        if rows.shape != self._input.shape:  # numpy would broadcast a (K, 1) into every input
            raise ValueError(
                f"observations of shape {tuple(obs.shape)} for {self.slots} policies of"
                f" {self.policy.obs_dim} inputs; they must be of shape {self._input.shape}"
            )
        self._input[...] = rows.numpy()
        return self.step()


def _tanh(v: float) -> float:
    """The scalar tanh of compiled code (``_tanh_compiled``); ``tanh`` is its ufunc."""
    return math.tanh(v)


@overload(_tanh, jit_options={"error_model": "numpy"})
def _tanh_compiled(v):  # noqa: ANN001, ANN202 - numba's typing hook
    if v != types.float32:
        return lambda v: math.tanh(v)
    clamp, tiny = np.float32(7.90531110763549805), np.float32(4e-4)
    a1, a3, a5, a7, a9, a11, a13 = (np.float32(c) for c in TANH_NUMERATOR)
    b0, b2, b4, b6 = (np.float32(c) for c in TANH_DENOMINATOR)

    def rational(v):  # noqa: ANN001, ANN202
        t = min(max(v, -clamp), clamp)
        t2 = t * t
        p = t2 * (t2 * (t2 * (t2 * (t2 * (t2 * a13 + a11) + a9) + a7) + a5) + a3) + a1
        q = t2 * (t2 * (t2 * b6 + b4) + b2) + b0
        return v if abs(v) < tiny else t * p / q

    return rational


@numba.vectorize(["float32(float32)", "float64(float64)"], cache=True)
def tanh(v: float) -> float:
    """tanh, the same bits on every CPU (the policies' hidden activation): in float32 Eigen's rational
    approximation (TensorFlow's and XLA's: v · p(v²) / q(v²) of degrees 13 and 6 on v clamped to ±7.9053,
    v itself where |v| < 4e-4), within 7 ulp of tanh with |tanh| ≤ 1, compiled to one branch-free vector
    stream where numpy's tanh is a kernel picked by the CPU; in float64 the C library's.

    Args:
        v: A float32 or float64 scalar or array (a ufunc).

    Returns:
        tanh(v), of ``v``'s dtype.
    """
    return _tanh(v)


def check_affine(x: np.ndarray, w: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """Refuse arrays ``affine`` would read or write out of bounds (it runs without bounds checks).

    Args:
        x: The inputs, (K, in).
        w: The weights, (K, in, out).
        b: The biases, (K, out).
        out: The outputs, (K, out), writeable.

    Raises:
        ValueError: One line naming the array whose shape or dtype does not fit, and what it must be.
    """
    if w.ndim != 3:
        raise ValueError(f"affine: w has shape {w.shape}; it must be (K, in, out)")
    k, n_in, n_out = w.shape
    expected = {"x": (x, (k, n_in)), "b": (b, (k, n_out)), "out": (out, (k, n_out))}
    for name, (array, shape) in expected.items():
        if array.shape != shape:
            raise ValueError(
                f"affine: {name} has shape {array.shape}; with w of shape {w.shape} it must be {shape}"
            )
    for name, array in (("x", x), ("w", w), ("b", b), ("out", out)):
        if array.dtype != w.dtype or w.dtype not in (np.float32, np.float64):
            raise ValueError(
                f"affine: {name} is {array.dtype}; x, w, b and out must all be float32 or all float64"
            )
    if not out.flags.writeable:
        raise ValueError("affine: out is read-only; it must be writeable")


@numba.njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")
def affine(x: np.ndarray, w: np.ndarray, b: np.ndarray, out: np.ndarray, activation: int) -> None:
    """out[k] = σ(x[k] @ w[k] + b[k]) for every slot k: x (K, in), w (K, in, out), b and out (K, out);
    σ by ``activation``: ``IDENTITY``, ``TANH`` (``tanh``) or ``RELU``.

    Each output accumulates x[k, i] · w[k, i, j] for i = 0, 1, … in the arrays' dtype, then adds the bias:
    the summation order is fixed, so the result does not depend on the CPU's vector width or on K. Wide
    layers vectorise across the outputs (a slot's sums in one buffer, four inputs added a pass); a layer
    of at most ``NARROW`` outputs sums each alone in a register, since across so few outputs every step
    would wait on the last (``python -m qe.bench point`` times the whole forward).

    Args:
        x: The inputs, (K, in).
        w: The weights, (K, in, out).
        b: The biases, (K, out).
        out: The outputs, (K, out), written in place.
        activation: ``IDENTITY``, ``TANH`` or ``RELU``.
    """
    n_in, n_out = w.shape[1], w.shape[2]
    acc = np.empty(n_out, w.dtype)  # one slot's sums: a buffer the compiler knows aliases nothing
    zero = w.dtype.type(0)
    for k in range(w.shape[0]):
        if n_out <= NARROW:
            for j in range(n_out):
                s = zero
                for i in range(n_in):
                    s += x[k, i] * w[k, i, j]
                acc[j] = s
        else:
            acc[:] = 0
            quads = n_in - n_in % 4
            for i in range(0, quads, 4):  # four inputs a pass, added in order: a quarter of the round trips
                x0, x1, x2, x3 = x[k, i], x[k, i + 1], x[k, i + 2], x[k, i + 3]
                for j in range(n_out):
                    p0, p1 = x0 * w[k, i, j], x1 * w[k, i + 1, j]
                    p2, p3 = x2 * w[k, i + 2, j], x3 * w[k, i + 3, j]
                    acc[j] = acc[j] + p0 + p1 + p2 + p3
            for i in range(quads, n_in):
                xi = x[k, i]
                for j in range(n_out):
                    acc[j] += xi * w[k, i, j]
        if activation == TANH:
            for j in range(n_out):
                out[k, j] = _tanh(acc[j] + b[k, j])
        elif activation == RELU:
            for j in range(n_out):
                out[k, j] = max(acc[j] + b[k, j], zero)
        else:
            for j in range(n_out):
                out[k, j] = acc[j] + b[k, j]
