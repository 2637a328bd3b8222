"""ME-ES (Colas et al. 2020, "Scaling MAP-Elites to Deep Neuroevolution"): a MAP-Elites archive whose
mutation is ``steps_per_parent`` ES generations from an elite.

Every ``steps_per_parent`` generations the strategy enters its next phase (``phases``, in turn; ME-ES's
code starts with exploit) and chooses a parent cell by that phase's rule, then runs ES generations from the
cell's elite θ with a fresh optimizer, the offspring ranked on the phase's objectives (the method's
``phases``: novelty to explore, return to exploit; QE-ES's fitness and evolvability for ME-QE-ES). After
each step only the new centre is measured (``center_episodes`` episodes): its mean BC joins the novelty
archive (the method's ``Novelty``, ``archive_add: center``) and it is offered to the archive, which keeps
it if its cell is empty or its mean return strictly beats the elite's. The next step goes on from the new
centre whether it entered or not.

Parent rules (``parent_rule``), on the filled cells in the order they were discovered:

- ``code`` (ME-ES's code). Explore: the novelty n_c of each elite's BC against the novelty archive, all
  but the 5 most novel set to 0, p_c = 0.1/N + 0.9 n_c/Σn. Exploit: with probability 0.5, or while fewer
  than 5 cells are filled, the cell with the best training return b_c; otherwise one of the 2 best of the
  last 5 discovered cells, with probability ∝ b_c (b shifted so its least is 1). b_c is the best offspring
  return of the ES step that created the cell's elite, or of the last step taken from that elite.
- ``qdax`` (QDax's ``MEESEmitter``): explore uniform among the 5 most novel elites; exploit uniform among
  the 2 best elites by return, or, with probability 0.5, the 2 best of the 5 last inserted.

``gradient_scale``: ``code`` ascends Σ u_i s_i ε_i / P (ME-ES's code does not divide by σ), ``sigma`` the
textbook Σ u_i s_i ε_i / (P σ) (QDax's). The archive, the evaluations of its elites, the discovery order,
b, and the chain's centre, optimizer and phase are this strategy's state; the novelty archive is the
novelty objective's.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import torch
from ribs.archives import ArchiveBase
from torch import Tensor

from qe import checks
from qe.evaluation.records import Evaluation, valid_mask
from qe.objectives import Novelty
from qe.seeding import AGENT_STREAM, generator

from . import archive as archives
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

PHASES = ("explore", "exploit")
PARENT_RULES = ("code", "qdax")
GRADIENT_SCALES = ("code", "sigma")
TOP_NOVEL = 5  # explore: the most novel elites that share the biased probability
RECENT, RECENT_BEST = 5, 2  # exploit: the 2 best of the last 5 discovered cells
EXPLORE_UNIFORM = 0.1  # explore: the share of the probability spread over every elite


def _few(cells: list[int]) -> str:
    """Cells for a message: the first 8, and how many more."""
    return f"{cells[:8]}{f' and {len(cells) - 8} more' if len(cells) > 8 else ''}"


def best_first(values: Tensor) -> Tensor:
    """Indices by value, highest first; among equal values the later (the more recently discovered)
    first, as ME-ES's code's flipped ``argsort`` orders them.

    Args:
        values: a 1-D tensor.

    Returns:
        An int64 tensor of indices into ``values``.
    """
    flipped = torch.argsort(values.double().flip(0), descending=True, stable=True)
    return values.numel() - 1 - flipped


def explore_probabilities(novelty: Tensor, rule: str) -> Tensor:
    """p over the filled cells (in discovery order) for an explore phase, from the elites' novelty.

    Args:
        novelty: each filled cell's elite's novelty, a (N,) tensor in discovery order.
        rule: the parent rule, ``code`` or ``qdax``.

    Returns:
        p, a float64 tensor (N,) that sums to 1.
    """
    n = novelty.numel()
    top = torch.zeros(n, dtype=torch.bool)
    top[best_first(novelty)[:TOP_NOVEL]] = True
    if rule == "qdax":
        return top.double() / top.sum()
    scores = torch.where(top, novelty.double(), torch.zeros((), dtype=torch.float64))
    if not bool(scores.sum() > 0):  # no novelty to bias by (ME-ES's code falls back to uniform)
        return torch.full((n,), 1.0 / n, dtype=torch.float64)
    return EXPLORE_UNIFORM / n + (1 - EXPLORE_UNIFORM) * scores / scores.sum()


def exploit_probabilities(best_train: Tensor, fitness: Tensor, rule: str, coin: float) -> Tensor:
    """p over the filled cells (in discovery order) for an exploit phase; ``coin`` ~ U(0, 1) picks
    between the best cell and the recent cells (< 0.5: the best).

    Args:
        best_train: b_c of each filled cell, a (N,) tensor in discovery order.
        fitness: each cell's elite's objective, a (N,) tensor in the same order (the ``qdax`` rule's).
        rule: the parent rule, ``code`` or ``qdax``.
        coin: a draw of U(0, 1).

    Returns:
        p, a float64 tensor (N,) that sums to 1.
    """
    n = best_train.numel()
    p = torch.zeros(n, dtype=torch.float64)
    recent = (
        torch.arange(max(n // 2, n - RECENT), n) if rule == "code" else torch.arange(max(0, n - RECENT), n)
    )
    if rule == "qdax":
        chosen = recent if coin >= 0.5 else torch.arange(n)
        best = chosen[best_first(fitness[chosen])[:RECENT_BEST]]
        p[best] = 1.0 / len(best)
        return p
    shifted = best_train.double() + (1 - best_train.double().min())
    if coin < 0.5 or n < RECENT:
        p[int(best_first(shifted)[0])] = 1.0
        return p
    best = recent[best_first(shifted[recent])[:RECENT_BEST]]
    p[best] = shifted[best] / shifted[best].sum()
    return p


class MapElitesES(Strategy):
    """ME-ES behind ``ask``/``tell`` (module docstring). ``archive`` makes the MAP-Elites archive for a
    policy of ``solution_dim`` parameters (``qe.algorithm.archive``); θ_0 is the run's.

    Args:
        init_params: draws the task's initial parameters from a generator.
        archive: makes the empty archive, called with ``solution_dim`` (``qe.algorithm.archive.grid`` or
            ``cvt`` with the task's settings).
        novelty: the method's novelty objective, the archive of every measured centre's BC.
        phases: the phases taken in turn, each ``explore`` or ``exploit`` (ME-ES's code starts with exploit).
        steps_per_parent: the ES generations run from each parent, at least 1 (the code's 10).
        parent_rule: ``code`` or ``qdax``.
        gradient_scale: ``code`` (no division by σ) or ``sigma``.
        sampling: how the offspring are drawn (the paper's by default).
        optimizer: builds an optimizer of the centre from its list of tensors, afresh at each parent (the
            paper's Adam).
    """

    objective_arguments = ("novelty",)

    def __init__(
        self,
        init_params: InitParams,
        archive: Callable[..., ArchiveBase],
        novelty: Novelty,
        phases: Sequence[str] = ("exploit", "explore"),
        steps_per_parent: int = 10,
        parent_rule: str = "code",
        gradient_scale: str = "code",
        sampling: Sampling | None = None,
        optimizer: MakeOptimizer = adam,
    ) -> None:
        phases = list(phases) if not isinstance(phases, str) else [phases]
        if not phases or any(p not in PHASES for p in phases):
            raise checks.refuse("phases", phases, f"a non-empty list of {list(PHASES)}, in turn")
        self.phases = tuple(phases)
        self.steps_per_parent = checks.integer("steps_per_parent", steps_per_parent, low=1)
        self.parent_rule = checks.choice("parent_rule", parent_rule, PARENT_RULES)
        self.gradient_scale = checks.choice("gradient_scale", gradient_scale, GRADIENT_SCALES)
        if not isinstance(novelty, Novelty):
            raise ValueError(
                f"novelty={type(novelty).__name__} is not allowed; it must name a Novelty objective of the "
                "method, the archive of every measured centre's BC"
            )
        self.novelty = novelty
        self.sampling = sampling if sampling is not None else Sampling()
        self.make_optimizer = optimizer
        self._center = initial_center(init_params, self.sampling.seed, 0)
        self.archive = archive(solution_dim=self._center.numel())
        self.optimizer = optimizer([self._center])
        self.evaluations: dict[int, Evaluation] = {}  # each cell's elite's centre episodes
        self.discovered: list[int] = []  # the filled cells, in the order they were first filled
        self.best_train: dict[int, float] = {}  # b_c: the best offspring return of a step of c's elite
        self.measured_center: Evaluation | None = None  # the chain's current centre's episodes
        self.previous: tuple[int, Tensor] | None = None  # (cell, mean BC) of the current centre
        self.step_best: float | None = None  # b of the last step, until its new centre is measured
        self.phase, self.parent, self.status = self.phases[0], -1, 0

    # The archive.

    def offer(self, theta: Tensor, measured: Evaluation, best_train: float | None) -> int:
        """Offer a measured centre to the archive (pyribs' status: 0 kept out, 1 replaced, 2 new cell);
        b of the cell it enters becomes ``best_train`` (its own mean return for the first policy).

        Args:
            theta: the centre's parameters, a (D,) tensor.
            measured: its episodes.
            best_train: the best offspring return of the step that made it; None for the first policy.

        Returns:
            pyribs' status; 0 where no episode is valid.
        """
        outcome = archives.mean_outcome(measured)
        if outcome is None:
            return 0
        fitness, bc = outcome
        cell, status = archives.offer(self.archive, theta, fitness, bc)
        if status:
            self.evaluations[cell] = measured
            self.best_train[cell] = fitness if best_train is None else best_train
            if status == 2:
                self.discovered.append(cell)
        return status

    def probabilities(self, phase: str, coin: float) -> Tensor:
        """p over ``self.discovered`` for ``phase``'s parent rule.

        Args:
            phase: ``explore`` or ``exploit``.
            coin: a draw of U(0, 1), for the exploit rules.

        Returns:
            p, a float64 tensor with one value per discovered cell.
        """
        elites = archives.elites(self.archive)
        if phase == "explore":
            bcs = torch.from_numpy(np.stack([elites[c]["measures"] for c in self.discovered]))
            return explore_probabilities(self.novelty.novelty(bcs, members=True), self.parent_rule)
        best = torch.tensor([self.best_train[c] for c in self.discovered], dtype=torch.float64)
        fitness = torch.tensor([float(elites[c]["objective"]) for c in self.discovered], dtype=torch.float64)
        return exploit_probabilities(best, fitness, self.parent_rule, coin)

    def choose(self, generation: int) -> None:
        """The next phase and its parent cell; the chain restarts from the cell's elite, fresh optimizer.

        Args:
            generation: the generation that starts the new parent's steps.
        """
        turn = generation // self.steps_per_parent
        self.phase = self.phases[turn % len(self.phases)]
        draw = generator(self.sampling.seed, generation, AGENT_STREAM)
        coin = float(torch.rand((), generator=draw, dtype=torch.float64))
        p = self.probabilities(self.phase, coin)
        self.parent = self.discovered[int(torch.multinomial(p, 1, generator=draw))]
        bc = archives.mean_outcome(self.evaluations[self.parent])[1]  # the elite's BC, as entered
        elite = archives.elite_at(self.archive, bc)
        self._center.data.copy_(torch.from_numpy(elite["solution"]))
        self.optimizer = self.make_optimizer([self._center])
        self.measured_center = self.evaluations[self.parent]
        self.previous = (self.parent, torch.from_numpy(elite["measures"]).double())

    # measurements / ask / tell.

    def measurements(self, generation: int) -> list[Measurement]:
        """The first policy (tagged ``init``) before anything else, then the chain's new centre after each
        step (tagged ``g<generation>``), seeded as ``generation``'s centre episodes.

        Args:
            generation: the generation whose centre-episode seeds are used.

        Returns:
            The measurement wanted, or none.
        """
        if not self.discovered:
            return [self.sampling.measurement(self._center, generation, "init")]
        if self.step_best is not None:
            return [self.sampling.measurement(self._center, generation, f"g{generation}")]
        return []

    def measured(self, measurements: list[Measurement], evaluations: list[Evaluation]) -> None:
        """The first policy entered in the archive; or the new centre: b of the cell the step came from
        (where it went from that cell's elite), and the offer.

        Args:
            measurements: what ``measurements`` returned.
            evaluations: their episodes.

        Raises:
            ValueError: the initial policy has no valid episode.
        """
        for evaluation in evaluations:
            self.measured_center = evaluation
            if not self.discovered:
                if not self.offer(self._center, evaluation, None):
                    raise ValueError("the initial policy's centre episodes are all invalid: no archive")
            else:
                self.stepped(evaluation)

    def stepped(self, evaluation: Evaluation) -> None:
        """The new centre's episodes after a step: b of the cell the step came from (where it went from that
        cell's elite), the offer, and the cell the chain goes on from.

        Args:
            evaluation: the new centre's episodes.
        """
        cell, bc = self.previous
        elite = archives.elite_at(self.archive, bc)
        if elite is not None and torch.equal(torch.from_numpy(elite["measures"]).double(), bc):
            self.best_train[cell] = (
                self.step_best
            )  # the step went from the cell's elite: its b is this step's
        self.status = self.offer(self._center, evaluation, self.step_best)
        self.step_best = None
        outcome = archives.mean_outcome(evaluation)
        self.previous = None if outcome is None else (archives.cell_of(self.archive, outcome[1]), outcome[1])

    def ask(self, generation: int) -> Request:
        """The generation's offspring around the chain's centre; every ``steps_per_parent`` generations a new
        parent is chosen first (``choose``).

        Args:
            generation: the generation's number.

        Returns:
            The request: the offspring, the centre's measurement, the parent cell and the phase.

        Raises:
            RuntimeError: a centre is not measured yet (``measurements`` first).
        """
        if self.measurements(generation):
            raise RuntimeError(
                f"the chain's centre is not measured: ask for generation {generation} after "
                "measured(measurements(generation), ...)"
            )
        if generation % self.steps_per_parent == 0 or self.previous is None:  # (None: the chain's centre
            self.choose(generation)  # had no valid episode, so it has no cell to go on from)
        offspring = self.sampling.sample(self._center, generation)
        return Request(offspring, center=self.measured_center, phase=self.phase, parent=self.parent)

    def tell(self, request: Request, utilities: Tensor, evaluation: Evaluation) -> Tensor:
        """One optimizer step of the chain's centre along g (times σ with ``gradient_scale=code``); the
        valid offspring's best return is the step's b, kept until the new centre is measured.

        Args:
            request: what ``ask`` returned.
            utilities: the ranker's u, a (P,) tensor.
            evaluation: the offspring's episodes.

        Returns:
            The (D,) direction ascended.
        """
        grad = gradient(request.offspring, utilities)
        if self.gradient_scale == "code":
            grad = grad * request.offspring.sigma
        ascend(self.optimizer, self._center, grad)
        self.step_best = float(evaluation.fitness[valid_mask(evaluation)].double().max())
        return grad

    def metrics(self) -> dict[str, float]:
        """The phase (explore 1, exploit 0), the parent cell and the last offer's status (the archive's
        coverage and QD score are every run's, ``qe.run.qd``).

        Returns:
            ``{"explore", "parent_cell", "archive_status", "center_norm"}``.
        """
        return {
            "explore": float(self.phase == "explore"),
            "parent_cell": self.parent,
            "archive_status": self.status,
            "center_norm": float(self._center.norm()),
        }

    @property
    def center(self) -> Tensor:
        """The best elite's θ (the current centre before any elite)."""
        if not self.discovered:
            return self._center
        return torch.from_numpy(self.archive.best_elite["solution"]).clone()

    def state_dict(self) -> dict:
        """The archive, its elites' evaluations, the discovery order, b, and the chain's centre, optimizer,
        measurement, previous cell, phase, parent and status.

        Returns:
            A dict of those, the evaluations as ``Evaluation.outcomes``.
        """
        return {
            "archive": archives.state(self.archive),
            "evaluations": {c: ev.outcomes() for c, ev in self.evaluations.items()},
            "discovered": list(self.discovered),
            "best_train": dict(self.best_train),
            "center": self._center.detach().clone(),
            "optimizer": self.optimizer.state_dict(),
            "measured": None if self.measured_center is None else self.measured_center.outcomes(),
            "step_best": self.step_best,
            "previous": None if self.previous is None else (self.previous[0], self.previous[1].clone()),
            "phase": self.phase,
            "parent": self.parent,
            "status": self.status,
        }

    def _check_state(self, state: dict) -> None:
        """Refuse (``ValueError``, one line naming the field) a state this strategy could not have saved:
        its archive (``archives.check_state``), and the cells of its evaluations, discovery order and b,
        which are the archive's cells, each once; b finite; the parent one of them (or -1)."""
        archives.check_state(self.archive, state["archive"], "strategy.archive")
        cells = sorted(int(c) for c in state["archive"]["index"])
        for key in ("evaluations", "discovered", "best_train"):
            held = sorted(int(c) for c in state[key])
            if held != cells:
                raise ValueError(
                    f"strategy.{key} holds cells {_few(held)}, but strategy.archive's elites are in "
                    f"{_few(cells)}"
                )
        bad = [c for c, b in state["best_train"].items() if not math.isfinite(float(b))]
        if bad:
            raise ValueError(
                f"strategy.best_train of cell {bad[0]} is {state['best_train'][bad[0]]}, not finite"
            )
        if int(state["parent"]) not in (-1, *cells):
            raise ValueError(
                f"strategy.parent={int(state['parent'])} is not one of the archive's cells {_few(cells)}"
            )

    def load_state_dict(self, state: dict) -> None:
        """Restores what ``state_dict`` returned, after checking it against this strategy's archive (nothing
        is changed if it is refused).

        Args:
            state: a ``MapElitesES.state_dict``.

        Raises:
            ValueError: a state this strategy could not have saved, in one line naming the field.
        """
        self._check_state(state)  # before anything is changed
        archives.restore(self.archive, state["archive"], "strategy.archive")
        self.evaluations = {int(c): Evaluation.from_outcomes(s) for c, s in state["evaluations"].items()}
        self.discovered = [int(c) for c in state["discovered"]]
        self.best_train = {int(c): float(b) for c, b in state["best_train"].items()}
        self._center.data.copy_(state["center"])
        self.optimizer = self.make_optimizer([self._center])
        self.optimizer.load_state_dict(state["optimizer"])
        saved = state["measured"]
        self.measured_center = None if saved is None else Evaluation.from_outcomes(saved)
        self.step_best = state["step_best"]
        self.previous = (
            None if state["previous"] is None else (int(state["previous"][0]), state["previous"][1])
        )
        self.phase, self.parent, self.status = state["phase"], int(state["parent"]), int(state["status"])
