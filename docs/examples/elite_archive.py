"""A strategy of one's own: a MAP-Elites grid of policies that chooses where ES searches next.

Every ``switch_every`` generations the strategy picks a parent uniformly among the grid's elites (from the
run's seed and the generation alone, so every rank picks the same one) and starts a fresh optimizer
there; each generation steps that centre with the ES gradient, measures the new centre, and offers it to
the grid: a cell over the BC takes it if empty or if the new centre is fitter than its elite. It never runs
an episode: ``measurements`` names the centre it wants measured, and the trainer hands back the episodes.
"""

import torch
from torch import Tensor

from qe import checks
from qe.algorithm.es import (
    InitParams,
    MakeOptimizer,
    Measurement,
    Request,
    Sampling,
    adam,
    ascend,
    gradient,
    initial_center,
)
from qe.algorithm.strategy import Strategy
from qe.evaluation.records import Evaluation, valid_mask
from qe.seeding import generator

PARENT_STREAM = 101  # a stream of its own for the parent's draw


class EliteArchive(Strategy):
    """A grid of ``cells`` × ``cells`` over the BC square [−``extent``, ``extent``]², one elite per cell."""

    def __init__(
        self, init_params: InitParams, cells: int = 10, extent: float = 40.0, switch_every: int = 10,
        sampling: Sampling | None = None, optimizer: MakeOptimizer = adam,
    ) -> None:  # fmt: skip
        self.cells = checks.integer("cells", cells, low=1)
        self.extent = checks.real("extent", extent, low=0.0, strict=True)
        self.switch_every = checks.integer("switch_every", switch_every, low=1)
        self.sampling = sampling if sampling is not None else Sampling()
        self.make_optimizer = optimizer
        self.current = initial_center(init_params, self.sampling.seed, 0)
        self.optimizer = optimizer([self.current])
        self.elites: dict[int, tuple[Tensor, float]] = {}  # cell → (centre, its measured fitness)
        self.stepped = False  # the current centre moved since it was last measured

    def cell(self, bc: Tensor) -> int:
        scaled = ((bc + self.extent) / (2 * self.extent) * self.cells).long().clamp(0, self.cells - 1)
        return int(scaled[0] * self.cells + scaled[1])

    def ask(self, generation: int) -> Request:
        if generation % self.switch_every == 0 and self.elites:
            draw = generator(self.sampling.seed, generation, PARENT_STREAM)
            keys = sorted(self.elites)
            parent = self.elites[keys[int(torch.randint(len(keys), (1,), generator=draw))]][0]
            self.current = parent.clone()
            self.optimizer = self.make_optimizer([self.current])
        offspring = self.sampling.sample(self.current, generation)
        return Request(offspring, center_episodes=self.sampling.center_episodes)

    def tell(self, request: Request, utilities: Tensor, evaluation: Evaluation) -> Tensor:
        grad = gradient(request.offspring, utilities)
        ascend(self.optimizer, self.current, grad)
        self.stepped = True
        return grad

    def measurements(self, generation: int) -> list[Measurement]:
        """The new centre, after a step, measured as the next generation's."""
        return [self.sampling.measurement(self.current, generation, "elite")] if self.stepped else []

    def measured(self, measurements: list[Measurement], evaluations: list[Evaluation]) -> None:
        """The new centre's episodes: offered to its cell."""
        (measured,) = evaluations
        self.stepped = False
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
