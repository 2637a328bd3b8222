"""Episodes of K policies in a TorchRL env of K copies: obs → normalise → policy → step, until done.

Returns each episode's final ``fitness`` and ``bc`` (and any other per-episode entries the env reports,
such as ``escaped``), its length, and the observation sums of the episodes chosen for recording.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import torch
from tensordict import TensorDict
from torch import Tensor
from torchrl.envs import EnvBase

from .policy import MLPPolicy

RESULT_KEYS = ("fitness", "bc")


@dataclass
class EpisodeBatch:
    """Outcome of K episodes, one per policy."""

    fitness: Tensor
    bc: Tensor
    lengths: Tensor
    extras: dict[str, Tensor] = field(default_factory=dict)
    obs_sum: Tensor | None = None
    obs_sumsq: Tensor | None = None
    obs_count: int = 0


def reset_seeded(env: EnvBase, seeds: Tensor) -> TensorDict:
    """Reset so that episode k is a pure function of ``seeds[k]``.

    A batched env of this project reads ``episode_seed`` from the reset tensordict; a single env (a
    TorchRL gymnasium wrapper) is reset with gymnasium's ``seed=``.
    """
    if env.batch_size == torch.Size([]):
        if seeds.numel() != 1:
            raise ValueError(f"an unbatched env runs one episode at a time, got {seeds.numel()} seeds")
        return env.reset(seed=int(seeds.reshape(-1)[0]))
    return env.reset(TensorDict({"episode_seed": seeds.reshape(env.batch_size)}, batch_size=env.batch_size))


def rollout(
    env: EnvBase,
    policy: MLPPolicy,
    params: Tensor,
    seeds: Tensor,
    obs_mean: Tensor,
    obs_std: Tensor,
    obs_clip: float,
    record: Tensor,
    max_steps: int,
    extra_keys: Sequence[str] = (),
) -> EpisodeBatch:
    """Run one episode per row of ``params`` (K, D) in ``env`` (batch of K, or unbatched for K = 1)."""
    k = params.shape[0]
    shape = env.batch_size
    td = reset_seeded(env, seeds)
    alive = torch.ones(k, dtype=torch.bool)
    lengths = torch.zeros(k, dtype=torch.int64)
    final: dict[str, Tensor] = {}
    obs_sum = torch.zeros(policy.obs_dim, dtype=torch.float64)
    obs_sumsq = torch.zeros(policy.obs_dim, dtype=torch.float64)
    obs_count = 0
    nxt = td
    for _ in range(max_steps):
        obs = td["observation"].reshape(k, -1)
        rec = record & alive
        if rec.any():
            o = obs[rec].double()
            obs_sum += o.sum(0)
            obs_sumsq += (o * o).sum(0)
            obs_count += o.shape[0]
        norm = torch.clamp((obs - obs_mean) / obs_std, -obs_clip, obs_clip)
        td["action"] = policy(params, norm).reshape(*shape, -1)
        nxt = env.step(td)["next"]
        lengths += alive.long()
        done = nxt["done"].reshape(k)
        finished = alive & done
        if finished.any():
            _collect(final, nxt, finished, k, (*RESULT_KEYS, *extra_keys))
        alive &= ~done
        if not alive.any():
            break
        td = nxt
    if alive.any():
        _collect(final, nxt, alive, k, (*RESULT_KEYS, *extra_keys))
    return EpisodeBatch(
        fitness=final["fitness"],
        bc=final["bc"],
        lengths=lengths,
        extras={key: final[key] for key in extra_keys},
        obs_sum=obs_sum,
        obs_sumsq=obs_sumsq,
        obs_count=obs_count,
    )


def _collect(final: dict[str, Tensor], nxt: TensorDict, mask: Tensor, k: int, keys: Sequence[str]) -> None:
    for key in keys:
        value = nxt[key].reshape(k, *nxt[key].shape[len(nxt.batch_size) :])
        if key not in final:
            final[key] = torch.zeros_like(value)
        final[key][mask] = value[mask]
