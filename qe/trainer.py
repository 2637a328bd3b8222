"""The ES training loop, top to bottom.

params → offspring → rollouts → (fitness, BC) → scores → utilities → gradient → optimizer, once per
generation, then metrics, population snapshots and a checkpoint. With a meta-population (Conti et al.'s
M agents) each generation first chooses the agent whose centre and optimizer this path uses.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import torch
from torch import Tensor
from tqdm import tqdm

from . import stopping
from .distributed import DistContext
from .es import MirroredES
from .evaluation import valid_mask
from .evaluator import EvaluationError, Evaluator
from .loggers import LocalLogger, Logger
from .meta import MetaPopulation, agents_state
from .outputs import RunOutputs
from .selection import Selection
from .tasks import Evaluation, Task

# The metrics row's entries measured on the clock (they differ between runs of the same seeds):
# ``eval_balance`` is the mean over ranks of their busy seconds in the generation's evaluation over the
# longest's (1 with one rank; the generation waits for the last rank, so 1 − it is the tail's idle share).
TIMING_KEYS = ("wall_s", "steps_per_s", "eval_balance")


def population_metrics(ev: Evaluation) -> dict:
    """Summaries over the valid offspring: mean/max fitness, evolvability = trace of the BC covariance,
    and how many episodes were invalid."""
    valid = valid_mask(ev)
    fitness, bc = ev.fitness[valid], ev.bc[valid].double()
    row = {
        "fitness_mean": float(fitness.mean()),
        "fitness_max": float(fitness.max()) if fitness.numel() else float("nan"),
        "fitness_std": float(fitness.std()),
        "evolvability": float(bc.var(dim=0, unbiased=False).sum()),
        "bc_mean": bc.mean(dim=0).tolist(),
        "invalid_episodes": int((~valid).sum()),
    }
    if "escaped" in ev.extras:
        row["escaped_frac"] = float(ev.extras["escaped"][valid].float().mean())
    return row


def task_state(checkpoint: dict) -> dict:
    """The task's state in a checkpoint (older checkpoints kept the observation statistics at the top)."""
    if "task" in checkpoint:
        return checkpoint["task"]
    return {"obs_norm": checkpoint["obs_norm"]} if checkpoint.get("obs_norm") is not None else {}


