"""A strategy of one's own: a MAP-Elites grid of policies that chooses where ES searches next.

Every ``switch_every`` generations the strategy picks a parent uniformly among the grid's elites (from the
run's seed and the generation alone, so every rank picks the same one) and starts a fresh optimizer
there; each generation steps that centre with the ES gradient, measures the new centre, and offers it to
the grid: a cell over the BC takes it if empty or if the new centre is fitter than its elite.
"""

import torch
from torch import Tensor

from qe import checks
from qe.algorithm.es import (
    InitParams,
    MakeOptimizer,
    Offspring,
    ascend,
    check_sampling,
    gradient,
    initial_center,
    sample,
)
from qe.algorithm.noise import NoiseTable
from qe.algorithm.strategy import Strategy
from qe.evaluation.records import valid_mask
from qe.parts import Generation, Run
from qe.seeding import generator

PARENT_STREAM = 101  # a stream of its own for the parent's draw


class EliteArchive(Strategy):
    """A grid of ``cells`` × ``cells`` over the BC square [−``extent``, ``extent``]², one elite per cell."""

    def __init__(
        self, cells: int, extent: float, switch_every: int, population: int, sigma: float, mirrored: bool,
        center_episodes: int, seed: int, noise: NoiseTable, optimizer: MakeOptimizer, init_params: InitParams,
    ) -> None:  # fmt: skip
        self.cells = checks.integer("cells", cells, low=1)
        self.extent = checks.real("extent", extent, low=0.0, strict=True)
        self.switch_every = checks.integer("switch_every", switch_every, low=1)
        check_sampling(population, sigma, mirrored, center_episodes, seed)
        self.population, self.sigma, self.mirrored = population, sigma, mirrored
        self.center_episodes, self.seed, self.noise, self.make_optimizer = (
            center_episodes,
            seed,
            noise,
            optimizer,
        )
        self.current = initial_center(init_params, seed, 0)
        self.optimizer = optimizer([self.current])
        self.elites: dict[int, tuple[Tensor, float]] = {}  # cell → (centre, its measured fitness)

    def start(self, run: Run) -> None:
        self.measure = run.measure

    def cell(self, bc: Tensor) -> int:
        scaled = ((bc + self.extent) / (2 * self.extent) * self.cells).long().clamp(0, self.cells - 1)
        return int(scaled[0] * self.cells + scaled[1])

    def ask(self, generation: int) -> Offspring:
        if generation % self.switch_every == 0 and self.elites:
            draw = generator(self.seed, generation, PARENT_STREAM)
            keys = sorted(self.elites)
            parent = self.elites[keys[int(torch.randint(len(keys), (1,), generator=draw))]][0]
            self.current = parent.clone()
            self.optimizer = self.make_optimizer([self.current])
        settings = (self.population, self.sigma, self.mirrored, self.seed, generation, self.center_episodes)
        return sample(self.current, self.noise, *settings)

    def tell(self, offspring: Offspring, utilities: Tensor) -> Tensor:
        grad = gradient(offspring, utilities)
        ascend(self.optimizer, self.current, grad)
        return grad

    def update(self, gen: Generation) -> None:
        """The new centre, measured as the next generation's, offered to its cell."""
        measured = self.measure(self.current, self.seed, gen.index + 1, self.center_episodes, "elite")
        valid = valid_mask(measured)
        bc, fitness = measured.bc[valid].double().mean(dim=0), float(measured.fitness[valid].double().mean())
        cell = self.cell(bc)
        if cell not in self.elites or fitness > self.elites[cell][1]:
            self.elites[cell] = (self.current.detach().clone(), fitness)

    def metrics(self) -> dict[str, float]:
        return {"elites": float(len(self.elites))}

    @property
    def center(self) -> Tensor:
        """The fittest elite (the current centre before the grid holds any)."""
        return max(self.elites.values(), key=lambda e: e[1])[0] if self.elites else self.current

    def state_dict(self) -> dict:
        cells = sorted(self.elites)
        return {
            "center": self.center.detach().clone(),
            "current": self.current.detach().clone(),
            "optimizer": self.optimizer.state_dict(),
            "cells": cells,
            "elites": [self.elites[c][0] for c in cells],
            "fitness": [self.elites[c][1] for c in cells],
        }

    def load_state_dict(self, state: dict) -> None:
        self.current.data.copy_(state["current"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.elites = {
            c: (e.clone(), f)
            for c, e, f in zip(state["cells"], state["elites"], state["fitness"], strict=True)
        }
