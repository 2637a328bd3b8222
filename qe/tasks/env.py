"""Environment tasks: each offspring is an MLP policy, run for one episode in a TorchRL env."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
from torch import Tensor
from torchrl.envs import EnvBase

from qe.es import Offspring
from qe.noise import NoiseTable
from qe.obs_norm import ObsNormalizer
from qe.policy import MLPPolicy
from qe.rollout import EpisodeBatch, rollout
from qe.seeding import CENTER_STREAM, RECORD_STREAM, episode_seeds, generator

from .base import Evaluation, Task


class EnvTask(Task):
    """Offspring → MLP policies → episodes in ``make_env(num_envs)`` copies, ``batch_size`` at a time.

    ``make_env(n)`` returns a TorchRL env of n copies (or an unbatched one when only 1 is supported,
    ``batch_size=1``). Episode i of generation g is seeded from (seed, g, i); it records its
    observations for the running statistics with probability ``obs_record_prob``.
    """

    def __init__(
        self,
        make_env: Callable[[int], EnvBase],
        policy: dict | None = None,
        max_steps: int = 1000,
        batch_size: int = 1024,
        obs_record_prob: float = 0.01,
        extra_keys: Sequence[str] = (),
    ) -> None:
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        if not 0.0 <= obs_record_prob <= 1.0:
            raise ValueError(f"obs_record_prob must lie in [0, 1], got {obs_record_prob}")
        self.make_env = make_env
        self.max_steps = int(max_steps)
        self.batch_size = int(batch_size)
        self.obs_record_prob = float(obs_record_prob)
        self.extra_keys = tuple(extra_keys)
        self._envs: dict[int, EnvBase] = {}
        probe = self._env(1)
        obs_dim = probe.observation_spec["observation"].shape[-1]
        act_dim = probe.action_spec.shape[-1]
        self.policy = MLPPolicy(obs_dim, act_dim, **(policy or {}))
        self.obs_dim = obs_dim
        self.walls = getattr(probe, "walls", None)

    def _env(self, n: int) -> EnvBase:
        if n not in self._envs:
            self._envs[n] = self.make_env(n)
        return self._envs[n]

    @property
    def num_params(self) -> int:
        return self.policy.num_params

    def init_params(self, generator: torch.Generator) -> Tensor:
        return self.policy.init_params(generator)

    def run(self, params: Tensor, seeds: Tensor, record: Tensor, obs_norm: ObsNormalizer) -> Evaluation:
        """Episodes for the rows of ``params``, ``batch_size`` envs at a time."""
        mean, std = obs_norm.frozen()
        parts: list[EpisodeBatch] = []
        for start in range(0, params.shape[0], self.batch_size):
            sl = slice(start, start + self.batch_size)
            k = params[sl].shape[0]
            env = self._env(k)
            parts.append(
                rollout(
                    env,
                    self.policy,
                    params[sl],
                    seeds[sl],
                    mean,
                    std,
                    obs_norm.clip,
                    record[sl],
                    self.max_steps,
                    self.extra_keys,
                )
            )
        return _merge(parts)

    def evaluate(
        self,
        offspring: Offspring,
        noise: NoiseTable,
        seed: int,
        generation: int,
        obs_norm: ObsNormalizer | None,
    ) -> Evaluation:
        p = offspring.size
        record = torch.rand(p, generator=generator(seed, generation, RECORD_STREAM)) < self.obs_record_prob
        seeds = episode_seeds(seed, generation, torch.arange(p))
        return self.run(offspring.params(noise), seeds, record, obs_norm)

    def evaluate_center(
        self, center: Tensor, seed: int, generation: int, episodes: int, obs_norm: ObsNormalizer | None
    ) -> Evaluation:
        seeds = episode_seeds(seed, generation, torch.arange(episodes), stream=CENTER_STREAM)
        params = center.expand(episodes, -1)
        return self.run(params, seeds, torch.zeros(episodes, dtype=torch.bool), obs_norm)


def _merge(parts: list[EpisodeBatch]) -> Evaluation:
    extras = {key: torch.cat([p.extras[key] for p in parts]) for key in parts[0].extras}
    extras["episode_length"] = torch.cat([p.lengths for p in parts])
    return Evaluation(
        fitness=torch.cat([p.fitness for p in parts]).double(),
        bc=torch.cat([p.bc for p in parts]).double(),
        extras=extras,
        steps=int(extras["episode_length"].sum()),
        obs_sum=sum(p.obs_sum for p in parts),
        obs_sumsq=sum(p.obs_sumsq for p in parts),
        obs_count=sum(p.obs_count for p in parts),
    )
