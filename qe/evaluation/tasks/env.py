"""Environment tasks: each job is an MLP policy, run for one episode in a TorchRL env of K slots."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence

import torch
from torch import Tensor
from torchrl.envs import EnvBase

from qe import checks
from qe.evaluation.obs_norm import ObsNormalizer
from qe.evaluation.policy import MLPPolicy
from qe.evaluation.records import Evaluation, Jobs
from qe.evaluation.rollout import EpisodeStream
from qe.evaluation.work import LocalWork
from qe.parts import Generation
from qe.seeding import RECORD_STREAM, generator

from .base import Task

log = logging.getLogger("qe")


class EnvTask(Task):
    """Jobs → MLP policies → episodes in ``make_env(batch_size)``, a TorchRL env of that many slots.

    ``make_env(n)`` returns a TorchRL env with batch size [n] whose slots can be reset alone (the envs of
    this project), or an unbatched env for ``batch_size=1`` (TorchRL's ``GymEnv``). The slot count K
    changes the speed only: every slot's episode is the same whatever K and the work split.
    ``batch_size="auto"`` picks K from ``auto_sizes`` by timing each on this process's core
    (``calibrate_slots``, within ``calibration_tolerance``); the rates are in ``calibration``.

    The task owns the running observation statistics (``obs_norm``: ``clip``, ``min_var``): each episode
    records its observations with probability ``obs_record_prob``, and generation g normalises with the
    statistics of generations before g.

    Args:
        make_env: ``make_env(K)`` returns the TorchRL env of K slots (``make_gym_env``, or a project env's
            maker, partially applied).
        policy: ``MLPPolicy``'s settings (``hidden``, ``activation``, ``output_init_scale``); None: its
            defaults, the paper's 2 × 256 tanh MLP.
        max_steps: The most env steps of an episode, at least 1 (the robots' 1000).
        batch_size: The slot count K, an integer at least 1, or ``auto``.
        obs_record_prob: The probability that an episode records its observations, in [0, 1] (the paper's
            0.01).
        extra_keys: The env's reports kept per episode as extras (objectives may read them), among its
            observation spec's keys.
        obs_norm: ``ObsNormalizer``'s settings (``clip``, ``min_var``); None: its defaults.
        auto_sizes: The slot counts ``auto`` times.
        calibration_steps: About how many env steps each timing takes.
        calibration_tolerance: How far below the fastest rate, as a fraction in [0, 1), a smaller K may be and
            still be chosen.
        calibration_rounds: How many times each size is timed.

    Raises:
        ValueError: A setting that is not allowed, or an env whose observations or actions are not vectors.
    """

    def __init__(
        self,
        make_env: Callable[[int], EnvBase],
        policy: dict | None = None,
        max_steps: int = 1000,
        batch_size: int | str = 1,
        obs_record_prob: float = 0.01,
        extra_keys: Sequence[str] = (),
        obs_norm: dict | None = None,
        auto_sizes: Sequence[int] = (1, 2, 4, 8),
        calibration_steps: int = 300,
        calibration_tolerance: float = 0.05,
        calibration_rounds: int = 4,
    ) -> None:
        auto = batch_size == "auto"
        if not auto and not (checks.is_integer(batch_size) and batch_size >= 1):
            raise checks.refuse("batch_size", batch_size, "an integer >= 1 or auto")
        self.max_steps = checks.integer("max_steps", max_steps, low=1)
        if not 0.0 <= checks.real("obs_record_prob", obs_record_prob) <= 1.0:
            raise checks.refuse("obs_record_prob", obs_record_prob, "a number in [0, 1]")
        self.make_env = make_env
        self.batch_size = 1 if auto else batch_size
        self.obs_record_prob = float(obs_record_prob)
        self.extra_keys = tuple(extra_keys)
        self._env: EnvBase | None = None
        try:
            probe = self.env
        except ValueError as err:  # the env's own check of its settings
            raise checks.within("make_env", err) from None
        reported = sorted(set(probe.observation_spec.keys()) - {"observation", "fitness", "bc"})
        if not set(self.extra_keys) <= set(reported):  # a key no episode would have, refused before any
            raise checks.refuse("extra_keys", list(self.extra_keys), f"among the env's reports: {reported}")
        self.name = f"env {getattr(make_env, 'keywords', {}).get('env_id') or type(probe).__name__}"
        obs_dim = vector_size(self.name, "observation", probe.observation_spec["observation"].shape, probe)
        act_dim = vector_size(self.name, "action", probe.action_spec.shape, probe)
        self.policy = checks.nested("policy", MLPPolicy, obs_dim, act_dim, **(policy or {}))
        self.obs_dim = obs_dim
        self.bc_dim = int(probe.observation_spec["bc"].shape[-1])
        self.obs_norm = checks.nested("obs_norm", ObsNormalizer, obs_dim, **(obs_norm or {}))
        self._geometry = getattr(probe, "geometry", None)
        self.calibration: dict[int, float] | None = None  # env steps/s per slot count, if "auto"
        if auto:
            self.calibrate(auto_sizes, calibration_steps, calibration_tolerance, calibration_rounds)

    def calibrate(
        self, sizes: Sequence[int] | None, steps: int | None, tolerance: float | None, rounds: int | None
    ) -> None:
        """``batch_size: auto``: the slot count of ``sizes`` fastest on this core (``calibrate_slots``).

        Args:
            sizes: The slot counts timed, each at least 1.
            steps: About how many env steps each timing takes, at least 1.
            tolerance: In [0, 1); see ``calibrate_slots``.
            rounds: How many times each size is timed, at least 1.

        Raises:
            ValueError: A setting that is not allowed, named by its config key.
        """
        if not (sizes and all(checks.is_integer(k) and k >= 1 for k in sizes)):
            raise checks.refuse("auto_sizes", sizes, "a list of integers >= 1 (batch_size auto)")
        checks.integer("calibration_steps", steps, low=1)
        checks.integer("calibration_rounds", rounds, low=1)
        if not 0.0 <= checks.real("calibration_tolerance", tolerance) < 1.0:
            raise checks.refuse("calibration_tolerance", tolerance, "a number in [0, 1)")
        self.batch_size, self.calibration, self._env = calibrate_slots(
            self, list(sizes), steps, tolerance, rounds
        )
        rates = ", ".join(f"K={k} {rate:,.0f}" for k, rate in self.calibration.items())
        log.info(f"{self.name}: batch_size auto chose {self.batch_size} slots (env steps/s: {rates})")

    @property
    def env(self) -> EnvBase:
        """The TorchRL env of ``batch_size`` slots, made on first use."""
        if self._env is None:
            self._env = self.make_env(self.batch_size)
        return self._env

    @property
    def num_params(self) -> int:
        """D, the policy's number of parameters."""
        return self.policy.num_params

    @property
    def episode_steps(self) -> int:
        """The most env steps of an episode, ``max_steps``."""
        return self.max_steps

    @property
    def steps_per_s(self) -> float | None:
        """The fastest env steps/s the calibration measured; None without ``batch_size: auto``."""
        return max(self.calibration.values()) if self.calibration else None

    def geometry(self) -> dict | None:
        """The env's ``geometry``, as the probe env gave it.

        Returns:
            The plain data (``{"boxes": ...}``), or None where the env has none.
        """
        return self._geometry

    memory_items = ("the task's env slots and policies", "the policy's size or env.task.batch_size")

    def memory_bytes(self) -> int:
        """The K slots' policies (weights, and the parameter rows that load them: twice more) and
        observation sums.

        Returns:
            K × (3 × D × 4 + 2 × obs_dim × 8) bytes.
        """
        p = self.policy
        return self.batch_size * (3 * p.num_params * 4 + 2 * p.obs_dim * 8)

    def init_params(self, generator: torch.Generator) -> Tensor:
        """θ0, the policy's initialisation (``MLPPolicy.init_params``).

        Args:
            generator: The RNG it is drawn from.

        Returns:
            A float32 tensor (D,).
        """
        return self.policy.init_params(generator)

    def record_mask(self, seed: int, generation: int, population: int) -> Tensor:
        """Each episode records its observations with probability ``obs_record_prob``, drawn on the record
        stream of (seed, generation).

        Args:
            seed: The run's seed.
            generation: The generation's number.
            population: The number of offspring P.

        Returns:
            A bool tensor (P,), the same on every rank.
        """
        draws = torch.rand(population, generator=generator(seed, generation, RECORD_STREAM))
        return draws < self.obs_record_prob

    def update(self, gen: Generation) -> None:
        """Add the recorded episodes' observation sums (in offspring order, so any split sums alike).

        Args:
            gen: The generation, whose evaluation holds the recorded sums.
        """
        totals = gen.evaluation.obs_totals()
        if totals is not None:
            self.obs_norm.increment(*totals)

    def state_dict(self) -> dict:
        """The observation statistics.

        Returns:
            ``{"obs_norm": ObsNormalizer.state_dict}``.
        """
        return {"obs_norm": self.obs_norm.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        """Restores the observation statistics.

        Args:
            state: What ``state_dict`` returned.
        """
        self.obs_norm.load_state_dict(state["obs_norm"])

    #: what runs the episodes: ``EpisodeStream`` (K slots refilled as episodes end); ``DeviceEnvTask``'s
    #: ``DeviceEpisodes`` takes the same arguments
    episodes = EpisodeStream

    def evaluate(self, jobs: Jobs, work) -> Evaluation:
        """The episodes of the jobs ``work`` hands out, K at a time, observations normalised with the
        statistics frozen for this generation (``episodes``).

        Args:
            jobs: The generation's jobs.
            work (LocalWork | StoreWork): Hands out the job indices this process evaluates.

        Returns:
            The evaluation of the jobs taken.
        """
        obs_norm = self.obs_norm
        mean, std = obs_norm.frozen()
        return self.episodes(
            self.env,
            self.policy,
            jobs,
            work,
            mean,
            std,
            obs_norm.clip,
            self.max_steps,
            self.extra_keys,
            self.name,
        ).run()


def vector_size(name: str, what: str, shape: torch.Size, env: EnvBase) -> int:
    """The size of one slot's observation or action, which the MLP policies take only as a vector.

    Args:
        name: The env's name (``EnvTask.name``), named in the refusal.
        what: ``observation`` or ``action``.
        shape: The spec's shape: the env's batch shape, then one slot's.
        env: The env (its ``batch_size`` is the leading part of ``shape``).

    Returns:
        The slot's vector size n, where one slot's shape is (n,).

    Raises:
        ValueError: In one line, for any other shape of a slot's ``what``.
    """
    slot = tuple(shape[len(env.batch_size) :])
    if len(slot) != 1:
        raise ValueError(
            f"{name}: each {what} has shape {slot}; the MLP policies take 1-D {what}s (shape (n,))"
        )
    return slot[0]


def calibrate_slots(task: EnvTask, sizes: Sequence[int], steps: int, tolerance: float, rounds: int) -> tuple:
    """(K, rates, env): the smallest slot count of ``sizes`` whose env-steps/s rate on this core is within
    ``tolerance`` of the fastest's (timing noise on a shared machine is about that large, and fewer
    slots interleave fewer worlds and hold less memory), the best of ``rounds`` rates for each size,
    and the env of K slots.

    Each round times every size in turn on the same work, starting one size later than the round before
    (a slow minute of a shared machine then falls on different sizes): about ``steps`` env steps of
    policies near the task's initial one (offsets of 0.02), in episodes of at most 150 steps that end as
    the env ends them, so resets count as in training. Many short rounds and the best of each size's
    resist noise better than few long ones (noise only slows a round). Timing noise can only pick a
    slower K, never change a result: episodes do not depend on K.

    Args:
        task: The task, whose env of ``batch_size`` slots is kept where it is chosen (else closed).
        sizes: The slot counts timed.
        steps: About how many env steps each timing takes.
        tolerance: In [0, 1).
        rounds: How many times each size is timed.

    Returns:
        (K, {size: env steps/s}, the env of K slots).
    """
    cap = min(task.max_steps, 150)
    counts = {k: k * max(1, round(steps / (k * cap))) for k in sizes}
    theta = task.init_params(torch.Generator().manual_seed(0))
    draws = torch.randn(max(counts.values()), theta.numel(), generator=torch.Generator().manual_seed(1))
    offspring = theta + 0.02 * draws
    mean, std = task.obs_norm.frozen()
    rates: dict[int, float] = {}
    for round_ in range(rounds):
        for k in (*sizes[round_ % len(sizes) :], *sizes[: round_ % len(sizes)]):
            env = task.make_env(k)  # one size's worlds alive at a time, so the peak memory is the largest's
            n = counts[k]
            jobs = Jobs(n, offspring.__getitem__, torch.arange(n), torch.zeros(n, dtype=torch.bool))
            try:
                start = time.perf_counter()
                ev = EpisodeStream(
                    env, task.policy, jobs, LocalWork(n), mean, std, task.obs_norm.clip, cap
                ).run()
                rates[k] = max(rates.get(k, 0.0), ev.steps / (time.perf_counter() - start))
            finally:
                env.close()
    fastest = max(rates.values())
    best = min(k for k in sizes if rates[k] >= (1.0 - tolerance) * fastest)
    if best == task.batch_size:
        return best, {k: rates[k] for k in sizes}, task.env
    task.env.close()
    return best, {k: rates[k] for k in sizes}, task.make_env(best)