class Trainer:
    """Runs ``generations`` ES generations of ``task``, ranking offspring by ``selection``.

    Its checkpoint (``state_dict``) is composed of its parts' states: each agent's centre μ and optimizer
    (one agent unless ``agents`` > 1), the task's (observation statistics), the selection's (objectives
    and ranker), the logger's, the metrics rows it covers, and the run's ``identity`` (the config keys
    that define it: a resume compares them).
    """

    def __init__(
        self,
        task: Task,
        selection: Selection,
        es: MirroredES,
        make_optimizer: Callable[[list[Tensor]], torch.optim.Optimizer],
        outputs: RunOutputs,
        seed: int = 0,
        generations: int = 100,
        center_episodes: int = 1,
        population_every: int = 10,
        progress: bool = True,
        logger: Logger | None = None,
        context: DistContext | None = None,
        agents: int = 1,
        identity: dict | None = None,
        worker_timeout_s: float | None = None,
    ) -> None:
        self.task, self.selection, self.es = task, selection, es
        self.outputs = outputs
        self.context = context
        self.is_main = context is None or context.is_main
        self.evaluator = Evaluator(task, es.noise, context, worker_timeout_s)
        self.seed, self.generations = int(seed), int(generations)
        self.center_episodes, self.population_every = int(center_episodes), int(population_every)
        self.progress = progress and self.is_main
        self.logger = logger or LocalLogger()
        self.es.noise.check_dim(task.num_params)
        self.meta = MetaPopulation.create(
            agents, task.init_params, make_optimizer, self.seed, selection.objectives
        )
        self.identity = identity or {}
        self.generation = 0
        self.env_steps = 0
        self.wall_s = 0.0
        self.rows: list[dict] = []  # every generation's metrics row so far
        self.last: Evaluation | None = None

    @property
    def center(self) -> Tensor:
        """The first agent's centre μ (the run's only one unless ``agents`` > 1)."""
        return self.meta.agents[0].center

    def state_dict(self) -> dict:
        return {
            "generation": self.generation,
            "agents": self.meta.state_dict(),
            "task": self.task.state_dict(),
            "env_steps": self.env_steps,
            "wall_s": self.wall_s,
            "torch_rng": torch.get_rng_state(),
            "seed": self.seed,
            "method": self.selection.describe(),
            "config": dict(self.identity),
            "selection": self.selection.state_dict(),
            "logger": self.logger.state_dict(),
            "metrics": list(self.rows),
        }

    def load_state_dict(self, state: dict) -> None:
        self.meta.load_state_dict(agents_state(state))
        self.task.load_state_dict(task_state(state))
        if "selection" in state:  # checkpoints written before selection kept state have none
            self.selection.load_state_dict(state["selection"])
        self.generation, self.env_steps, self.wall_s = (
            state["generation"],
            state["env_steps"],
            state["wall_s"],
        )
        self.rows = list(state.get("metrics", []))
        torch.set_rng_state(state["torch_rng"])

    def step(self) -> dict:
        """One generation; returns its metrics row."""
        g, t0 = self.generation, time.perf_counter()
        steps = sum(self.measure(m, g).steps for m in self.meta.unmeasured())
        m = self.meta.choose(self.seed, g)
        agent = self.meta.agents[m]
        offspring = self.es.ask(agent.center, self.seed, g)
        if self.meta.size == 1:
            ev, center_ev = self.evaluator.generation(offspring, self.seed, g, self.center_episodes)
            self.selection.observe(center_ev, g)
            steps += center_ev.steps
        else:  # the chosen agent's centre was measured when it was created or last updated
            ev, _ = self.evaluator.generation(offspring, self.seed, g, 0)
            center_ev = agent.measured
        balance = self.evaluator.balance  # of the offspring's evaluation, before any centre is measured
        if not bool(valid_mask(ev).any()):
            raise EvaluationError(
                f"every one of the {ev.fitness.numel()} offspring of generation {g} is invalid (a non-finite "
                "fitness, BC or observation): the run stops here, its last checkpoint kept"
            )
        utilities = self.selection.utilities(ev, g)
        grad = self.es.gradient(offspring, utilities)
        self.es.step(agent.optimizer, agent.center, grad)
        self.selection.update(ev, center_ev, g)
        self.task.update(ev, g)
        if self.meta.size > 1:
            steps += self.measure(m, g + 1).steps
        dt = time.perf_counter() - t0
        steps += ev.steps
        self.env_steps += steps
        self.wall_s += dt
        self.generation = g + 1
        self.last = ev
        row = {"generation": g, **population_metrics(ev)}
        row.update(
            center_fitness=float(center_ev.fitness[valid_mask(center_ev)].mean()),
            grad_norm=float(grad.norm()),
            center_norm=float(agent.center.norm()),
            env_steps=self.env_steps,
            wall_s=round(self.wall_s, 4),
            steps_per_s=round(steps / dt, 1) if dt > 0 else 0.0,
            eval_balance=round(balance, 4),
            **self.selection.metrics(),
        )
        if self.meta.size > 1:
            row["agent"] = m
        return row

    def measure(self, m: int, generation: int) -> Evaluation:
        """Agent m's centre episodes (seeded as ``generation``'s), kept for choosing and logging; its BC
        joins the selection's state as a new policy's (Conti et al.'s archive)."""
        agent = self.meta.agents[m]
        agent.measured = self.evaluator.center(
            agent.center, self.seed, generation, self.center_episodes, tag=f"a{m}"
        )
        self.selection.observe(agent.measured, generation)
        return agent.measured

    def walls(self) -> np.ndarray | None:
        """The task's walls as (x0, x1, y0, y1) rows, or None where it has none."""
        walls = self.task.walls
        return walls.numpy() if walls is not None and len(walls) else None

    def save_population(self, generation: int, ev: Evaluation) -> None:
        """Offspring fitness, BC and extras of ``generation`` (and the walls, for figures)."""
        arrays = {"fitness": ev.fitness, "bc": ev.bc, **ev.extras}
        walls = self.walls()
        if walls is not None:
            arrays["walls"] = torch.as_tensor(walls)
        self.outputs.save_population(generation, arrays)

    def run(self) -> list[dict]:
        """Train to ``generations`` from wherever the state is; returns the metrics rows of this call."""
        rows = []
        # No bar at all without progress: even a disabled tqdm makes a multiprocessing lock, which a worker
        # killed mid-run leaves behind for the resource tracker to warn about at the run's end.
        bar = None
        if self.progress:
            bar = tqdm(
                total=self.generations, initial=self.generation, desc="generations", dynamic_ncols=True
            )
        while self.generation < self.generations:
            stopping.check()
            row = self.step()
            g = row["generation"]
            rows.append(row)
            self.rows.append(row)
            if not self.is_main:
                continue
            self.outputs.append_metrics(row)
            self.logger.log_metrics(row, g)
            if g % self.population_every == 0 or self.generation == self.generations:
                self.save_population(g, self.last)
                self.logger.log_population(g, self.last.bc.numpy(), self.walls())
            self.outputs.save_checkpoint(self.state_dict())
            if bar is not None:
                bar.set_postfix(
                    fit=f"{row['fitness_mean']:.3g}",
                    evo=f"{row['evolvability']:.3g}",
                    sps=f"{row['steps_per_s']:.0f}",
                    refresh=False,
                )
                bar.update(1)
        if bar is not None:
            bar.close()
        return rows
