"""The ES step as pure tensor code: sample mirrored offspring, estimate the gradient, step Adam.

θ_i = μ + σ s_i ε_i, s_i = ±1 (P/2 noise vectors and their negatives when mirrored);
g = (1/(P σ)) Σ_i u_i s_i ε_i is the ascent direction; Adam minimises −g.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from .noise import NoiseTable
from .seeding import NOISE_STREAM, generator


@dataclass
class Offspring:
    """One generation's population, held as noise offsets and signs rather than P × D parameters."""

    center: Tensor
    sigma: float
    offsets: Tensor
    signs: Tensor
    noise_index: Tensor

    @property
    def size(self) -> int:
        return int(self.signs.shape[0])

    def params(self, noise: NoiseTable, index: Tensor | slice | None = None) -> Tensor:
        """θ_i for the offspring in ``index`` (all if None), materialised on demand."""
        if index is None:
            index = slice(None)
        eps = noise.get(self.offsets[self.noise_index[index]], self.center.shape[0])
        return self.center + self.sigma * self.signs[index, None] * eps


class MirroredES:
    """Ask/tell Evolution Strategy over an explicit centre μ with a torch optimizer.

    ``ask`` draws offspring from (seed, generation) alone; ``tell`` turns utilities into the ES
    gradient and steps the optimizer on −g.
    """

    def __init__(self, noise: NoiseTable, population: int, sigma: float, mirrored: bool = True) -> None:
        if sigma <= 0:
            raise ValueError(f"sigma must be > 0, got {sigma}")
        if population < 2:
            raise ValueError(f"population must be >= 2, got {population}")
        if mirrored and population % 2:
            raise ValueError(f"population must be even with mirrored sampling, got {population}")
        self.noise = noise
        self.population = int(population)
        self.sigma = float(sigma)
        self.mirrored = mirrored

    def ask(self, center: Tensor, seed: int, generation: int) -> Offspring:
        gen = generator(seed, generation, NOISE_STREAM)
        n_noise = self.population // 2 if self.mirrored else self.population
        offsets = self.noise.sample_offsets(n_noise, center.shape[0], gen)
        if self.mirrored:
            signs = torch.cat([torch.ones(n_noise), -torch.ones(n_noise)])
            noise_index = torch.arange(self.population) % n_noise
        else:
            signs = torch.ones(n_noise)
            noise_index = torch.arange(n_noise)
        return Offspring(center.detach().clone(), self.sigma, offsets, signs, noise_index)

    def gradient(self, offspring: Offspring, utilities: Tensor) -> Tensor:
        """g = (1/(P σ)) Σ_i u_i s_i ε_i: mirrored pairs are folded into one weight per noise vector."""
        if utilities.shape != (offspring.size,):
            raise ValueError(f"expected {offspring.size} utilities, got shape {tuple(utilities.shape)}")
        weights = torch.zeros(offspring.offsets.shape[0], dtype=torch.float64)
        weights.index_add_(0, offspring.noise_index, utilities.double() * offspring.signs.double())
        grad = self.noise.weighted_sum(offspring.offsets, weights, offspring.center.shape[0])
        return (grad / (offspring.size * self.sigma)).to(offspring.center.dtype)

    @staticmethod
    def step(optimizer: torch.optim.Optimizer, center: Tensor, grad: Tensor) -> None:
        """One optimizer step that ascends g (the optimizer minimises, so it is given −g)."""
        optimizer.zero_grad(set_to_none=False)
        center.grad = -grad
        optimizer.step()
