"""Environment tasks: each job is an MLP policy, run for one episode in a TorchRL env of K slots."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence

import torch
from torch import Tensor
from torchrl.envs import EnvBase

from qe.obs_norm import ObsNormalizer
from qe.policy import MLPPolicy
from qe.rollout import stream_episodes
from qe.seeding import RECORD_STREAM, generator
from qe.work import LocalWork

from .base import Evaluation, Jobs, Task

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
    """

    def __init__(
        self,
        make_env: Callable[[int], EnvBase],
        policy: dict | None = None,
        max_steps: int = 1000,
        batch_size: int | str = 32,
        obs_record_prob: float = 0.01,
        extra_keys: Sequence[str] = (),
        obs_norm: dict | None = None,
        auto_sizes: Sequence[int] = (1, 2, 4, 8),
        calibration_steps: int = 300,
        calibration_tolerance: float = 0.05,
        calibration_rounds: int = 4,
    ) -> None:
        auto = batch_size == "auto"
        if not auto and (isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1):
            raise ValueError(f"batch_size must be a positive integer or 'auto', got {batch_size!r}")
        positive = auto_sizes and all(int(k) >= 1 for k in auto_sizes)
        if auto and not (positive and calibration_steps >= 1 and calibration_rounds >= 1):
            raise ValueError(
                "batch_size 'auto' needs positive auto_sizes, calibration_steps and calibration_rounds, got "
                f"{list(auto_sizes)}, {calibration_steps} and {calibration_rounds}"
            )
        if auto and not 0.0 <= calibration_tolerance < 1.0:
            raise ValueError(f"calibration_tolerance must lie in [0, 1), got {calibration_tolerance}")
        if not 0.0 <= obs_record_prob <= 1.0:
            raise ValueError(f"obs_record_prob must lie in [0, 1], got {obs_record_prob}")
        self.make_env = make_env
        self.max_steps = int(max_steps)
        self.batch_size = 1 if auto else int(batch_size)
        self.obs_record_prob = float(obs_record_prob)
        self.extra_keys = tuple(extra_keys)
        self._env: EnvBase | None = None
        probe = self.env
        obs_dim = probe.observation_spec["observation"].shape[-1]
        act_dim = probe.action_spec.shape[-1]
        self.policy = MLPPolicy(obs_dim, act_dim, **(policy or {}))
        self.obs_dim = obs_dim
        self.obs_norm = ObsNormalizer(obs_dim, **(obs_norm or {}))
        self.walls = getattr(probe, "walls", None)
        self.name = f"env {getattr(make_env, 'keywords', {}).get('env_id') or type(probe).__name__}"
        self.calibration: dict[int, float] | None = None  # env steps/s per slot count, if "auto"
        if auto:
            self.batch_size, self.calibration, self._env = calibrate_slots(
                self,
                [int(k) for k in auto_sizes],
                int(calibration_steps),
                float(calibration_tolerance),
                int(calibration_rounds),
            )
            rates = ", ".join(f"K={k} {rate:,.0f}" for k, rate in self.calibration.items())
            log.info(f"{self.name}: batch_size auto chose {self.batch_size} slots (env steps/s: {rates})")

    @property
    def env(self) -> EnvBase:
        if self._env is None:
            self._env = self.make_env(self.batch_size)
        return self._env

    @property
    def num_params(self) -> int:
        return self.policy.num_params

    @property
    def episode_steps(self) -> int:
        return self.max_steps

    @property
    def steps_per_s(self) -> float | None:
        return max(self.calibration.values()) if self.calibration else None

    def memory_bytes(self) -> int:
        """The K slots' policies (weights, and the parameter rows that load them: twice more) and
        observation sums."""
        p = self.policy
        return self.batch_size * (3 * p.num_params * 4 + 2 * p.obs_dim * 8)

    def init_params(self, generator: torch.Generator) -> Tensor:
        return self.policy.init_params(generator)

    def record_mask(self, seed: int, generation: int, population: int) -> Tensor:
        draws = torch.rand(population, generator=generator(seed, generation, RECORD_STREAM))
        return draws < self.obs_record_prob

    def update(self, ev: Evaluation, generation: int) -> None:
        """Add the recorded episodes' observation sums (in offspring order, so any split sums alike)."""
        totals = ev.obs_totals()
        if totals is not None:
            self.obs_norm.increment(*totals)

    def state_dict(self) -> dict:
        return {"obs_norm": self.obs_norm.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.obs_norm.load_state_dict(state["obs_norm"])

    def evaluate(self, jobs: Jobs, work) -> Evaluation:
        obs_norm = self.obs_norm
        mean, std = obs_norm.frozen()
        return stream_episodes(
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
        )


def calibrate_slots(
    task: EnvTask, sizes: Sequence[int], steps: int, tolerance: float = 0.05, rounds: int = 4
) -> tuple:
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
                ev = stream_episodes(env, task.policy, jobs, LocalWork(n), mean, std, task.obs_norm.clip, cap)
                rates[k] = max(rates.get(k, 0.0), ev.steps / (time.perf_counter() - start))
            finally:
                env.close()
    fastest = max(rates.values())
    best = min(k for k in sizes if rates[k] >= (1.0 - tolerance) * fastest)
    if best == task.batch_size:
        return best, {k: rates[k] for k in sizes}, task.env
    task.env.close()
    return best, {k: rates[k] for k in sizes}, task.make_env(best)
