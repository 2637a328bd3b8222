"""OpenES (Salimans et al. 2017): one centre μ, mirrored offspring around it, the optimizer on −g."""

from __future__ import annotations

from torch import Tensor

from qe.evaluation.records import Evaluation

from .es import InitParams, MakeOptimizer, Request, Sampling, adam, ascend, gradient, initial_center
from .strategy import Strategy


class OpenES(Strategy):
    """μ_0 = the task's initial parameters drawn from (seed, 0) on the init stream; each generation P
    offspring θ_i = μ + σ s_i ε_i, and ``optimizer`` (Adam) steps μ on −g. The centre is measured by
    ``sampling.center_episodes`` noiseless episodes run beside its offspring, in their stream of episodes.

    Args:
        init_params: draws the task's initial parameters θ_0 from a generator.
        sampling: how the offspring are drawn (the paper's by default).
        optimizer: builds the optimizer of the centre from its list of tensors (the paper's Adam).
    """

    def __init__(
        self, init_params: InitParams, sampling: Sampling | None = None, optimizer: MakeOptimizer = adam
    ) -> None:
        self.sampling = sampling if sampling is not None else Sampling()
        self._center = initial_center(init_params, self.sampling.seed, 0)
        self.optimizer = optimizer([self._center])

    @property
    def center(self) -> Tensor:
        """The centre μ, a (D,) tensor (the searched centre itself, not a copy)."""
        return self._center

    def ask(self, generation: int) -> Request:
        """P offspring around μ, drawn for (seed, generation), μ measured beside them.

        Args:
            generation: the generation's number.

        Returns:
            The request: the offspring and ``center_episodes`` episodes of μ.
        """
        offspring = self.sampling.sample(self._center, generation)
        return Request(offspring, center_episodes=self.sampling.center_episodes)

    def tell(self, request: Request, utilities: Tensor, evaluation: Evaluation | None = None) -> Tensor:
        """One optimizer step of μ along g.

        Args:
            request: what ``ask`` returned.
            utilities: the ranker's u, a (P,) tensor.
            evaluation: the offspring's episodes (unused: g needs the utilities alone).

        Returns:
            g, the (D,) ascent direction.
        """
        grad = gradient(request.offspring, utilities)
        ascend(self.optimizer, self._center, grad)
        return grad

    def metrics(self) -> dict[str, float]:
        """The centre's norm for the generation's row.

        Returns:
            ``{"center_norm": ‖μ‖}``.
        """
        return {"center_norm": float(self._center.norm())}

    def state_dict(self) -> dict:
        """The centre and the optimizer's state.

        Returns:
            ``{"center": a copy of μ, "optimizer": the optimizer's state_dict}``.
        """
        return {"center": self._center.detach().clone(), "optimizer": self.optimizer.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        """Restores μ and the optimizer's state, in place.

        Args:
            state: what ``state_dict`` returned.
        """
        self._center.data.copy_(state["center"])
        self.optimizer.load_state_dict(state["optimizer"])
