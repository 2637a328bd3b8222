"""A stateful objective: fitness plus a bonus for behaviours far from every policy seen so far.

Its archive is its state: each new policy's centre BC joins it when the policy is first measured
(``observe``), and the checkpoint keeps it (``state_dict``, ``load_state_dict``), so a resumed run scores
its offspring exactly as a run that never stopped.
"""

import torch
from torch import Tensor

from qe import checks
from qe.evaluation.records import Evaluation
from qe.objectives import Objective


class ArchiveBonus(Objective):
    """F_i + ``weight`` × the distance from BC_i to the nearest archived centre BC."""

    def __init__(self, weight: float) -> None:
        self.weight = checks.real("weight", weight, low=0.0)
        self.archive = torch.zeros(0, 2, dtype=torch.float64)

    def __call__(self, *, fitness: Tensor, bc: Tensor, **extras: Tensor) -> Tensor:
        if not len(self.archive):
            return fitness.double()
        nearest = torch.cdist(bc.double(), self.archive).min(dim=1).values
        return fitness.double() + self.weight * nearest

    def observe(self, center: Evaluation, generation: int) -> None:
        if center.bc.numel():
            self.archive = torch.cat([self.archive, center.bc.double().mean(dim=0, keepdim=True)])

    def metrics(self) -> dict[str, float]:
        return {"archive_size": float(len(self.archive))}

    def state_dict(self) -> dict:
        return {"archive": self.archive.clone()}

    def load_state_dict(self, state: dict) -> None:
        self.archive = state["archive"].clone()
