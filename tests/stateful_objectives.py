"""A stateful objective for tests: its scores depend on what it saw in earlier generations."""

import torch

from qe.objectives import Objective


class ArchiveBonus(Objective):
    """F_i + ``weight`` × the distance from BC_i to the nearest archived centre BC (one per generation)."""

    def __init__(self, weight: float = 0.5) -> None:
        self.weight = float(weight)
        self.archive = torch.zeros(0, 2, dtype=torch.float64)
        self.generations: list[int] = []

    def __call__(self, *, fitness, bc, **extras):
        if not len(self.archive):
            return fitness.double()
        return fitness.double() + self.weight * torch.cdist(bc.double(), self.archive).min(dim=1).values

    def update(self, gen):
        self.archive = torch.cat([self.archive, gen.center.bc.double().mean(dim=0, keepdim=True)])
        self.generations.append(gen.index)

    def state_dict(self):
        return {"archive": self.archive.clone(), "generations": list(self.generations)}

    def load_state_dict(self, state):
        self.archive, self.generations = state["archive"].clone(), list(state["generations"])
