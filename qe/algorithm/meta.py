"""Conti et al.'s meta-population (NS-ES and kin): M agents, each with its own centre θ^m and optimizer.

Each generation one agent m is chosen with probability p_m = N(b(θ^m), A) / Σ_j N(b(θ^j), A), the novelty
of its centre's BC against the novelty archive A, and only θ^m is updated. Each agent's centre is measured
(``center_episodes`` noiseless episodes) when it is created and after each of its updates, as in Conti et
al.'s code: ``measurements`` names the agents whose centre has not been measured since it last moved, and
the trainer shows each measurement to every part (the archive takes the BC then) before handing it back
(``measured``). The novelty objective that scores the agents is given to the strategy; it is the method's
own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from qe import checks
from qe.evaluation.records import Evaluation, valid_mask
from qe.objectives import Novelty
from qe.seeding import AGENT_STREAM, generator

from .es import (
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
from .strategy import Strategy


@dataclass
class Agent:
    """One agent: its centre θ^m, its optimizer, and its current centre's episodes once measured.

    Args:
        center: the agent's centre θ^m, a (D,) tensor its optimizer steps.
        optimizer: the centre's optimizer.
        measured: the episodes of its current centre; None before the first measurement.
    """

    center: Tensor
    optimizer: torch.optim.Optimizer
    measured: Evaluation | None = None

    def state_dict(self) -> dict:
        """The agent's centre, optimizer and measurement, for the checkpoint.

        Returns:
            ``{"center", "optimizer", "measured"}``, the measurement as ``Evaluation.outcomes`` (or None).
        """
        return {
            "center": self.center.detach().clone(),
            "optimizer": self.optimizer.state_dict(),
            "measured": None if self.measured is None else self.measured.outcomes(),
        }

    def load_state_dict(self, state: dict) -> None:
        """Restores what ``state_dict`` returned, the centre in place.

        Args:
            state: an ``Agent.state_dict``.
        """
        self.center.data.copy_(state["center"])
        self.optimizer.load_state_dict(state["optimizer"])
        saved = state["measured"]
        self.measured = None if saved is None else Evaluation.from_outcomes(saved)

    def fitness(self) -> float:
        """The mean fitness of its measured episodes (−inf before the first measurement).

        Returns:
            The mean of the measured episodes' fitness, NaNs left out; −inf before the first measurement.
        """
        return -math.inf if self.measured is None else float(self.measured.fitness.nanmean())


class MetaPopulation(Strategy):
    """M agents behind one ``ask``/``tell``: ``ask`` chooses the agent to update from (seed, generation)
    and its measured centres alone, so every rank and every split of the work picks the same one; agent m
    starts from θ^m_0 drawn with (seed, m) on the init stream (agent 0 from the run's θ_0).

    Args:
        init_params: draws the task's initial parameters from a generator.
        novelty: the method's novelty objective, whose archive scores the agents' centres.
        agents: the number of agents M, at least 1 (Conti et al.'s 5).
        sampling: how the offspring are drawn (the paper's by default).
        optimizer: builds each agent's optimizer from its list of tensors (the paper's Adam).
    """

    objective_arguments = ("novelty",)

    def __init__(
        self,
        init_params: InitParams,
        novelty: Novelty,
        agents: int = 5,
        sampling: Sampling | None = None,
        optimizer: MakeOptimizer = adam,
    ) -> None:
        checks.integer("agents", agents, low=1)
        if not isinstance(novelty, Novelty):
            raise ValueError(
                f"novelty={type(novelty).__name__} is not allowed; it must name a Novelty objective of the "
                "method, whose archive scores the agents"
            )
        self.novelty = novelty
        self.sampling = sampling if sampling is not None else Sampling()
        self.agents = []
        for m in range(agents):
            center = initial_center(init_params, self.sampling.seed, m)
            self.agents.append(Agent(center, optimizer([center])))
        self.chosen = 0

    @classmethod
    def centers_kept(cls, settings: dict) -> int:
        """The agents M of these settings (a bad value counts 1: the constructor names it).

        Args:
            settings: the strategy's config node, as a dict.

        Returns:
            M.
        """
        agents = settings.get("agents", 5)
        return agents if checks.is_integer(agents) and agents > 0 else 1

    def unmeasured(self) -> list[int]:
        """The agents whose current centre has no measurement (every one at the start; the agent just
        stepped, after a ``tell``).

        Returns:
            Their indices, in order.
        """
        return [m for m, agent in enumerate(self.agents) if agent.measured is None]

    def measurements(self, generation: int) -> list[Measurement]:
        """The unmeasured agents' centres, seeded as ``generation``'s centre episodes (tagged ``a<m>``).

        Args:
            generation: the generation whose centre-episode seeds are used.

        Returns:
            One measurement per unmeasured agent, in order.
        """
        measure = self.sampling.measurement
        return [measure(self.agents[m].center, generation, f"a{m}") for m in self.unmeasured()]

    def measured(self, measurements: list[Measurement], evaluations: list[Evaluation]) -> None:
        """Each unmeasured agent's episodes, in the order ``measurements`` named them.

        Args:
            measurements: what ``measurements`` returned.
            evaluations: their episodes.
        """
        for m, evaluation in zip(self.unmeasured(), evaluations, strict=True):
            self.agents[m].measured = evaluation

    def probabilities(self) -> Tensor:
        """p_m ∝ novelty of agent m's centre BC (the mean over its measured episodes) against the archive;
        uniform where every novelty is 0.

        Returns:
            p, a float64 tensor (M,) that sums to 1.
        """
        if len(self.agents) == 1:
            return torch.ones(1, dtype=torch.float64)
        bcs = torch.stack([a.measured.bc[valid_mask(a.measured)].double().mean(dim=0) for a in self.agents])
        bcs = torch.nan_to_num(bcs, nan=0.0)
        novelty = self.novelty(fitness=torch.zeros(len(bcs), dtype=torch.float64), bc=bcs)
        total = float(novelty.sum())
        if total <= 0:
            return torch.full((len(self.agents),), 1.0 / len(self.agents), dtype=torch.float64)
        return novelty / total

    def ask(self, generation: int) -> Request:
        """Chooses agent m with probability p_m (``probabilities``, drawn on the agent stream) and draws P
        offspring around θ^m.

        Args:
            generation: the generation's number.

        Returns:
            The request: the offspring, with ``parent`` = m and the agent's measurement as their centre's.

        Raises:
            RuntimeError: an agent is not measured yet (``measurements`` first).
        """
        if self.unmeasured():
            raise RuntimeError(
                f"agents {self.unmeasured()} are not measured: ask for generation {generation} after "
                "measured(measurements(generation), ...)"
            )
        draw = generator(self.sampling.seed, generation, AGENT_STREAM)
        self.chosen = int(torch.multinomial(self.probabilities(), 1, generator=draw))
        agent = self.agents[self.chosen]
        offspring = self.sampling.sample(agent.center, generation)
        return Request(offspring, center=agent.measured, parent=self.chosen)

    def tell(self, request: Request, utilities: Tensor, evaluation: Evaluation | None = None) -> Tensor:
        """One optimizer step of the parent agent's centre along g; its measurement is then stale
        (``measurements`` names it again).

        Args:
            request: what ``ask`` returned.
            utilities: the ranker's u, a (P,) tensor.
            evaluation: the offspring's episodes (unused).

        Returns:
            g, the (D,) ascent direction.
        """
        agent = self.agents[request.parent]
        grad = gradient(request.offspring, utilities)
        ascend(agent.optimizer, agent.center, grad)
        agent.measured = None
        return grad

    def metrics(self) -> dict[str, float]:
        """The chosen agent and its centre's norm, for the generation's row.

        Returns:
            ``{"center_norm": ‖θ^m‖, "agent": m}``.
        """
        return {"center_norm": float(self.agents[self.chosen].center.norm()), "agent": self.chosen}

    @property
    def center(self) -> Tensor:
        """The best-measured agent's centre (the first agent's before any measurement)."""
        return max(self.agents, key=Agent.fitness).center

    def state_dict(self) -> dict:
        """Every agent's state.

        Returns:
            ``{"agents": [Agent.state_dict, ...]}``.
        """
        return {"agents": [a.state_dict() for a in self.agents]}

    def load_state_dict(self, state: dict) -> None:
        """Restores every agent's state.

        Args:
            state: what ``state_dict`` returned.

        Raises:
            ValueError: the state holds another number of agents.
        """
        if len(state["agents"]) != len(self.agents):
            raise ValueError(f"the state holds {len(state['agents'])} agents, not {len(self.agents)}")
        for agent, s in zip(self.agents, state["agents"], strict=True):
            agent.load_state_dict(s)
