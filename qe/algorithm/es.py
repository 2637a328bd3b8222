"""Mirrored Evolution Strategies (Salimans et al. 2017) as pure tensor code, shared by the strategies.

θ_i = μ + σ s_i ε_i, s_i = ±1 (P/2 noise vectors and their negatives when mirrored);
g = (1/(P σ)) Σ_i u_i s_i ε_i is the ascent direction; the optimizer (Adam) minimises −g.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import torch
from torch import Tensor

from qe import checks
from qe.evaluation.records import Evaluation
from qe.seeding import INIT_STREAM, NOISE_STREAM, check_seed, generator

from .noise import NoiseTable

MakeOptimizer = Callable[[list[Tensor]], torch.optim.Optimizer]
InitParams = Callable[[torch.Generator], Tensor]


def adam(
    params: list[Tensor],
    lr: float = 0.01,
    betas: tuple[float, float] = (0.9, 0.999),
    eps: float = 1e-8,
    weight_decay: float = 0.005,
) -> torch.optim.Adam:
    """The paper's optimizer of the centre: Adam on −g with coupled L2 weight decay (torch's ``Adam``,
    whose own defaults are lr 0.001 and no decay).

    Args:
        params: the tensors it steps (the centre).
        lr: the learning rate (the paper's 0.01).
        betas: Adam's β₁, β₂.
        eps: Adam's ε.
        weight_decay: the L2 coefficient, added to the gradient (the paper's 0.005).

    Returns:
        The optimizer.
    """
    return torch.optim.Adam(params, lr=lr, betas=tuple(betas), eps=eps, weight_decay=weight_decay)


@dataclass(frozen=True)
class Sampling:
    """How every ES strategy draws a generation's offspring, built once and shared: P offspring
    θ_i = μ + σ s_i ε_i with ε_i read from ``noise``, drawn for (``seed``, generation), and the noiseless
    episodes that measure a centre. The defaults are the paper's (P = 10,000, σ = 0.02, mirrored).

    Args:
        population: the number of offspring P, at least 2 (even when mirrored).
        sigma: the noise's standard deviation σ, above 0.
        mirrored: whether the offspring are P/2 noise vectors and their negatives.
        center_episodes: the noiseless episodes that measure a centre, at least 1.
        seed: the run's seed, an integer of 64 bits: θ_0, the offspring drawn, every episode.
        noise: the noise table; None: the paper's (``NoiseTable()``, 10⁷ values, 40 MB).

    Raises:
        ValueError: a setting that is not allowed, named (``check_sampling``).
    """

    population: int = 10_000
    sigma: float = 0.02
    mirrored: bool = True
    center_episodes: int = 5
    seed: int = 0
    noise: NoiseTable | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        check_sampling(self.population, self.sigma, self.mirrored, self.center_episodes, self.seed)
        object.__setattr__(self, "sigma", float(self.sigma))
        if self.noise is None:
            object.__setattr__(self, "noise", NoiseTable())

    def sample(self, center: Tensor, generation: int) -> Offspring:
        """The offspring of ``center`` for generation ``generation`` (``sample``).

        Args:
            center: the centre μ, a (D,) tensor (copied into the offspring).
            generation: the generation's number.

        Returns:
            The offspring.
        """
        return sample(center, self.noise, self.population, self.sigma, self.mirrored, self.seed, generation)

    def measurement(self, center: Tensor, generation: int, tag: str) -> Measurement:
        """``center_episodes`` noiseless episodes of ``center``, seeded as ``generation``'s centre episodes.

        Args:
            center: the centre, a (D,) tensor (copied).
            generation: the generation whose centre-episode seeds are used.
            tag: names the evaluation (``Measurement.tag``).

        Returns:
            The measurement to ask for.
        """
        return Measurement(center.detach().clone(), self.seed, generation, self.center_episodes, tag)


@dataclass
class Offspring:
    """One generation's population, held as noise offsets and signs rather than P × D parameters; the
    episodes of generation ``generation`` of run ``seed`` are seeded from those two numbers.

    Args:
        center: the centre μ they were drawn around, a (D,) tensor.
        sigma: the noise's standard deviation σ.
        offsets: the noise vectors' offsets in the table, an int64 tensor (P/2,) when mirrored, else (P,).
        signs: s_i = ±1 of each offspring, a (P,) tensor.
        noise_index: which of ``offsets`` each offspring's ε_i starts at, a (P,) integer tensor.
        noise: the noise table.
        seed: the run's seed.
        generation: the generation's number.
    """

    center: Tensor
    sigma: float
    offsets: Tensor
    signs: Tensor
    noise_index: Tensor
    noise: NoiseTable
    seed: int
    generation: int

    @property
    def size(self) -> int:
        """The number of offspring P."""
        return int(self.signs.shape[0])

    def params(self, index: Tensor | slice | None = None, device: torch.device | str | None = None) -> Tensor:
        """θ_i = μ + σ·s_i·ε_i for the offspring in ``index`` (all if None), materialised on demand, on
        ``device`` from the noise table's copy there (the same float32 operations, so the same bits as on
        the CPU).

        Args:
            index: which offspring: a (k,) integer tensor, a slice, or None for all P.
            device: where to build them; None: the CPU.

        Returns:
            A (k, D) tensor of their parameters.
        """
        if index is None:
            index = slice(None)
        offsets = self.offsets[self.noise_index[index]]
        eps = self.noise.get(offsets, self.center.shape[0], device)
        signs = self.signs[index, None].to(eps.device)
        return self.center.to(eps.device) + self.sigma * signs * eps


@dataclass
class Measurement:
    """A centre a strategy wants measured: ``episodes`` noiseless episodes of ``params``, seeded as
    generation ``generation``'s centre episodes of run ``seed``; ``tag`` tells its evaluation apart from the
    generation's others (``a3``: agent 3, ``init``: the first policy).

    Args:
        params: the centre, a (D,) tensor (a copy: the strategy may step its own).
        seed: the run's seed.
        generation: the generation whose centre-episode seeds are used.
        episodes: how many episodes.
        tag: names the evaluation.
    """

    params: Tensor
    seed: int
    generation: int
    episodes: int
    tag: str


@dataclass
class Request:
    """What a strategy's ``ask`` hands the evaluation: the offspring, and either the noiseless episodes of
    their centre to run beside them (``center_episodes``, OpenES) or that centre's episodes measured before
    (``center``, NS-ES's agent and ME-ES's chain, whose choice of parent needed them).

    Args:
        offspring: the generation's offspring.
        center_episodes: the centre's episodes run beside the offspring, in their stream; 0: none.
        center: the centre's episodes, already measured; None where ``center_episodes`` measure it.
        phase: which of the method's phases ranks the offspring (``Selection``); None: every objective.
        parent: which of the strategy's centres the offspring came from (the strategy's own bookkeeping).

    Raises:
        ValueError: both or neither of ``center_episodes`` and ``center`` given.
    """

    offspring: Offspring
    center_episodes: int = 0
    center: Evaluation | None = None
    phase: str | None = None
    parent: int = 0

    def __post_init__(self) -> None:
        if (self.center_episodes > 0) == (self.center is not None):
            raise ValueError(
                f"a request measures its centre once: center_episodes={self.center_episodes} and center "
                f"{'given' if self.center is not None else 'None'}; give center_episodes > 0 or center"
            )


def sample(
    center: Tensor,
    noise: NoiseTable,
    population: int,
    sigma: float,
    mirrored: bool,
    seed: int,
    generation: int,
) -> Offspring:
    """The offspring of ``center`` for (seed, generation): noise offsets drawn on the noise stream.

    Args:
        center: the centre μ, a (D,) tensor (copied into the offspring).
        noise: the noise table.
        population: the number of offspring P.
        sigma: the noise's standard deviation σ.
        mirrored: whether to draw P/2 noise vectors and take each with both signs.
        seed: the run's seed.
        generation: the generation's number.

    Returns:
        The offspring: the mirrored ones in two halves, +ε_i first, then −ε_i in the same order.
    """
    gen = generator(seed, generation, NOISE_STREAM)
    n_noise = population // 2 if mirrored else population
    offsets = noise.sample_offsets(n_noise, center.shape[0], gen)
    if mirrored:
        signs = torch.cat([torch.ones(n_noise), -torch.ones(n_noise)])
        noise_index = torch.arange(population) % n_noise
    else:
        signs = torch.ones(n_noise)
        noise_index = torch.arange(n_noise)
    return Offspring(center.detach().clone(), sigma, offsets, signs, noise_index, noise, seed, generation)


def gradient(offspring: Offspring, utilities: Tensor) -> Tensor:
    """g = (1/(P σ)) Σ_i u_i s_i ε_i: mirrored pairs are folded into one weight per noise vector.

    Args:
        offspring: the generation's offspring.
        utilities: their utilities u, a (P,) tensor.

    Returns:
        g, a (D,) tensor of the centre's dtype.

    Raises:
        ValueError: ``utilities`` is not of shape (P,).
    """
    if utilities.shape != (offspring.size,):
        raise ValueError(f"expected {offspring.size} utilities, got shape {tuple(utilities.shape)}")
    weights = torch.zeros(offspring.offsets.shape[0], dtype=torch.float64)
    weights.index_add_(0, offspring.noise_index, utilities.double() * offspring.signs.double())
    grad = offspring.noise.weighted_sum(offspring.offsets, weights, offspring.center.shape[0])
    return (grad / (offspring.size * offspring.sigma)).to(offspring.center.dtype)


def ascend(optimizer: torch.optim.Optimizer, center: Tensor, grad: Tensor) -> None:
    """One optimizer step that ascends g (the optimizer minimises, so it is given −g).

    Args:
        optimizer: the centre's optimizer.
        center: the centre, a (D,) tensor the optimizer holds; stepped in place.
        grad: g, the (D,) ascent direction.
    """
    optimizer.zero_grad(set_to_none=False)
    center.grad = -grad
    optimizer.step()


def check_sampling(population: int, sigma: float, mirrored: bool, center_episodes: int, seed: int) -> None:
    """The sampling settings every ES strategy takes, each checked in one line.

    Args:
        population: the number of offspring P, at least 2, even when mirrored.
        sigma: σ, above 0.
        mirrored: a bool.
        center_episodes: at least 1.
        seed: an integer of 64 bits.

    Raises:
        ValueError: a setting that is not allowed, named.
    """
    checks.integer("population", population, low=2)
    checks.real("sigma", sigma, low=0.0, strict=True)
    checks.boolean("mirrored", mirrored)
    checks.integer("center_episodes", center_episodes, low=1)
    check_seed("seed", seed)
    if mirrored and population % 2:
        raise ValueError(
            f"population={population} is not allowed with mirrored sampling; it must be even "
            "(or mirrored=false)"
        )


def initial_center(init_params: InitParams, seed: int, index: int) -> Tensor:
    """Centre ``index``'s θ_0, drawn with (seed, index) on the init stream (centre 0: the run's θ_0).

    Args:
        init_params: draws the task's initial parameters from a generator.
        seed: the run's seed.
        index: the centre's index (an agent's number).

    Returns:
        A (D,) tensor that requires no gradient.
    """
    return init_params(generator(seed, index, INIT_STREAM)).clone().requires_grad_(False)
