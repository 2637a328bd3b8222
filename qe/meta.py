"""Conti et al.'s meta-population: M agents, each with its own centre θ^m and optimizer.

Each generation one agent m is chosen with probability p_m = N(b(θ^m), A) / Σ_j N(b(θ^j), A), the novelty
of its centre's BC against the novelty archive A, and only θ^m is updated. Each agent's centre is measured
(``center_episodes`` noiseless episodes) when it is created and after each of its updates, and that BC
joins the archive then, as in Conti et al.'s code. With M = 1 there is nothing to choose: the one agent's
centre is measured in the generation's own stream of episodes, as without a meta-population.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import torch
from torch import Tensor

from objectives import Novelty

from .evaluation import Evaluation, valid_mask
from .seeding import AGENT_STREAM, INIT_STREAM, generator

NOVELTY_KEY = "novelty"  # the objective whose archive scores the agents


def check_agents(size: int, objectives: Mapping[str, object]) -> None:
    """M >= 1, and M > 1 only where an objective named ``novelty`` can score the agents."""
    if int(size) != size or size < 1:
        raise ValueError(f"objective.agents must be an integer >= 1, got {size}")
    if size > 1 and not isinstance(objectives.get(NOVELTY_KEY), Novelty):
        raise ValueError(
            f"objective.agents={size} chooses agents by novelty: it needs a Novelty objective named "
            f"{NOVELTY_KEY!r} (objective=novelty, novelty_fitness, novelty_fitness_adaptive); "
            f"objectives here: {list(objectives)}"
        )


@dataclass
class Agent:
    """One agent: its centre θ^m, its optimizer, and its current centre's episodes once measured."""

    center: Tensor
    optimizer: torch.optim.Optimizer
    measured: Evaluation | None = None

    def state_dict(self) -> dict:
        ev = self.measured
        return {
            "center": self.center.detach().clone(),
            "optimizer": self.optimizer.state_dict(),
            "measured": None if ev is None else {"fitness": ev.fitness, "bc": ev.bc, "extras": ev.extras},
        }

    def load_state_dict(self, state: dict) -> None:
        self.center.data.copy_(state["center"])
        self.optimizer.load_state_dict(state["optimizer"])
        m = state["measured"]
        self.measured = (
            None
            if m is None
            else Evaluation(torch.arange(m["fitness"].numel()), m["fitness"], m["bc"], dict(m["extras"]))
        )


class MetaPopulation:
    """M agents; ``choose`` picks the one to update this generation from (seed, generation) alone, so
    every rank and every split of the work picks the same one."""

    def __init__(self, agents: list[Agent], objectives: Mapping[str, object]) -> None:
        check_agents(len(agents), objectives)
        self.agents = agents
        self.novelty: Novelty | None = objectives.get(NOVELTY_KEY) if len(agents) > 1 else None

    @classmethod
    def create(
        cls,
        size: int,
        init_params: Callable[[torch.Generator], Tensor],
        make_optimizer: Callable[[list[Tensor]], torch.optim.Optimizer],
        seed: int,
        objectives: Mapping[str, object],
    ) -> MetaPopulation:
        """``size`` agents; agent m starts from θ^m_0 drawn with (seed, m) on the init stream (agent 0 from
        the run's θ_0, so M = 1 is the plain run). Agents are scored by the objective named ``novelty``."""
        check_agents(size, objectives)
        agents = []
        for m in range(int(size)):
            center = init_params(generator(seed, m, INIT_STREAM)).clone().requires_grad_(False)
            agents.append(Agent(center, make_optimizer([center])))
        return cls(agents, objectives)

    @property
    def size(self) -> int:
        return len(self.agents)

    def unmeasured(self) -> list[int]:
        """Agents whose current centre has not been measured yet (with M > 1: all of them at the start)."""
        return [m for m, a in enumerate(self.agents) if a.measured is None] if self.size > 1 else []

    def probabilities(self) -> Tensor:
        """p_m ∝ novelty of agent m's centre BC (the mean over its measured episodes) against the archive;
        uniform where every novelty is 0."""
        if self.size == 1:
            return torch.ones(1, dtype=torch.float64)
        bcs = torch.stack([a.measured.bc[valid_mask(a.measured)].double().mean(dim=0) for a in self.agents])
        novelty = self.novelty.novelty(bc=torch.nan_to_num(bcs, nan=0.0))
        total = float(novelty.sum())
        if total <= 0:
            return torch.full((self.size,), 1.0 / self.size, dtype=torch.float64)
        return novelty / total

    def choose(self, seed: int, generation: int) -> int:
        """The agent updated in ``generation``."""
        if self.size == 1:
            return 0
        draw = generator(seed, generation, AGENT_STREAM)
        return int(torch.multinomial(self.probabilities(), 1, generator=draw))

    def state_dict(self) -> list[dict]:
        return [a.state_dict() for a in self.agents]

    def load_state_dict(self, state: list[dict]) -> None:
        if len(state) != self.size:
            raise ValueError(f"the state holds {len(state)} agents, not {self.size}")
        for agent, s in zip(self.agents, state, strict=True):
            agent.load_state_dict(s)


def agents_state(checkpoint: dict) -> list[dict]:
    """The agents' states in a checkpoint (older checkpoints held one centre and optimizer at the top)."""
    if "agents" in checkpoint:
        return checkpoint["agents"]
    return [{"center": checkpoint["center"], "optimizer": checkpoint["optimizer"], "measured": None}]


def best_center(checkpoint: dict) -> Tensor:
    """The centre to show from a checkpoint: the one agent's, or with M > 1 the best-measured agent's."""
    agents = agents_state(checkpoint)
    if len(agents) == 1:
        return agents[0]["center"]

    def score(agent: dict) -> float:  # unmeasured (a generation-0 checkpoint) last: then the first agent
        return -math.inf if agent["measured"] is None else float(agent["measured"]["fitness"].nanmean())

    return max(agents, key=score)["center"]
