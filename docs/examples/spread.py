"""An objective of one's own: how far each offspring's behaviour lies from the population's median."""

from torch import Tensor

from qe.objectives import Objective


class Spread(Objective):
    """Score = the L1 distance from BC_i to the offspring's median BC, higher is better."""

    def __call__(self, *, fitness: Tensor, bc: Tensor, **extras: Tensor) -> Tensor:
        return (bc - bc.median(dim=0).values).abs().sum(dim=1).double()
