"""The ES training loop, top to bottom.

Each generation (``Trainer.step``): the centres the strategy must know before it draws are measured →
``request = strategy.ask(g)`` → rollouts of the offspring and their centre in one evaluator call →
(fitness, BC) → every part observes the measured centres → scores → utilities →
``strategy.tell(request, utilities, evaluation)`` (gradient, optimizer) → the parts' updates, in the one
order results depend on (``Trainer.update``) → the metrics row, population snapshots and a checkpoint. The
loop is the same for every strategy (one centre, a meta-population, an archive): what differs lives in the
strategy, which never runs an episode. Every part follows ``qe.parts``.
"""

from __future__ import annotations

import time
from pathlib import Path

import torch
from torch import Tensor
from tqdm import tqdm

from qe import checks, stopping
from qe.algorithm.selection import Selection
from qe.algorithm.strategy import Strategy
from qe.evaluation.records import Evaluation, valid_mask
from qe.evaluation.tasks import Task
from qe.parts import Generation, Part, Run, RunEnd

from .distributed import DistContext
from .evaluator import EvaluationError, Evaluator
from .figures import final_position_histogram
from .identity import code_identity
from .outputs import FORMAT, RunOutputs, check_format

# The metrics row's entries measured on the clock (they differ between runs of the same seeds):
# ``wall_s`` sums each generation's seconds since the row before it, its record (metrics, checkpoint,
# logger) included, from each process's first generation on (not its start-up); ``eval_balance`` is the
# mean over ranks of their busy seconds in the generation's evaluation over the longest's (1 with one
# rank; the generation waits for the last rank, so 1 − it is the tail's idle share).
TIMING_KEYS = ("wall_s", "steps_per_s", "eval_balance")


def population_metrics(ev: Evaluation) -> dict:
    """Summaries over the valid offspring: mean/max fitness, evolvability = trace of the BC covariance,
    the share of offspring whose BC another one has exactly (a population with no spread to rank), how
    many episodes were invalid, and for each per-episode value the task reports, the share of the
    offspring for which a flag holds (``escaped_frac``) or a number's mean (``distance_mean``).

    Args:
        ev: the generation's offspring episodes.

    Returns:
        The row's population entries, by name (``fitness_mean``, ``evolvability``, ``bc_mean``, ...).
    """
    valid = valid_mask(ev)
    fitness, bc = ev.fitness[valid], ev.bc[valid].double()
    _, inverse, counts = torch.unique(bc, dim=0, return_inverse=True, return_counts=True)
    row = {
        "fitness_mean": float(fitness.mean()),
        "fitness_max": float(fitness.max()) if fitness.numel() else float("nan"),
        "fitness_std": float(fitness.std()),
        "evolvability": float(bc.var(dim=0, unbiased=False).sum()),
        "bc_mean": bc.mean(dim=0).tolist(),
        "identical_bc_share": float((counts[inverse] > 1).double().mean()) if bc.numel() else 0.0,
        "invalid_episodes": int((~valid).sum()),
    }
    for key, value in ev.extras.items():
        if key in ("invalid", "episode_length") or value.ndim != 1:
            continue
        if value.dtype == torch.bool:
            row[f"{key}_frac"] = float(value[valid].float().mean())
        elif value.is_floating_point():
            row[f"{key}_mean"] = float(value[valid].double().mean())
    return row


def snapshot(gen: Generation) -> dict[str, Tensor]:
    """What a generation's population snapshot keeps: each offspring's fitness, BC and extras, its
    utility, its noise (table offset and sign) and the centre: with the run's noise table, each θ_i and
    the step g = Σ u_i s_i ε_i / (P σ), so that a study can ask which offspring moved the centre where.

    Args:
        gen: the generation.

    Returns:
        {name: tensor with one row per offspring, or the (D,) centre}.
    """
    off = gen.offspring
    return {
        "fitness": gen.evaluation.fitness,
        "bc": gen.evaluation.bc,
        **gen.evaluation.extras,
        "utilities": gen.utilities,
        "noise_offset": off.offsets[off.noise_index],
        "noise_sign": off.signs,
        "center": off.center,
    }


def check_loop(generations: int, population_every: int, progress: bool) -> None:
    """The loop's settings, each checked in one line.

    Args:
        generations: how many generations the run takes, at least 0.
        population_every: a population snapshot every this many generations, at least 1.
        progress: whether to show a progress bar.

    Raises:
        ValueError: a setting that is not allowed, named.
    """
    checks.integer("generations", generations, low=0)
    checks.integer("population_every", population_every, low=1)
    checks.boolean("progress", progress)


class Trainer:
    """Runs ``generations`` ES generations of ``task`` with ``strategy``, ranking offspring by
    ``selection``; ``qd`` measures the archive of its measured centres (``qe.run.qd``, where the task has a
    grid), ``logger`` records (a ``qe.parts`` part too) and ``outputs`` writes the run directory (None:
    nothing is written). On a process group (``context``) every rank runs this loop alike and
    only the main rank records.

    Its checkpoint (``state_dict``) is composed of its parts' states, the metrics rows it covers, the
    run's ``identity`` (the config keys that define it) and the code's (``code_identity``): a resume
    compares both.

    Args:
        strategy: the strategy.
        task: the task.
        selection: the method's objectives and ranker.
        generations: the generation the run ends at (``run`` trains up to it).
        population_every: a population snapshot every this many generations (and the last).
        progress: whether the main rank shows a progress bar.
        qd: the QD measures; None: none.
        logger: the tracker; None: none.
        outputs: the run directory's writer; None: nothing is written.
        context: the process group; None: this process alone.
        worker_timeout_s: the seconds a rank's task may go without progress; None: no limit.
        identity: the run's identity (``run_identity``), kept in the checkpoint.
        config: the resolved config, handed to the parts at ``start`` (``Run.config``).
    """

    def __init__(
        self,
        strategy: Strategy,
        task: Task,
        selection: Selection,
        generations: int = 200,
        population_every: int = 10,
        progress: bool = False,
        qd: Part | None = None,
        logger: Part | None = None,
        outputs: RunOutputs | None = None,
        context: DistContext | None = None,
        worker_timeout_s: float | None = None,
        identity: dict | None = None,
        config: dict | None = None,
    ) -> None:
        check_loop(generations, population_every, progress)
        self.generations, self.population_every, self.progress = generations, population_every, progress
        self.strategy, self.task, self.selection = strategy, task, selection
        self.qd = qd or Part()
        self.logger = logger or Part()
        self.outputs, self.context = outputs, context
        self.is_main = context is None or context.is_main
        self.evaluator = Evaluator(task, context, worker_timeout_s)
        self.identity, self.config = identity or {}, config or {}
        self.generation = 0
        self.env_steps = 0
        self.wall_s = 0.0
        self._last_row: float | None = None  # perf_counter at this process's last metrics row
        self.rows: list[dict] = []  # every generation's metrics row so far
        self.last: Evaluation | None = None
        self._measured_steps = 0  # env steps of the centre measurements since the last row

    @property
    def parts(self) -> list[Part]:
        """The parts, in the order they start, update (``update``) and finish."""
        return [self.selection, self.task, self.strategy, self.qd]

    def observe(self, center: Evaluation, generation: int) -> None:
        """A policy's centre episodes, just measured: every part observes them, in one place.

        Args:
            center: the episodes.
            generation: the generation they are seeded as.
        """
        self._measured_steps += center.steps
        for part in [*self.parts, self.logger]:
            part.observe(center, generation)

    def measure(self, generation: int) -> None:
        """The centres the strategy asks measured (``Strategy.measurements``), seeded as ``generation``'s
        centre episodes: each evaluated, observed by every part, then handed back to the strategy.

        Args:
            generation: the generation whose centre-episode seeds they use.
        """
        wanted = self.strategy.measurements(generation)
        if not wanted:
            return
        evaluations = []
        for measurement in wanted:
            evaluations.append(self.evaluator.measure(measurement))
            self.observe(evaluations[-1], measurement.generation)
        self.strategy.measured(wanted, evaluations)

    def start(self) -> None:
        """Every part's ``start``, once, before the first generation of this process."""
        run_dir = self.outputs.dir if self.outputs is not None else None
        run = Run(run_dir, self.config, self.is_main, self.task.geometry())
        for part in [*self.parts, self.logger]:
            part.start(run)
        if self.is_main and self.outputs is not None:
            self.outputs.save_geometry(self.task.geometry())

    def step(self) -> dict:
        """One generation; returns its metrics row.

        Returns:
            The metrics row, also recorded (``record``).

        Raises:
            EvaluationError: a task failed, or every offspring is invalid.
        """
        g = self.generation
        # From the last row on (its record included: the other ranks start this generation meanwhile),
        # or from here in a process's first generation.
        t0 = self._last_row if self._last_row is not None else time.perf_counter()
        self.measure(g)  # what the strategy must know before it draws (NS-ES's agents, ME-ES's first policy)
        request = self.strategy.ask(g)
        evaluated = self.evaluator.generation(request)  # the offspring and, beside them, their centre
        evaluation = evaluated.offspring
        if not bool(valid_mask(evaluation).any()):
            raise EvaluationError(
                f"every one of the {evaluation.fitness.numel()} offspring of generation {g} is invalid (a "
                "non-finite fitness, BC or observation): the run stops here, its last checkpoint kept"
            )
        center = evaluated.center if evaluated.center is not None else request.center
        if evaluated.center is not None:
            self.observe(evaluated.center, g)
        gen = Generation(g, request.offspring, evaluation, center)
        gen.utilities = self.selection.utilities(evaluation, request.phase)
        gen.gradient = self.strategy.tell(request, gen.utilities, evaluation)
        self.update(gen)
        self._last_row = time.perf_counter()
        dt = self._last_row - t0
        steps, self._measured_steps = evaluation.steps + self._measured_steps, 0
        self.env_steps += steps
        self.wall_s += dt
        self.generation = g + 1
        self.last = evaluation
        gen.row = {
            "generation": g,
            **population_metrics(evaluation),
            "center_fitness": float(center.fitness[valid_mask(center)].mean()),
            "grad_norm": float(gen.gradient.norm()),
            **self.strategy.metrics(),
            "env_steps": self.env_steps,
            "wall_s": round(self.wall_s, 4),
            "steps_per_s": round(steps / dt, 1) if dt > 0 else 0.0,
            "eval_balance": round(evaluated.balance, 4),
            **self.selection.metrics(),
            **self.task.metrics(),
            **self.qd.metrics(),
        }
        gen.snapshot = g % self.population_every == 0 or self.generation == self.generations
        self.record(gen)
        return gen.row

    def update(self, gen: Generation) -> None:
        """The generation's updates after ``tell``, in the one order the results depend on:

        1. the selection's: its objectives' archives take the generation's BCs (NSRA-ES's weight moves);
        2. the task's: its observation statistics take the offspring's recorded observations;
        3. the strategy's stepped centre measured (``measure``), seeded as the next generation's, with
           the statistics it will be run with (Conti et al.'s and ME-ES's code measure there);
        4. the strategy's own ``update`` (a hook; the strategies here need none);
        5. the QD measures': every centre measured by then is in their archive, for this row.

        Args:
            gen: the generation, its utilities and gradient made.
        """
        self.selection.update(gen)
        self.task.update(gen)
        self.measure(gen.index + 1)
        self.strategy.update(gen)
        self.qd.update(gen)

    def record(self, gen: Generation) -> None:
        """The main rank's record of a generation: its row, its population where it is a snapshot, the
        logger's ``update`` and the checkpoint.

        Args:
            gen: the generation, its row made.
        """
        self.rows.append(gen.row)
        if not self.is_main:
            return
        if self.outputs is not None:
            self.outputs.append_metrics(gen.row)
            if gen.snapshot:
                self.outputs.save_population(gen.index, snapshot(gen))
        self.logger.update(gen)
        if self.outputs is not None:
            self.outputs.save_checkpoint(self.state_dict())

    def run(self) -> list[dict]:
        """Train to ``generations`` from wherever the state is; returns the metrics rows of this call.

        Returns:
            The rows, in order; empty where the run is at ``generations`` already.
        """
        first = len(self.rows)
        # No bar at all without progress: even a disabled tqdm makes a multiprocessing lock, which a worker
        # killed mid-run leaves behind for the resource tracker to warn about at the run's end.
        bar = None
        if self.progress and self.is_main:
            bar = tqdm(
                total=self.generations, initial=self.generation, desc="generations", dynamic_ncols=True
            )
        while self.generation < self.generations:
            stopping.check()
            row = self.step()
            if bar is not None:
                fit, evo, sps = row["fitness_mean"], row["evolvability"], row["steps_per_s"]
                bar.set_postfix(fit=f"{fit:.3g}", evo=f"{evo:.3g}", sps=f"{sps:.0f}", refresh=False)
                bar.update(1)
        if bar is not None:
            bar.close()
        return self.rows[first:]

    def finish(self, exit_code: int, histogram: bool, title: str) -> None:
        """The end of the run for every part: on the main rank, the last generation's final-position
        histogram (where asked and the BC is 2-D) and the checkpoint, handed to ``finish``.

        Args:
            exit_code: the run's exit code; 0 when it finished.
            histogram: whether to draw the final-position histogram (``output.histogram``).
            title: the histogram's title.
        """
        end = RunEnd(exit_code, self.generation - 1)
        if self.is_main and self.outputs is not None:
            if exit_code == 0 and histogram and self.last is not None and self.last.bc.shape[-1] == 2:
                path = self.outputs.dir / "final_positions.png"
                final_position_histogram(self.last.bc.numpy(), path, self.task.geometry(), title)
                end.images["final_positions_last"] = path
            if self.outputs.checkpoint_path.exists():
                end.checkpoint = Path(self.outputs.checkpoint_path)
        for part in [*self.parts, self.logger]:
            part.finish(end)

    def state_dict(self) -> dict:
        """The checkpoint: its format, the code's identity, the generation, the centre to show, every part's
        state, the counters, the run's identity and its metrics rows.

        Returns:
            The state, which ``RunOutputs.save_checkpoint`` writes.
        """
        return {
            "format": FORMAT,
            **code_identity(),  # "version" and "sources": a resume by other code is refused
            "generation": self.generation,
            "center": self.strategy.center.detach().clone(),  # the policy to show (qe.analysis.render)
            "strategy": self.strategy.state_dict(),
            "task": self.task.state_dict(),
            "selection": self.selection.state_dict(),
            "qd": self.qd.state_dict(),
            "logger": self.logger.state_dict(),
            "env_steps": self.env_steps,
            "wall_s": self.wall_s,
            "config": dict(self.identity),
            "metrics": list(self.rows),
        }

    def load_state_dict(self, state: dict) -> None:
        """Restores a checkpoint's parts, counters and rows (the logger's on the main rank alone); the caller
        compares the identities first.

        Args:
            state: a ``state_dict``, as ``read_checkpoint`` read it.

        Raises:
            CheckpointFormat: a checkpoint of another format.
            ValueError: a part's state that the part refuses.
        """
        check_format(state)
        self.strategy.load_state_dict(state["strategy"])
        self.task.load_state_dict(state["task"])
        self.selection.load_state_dict(state["selection"])
        self.qd.load_state_dict(state["qd"])
        if self.is_main:  # the tracker records on the main rank alone
            self.logger.load_state_dict(state["logger"])
        self.generation, self.env_steps, self.wall_s = (
            state["generation"],
            state["env_steps"],
            state["wall_s"],
        )
        self.rows = list(state["metrics"])
