"""Episodes in a TorchRL env of K slots: obs → normalise → policy (K networks at once) → step.

A slot whose episode ends takes the next job from the work source and is reset alone, so K policies keep
stepping together until the work runs out. Each episode's final ``fitness``, ``bc`` (and any other
per-episode entries the env reports, such as ``escaped``), its length, whether it is ``invalid`` (a
non-finite observation ended it, or its fitness or BC is not finite) and, for recorded valid episodes,
its observation sums are returned per job.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDict
from torch import Tensor
from torchrl.envs import EnvBase

from . import stopping
from .evaluation import EMPTY, EpisodeError, Evaluation, Jobs, SlotError
from .policy import MLPPolicy

RESULT_KEYS = ("fitness", "bc")


def reset_slots(env: EnvBase, mask: Tensor, seeds: Tensor, current: TensorDict | None = None) -> TensorDict:
    """Reset the slots in ``mask`` with their episode seeds; the output holds every slot's state.

    Batched envs of this project read ``_reset`` and ``episode_seed``; an unbatched env (TorchRL's
    ``GymEnv``, one slot) is reset with gymnasium's ``seed=``.
    """
    if env.batch_size == torch.Size([]):
        return env.reset(seed=int(seeds.reshape(-1)[0]))
    k = env.batch_size[0]
    td = TensorDict(
        {"_reset": mask.reshape(k, 1), "episode_seed": seeds.reshape(k)}, batch_size=env.batch_size
    )
    for key in ("done", "terminated", "truncated"):
        td[key] = current[key] if current is not None else torch.zeros(k, 1, dtype=torch.bool)
    return env.reset(td)


def stream_episodes(
    env: EnvBase,
    policy: MLPPolicy,
    jobs: Jobs,
    work,
    obs_mean: Tensor,
    obs_std: Tensor,
    obs_clip: float,
    max_steps: int,
    extra_keys: Sequence[str] = (),
    name: str = "env",
) -> Evaluation:
    """Run the jobs ``work`` hands out, K at a time, refilling slots as episodes end. ``name`` names the
    env in the ``EpisodeError`` raised if it fails."""
    k = 1 if env.batch_size == torch.Size([]) else env.batch_size[0]
    shape, keys = env.batch_size, (*RESULT_KEYS, *extra_keys)
    slot_job = torch.full((k,), -1, dtype=torch.int64)
    slot_steps = torch.zeros(k, dtype=torch.int64)
    params = torch.zeros(k, policy.num_params)
    obs_sum = torch.zeros(k, policy.obs_dim, dtype=torch.float64)
    obs_sumsq = torch.zeros_like(obs_sum)
    invalid = torch.zeros(k, dtype=torch.bool)  # the slot's episode met a non-finite observation
    out: dict[str, list[Tensor]] = {key: [] for key in (*keys, "index", "length", "invalid")}
    rec: dict[str, list[Tensor]] = {key: [] for key in ("index", "sum", "sumsq", "count")}

    def fill(free: Tensor) -> Tensor:
        """Give the free slots new jobs; returns the slots that got one."""
        new = work.take(int(free.numel()))
        slots = free[: new.numel()]
        slot_job[free] = -1
        if new.numel():
            slot_job[slots] = new
            slot_steps[slots] = 0
            invalid[slots] = False
            params[slots] = jobs.params(new).to(params.dtype)
            obs_sum[slots] = 0.0
            obs_sumsq[slots] = 0.0
        return slots

    slots = fill(torch.arange(k))
    if slots.numel() == 0:
        return EMPTY
    seeds = torch.zeros(k, dtype=torch.int64)
    seeds[slots] = jobs.seeds[slot_job[slots]]
    mask = torch.zeros(k, dtype=torch.bool)
    mask[slots] = True
    reset_env = guarded(reset_slots, name, slot_job, jobs)
    step_env = guarded(env.step, name, slot_job, jobs)
    td = reset_env(env, mask, seeds)
    while (slot_job >= 0).any():
        stopping.check()
        active = slot_job >= 0
        obs = td["observation"].reshape(k, -1)
        recording = active & jobs.record[slot_job.clamp(min=0)]
        if recording.any():
            o = obs[recording].double()
            obs_sum[recording] += o
            obs_sumsq[recording] += o * o
        norm = torch.clamp((obs - obs_mean) / obs_std, -obs_clip, obs_clip).nan_to_num_(0.0)
        td["action"] = policy(params, norm).reshape(*shape, -1)
        nxt = step_env(td)["next"]
        slot_steps += active.long()
        broken = active & ~torch.isfinite(nxt["observation"].reshape(k, -1)).all(dim=1)
        invalid |= broken
        done = active & (nxt["done"].reshape(k) | (slot_steps >= max_steps) | broken)
        if not done.any():
            td = nxt
            continue
        finished = torch.nonzero(done).reshape(-1)
        for key in keys:
            value = nxt[key].reshape(k, *nxt[key].shape[len(nxt.batch_size) :])
            out[key].append(value[finished].clone())
        fitness, bc = out["fitness"][-1], out["bc"][-1].reshape(finished.numel(), -1)
        out["invalid"].append(invalid[finished] | ~torch.isfinite(fitness) | ~torch.isfinite(bc).all(dim=1))
        out["index"].append(slot_job[finished].clone())
        out["length"].append(slot_steps[finished].clone())
        recorded = finished[jobs.record[slot_job[finished]] & ~invalid[finished]]
        if recorded.numel():
            rec["index"].append(slot_job[recorded].clone())
            rec["sum"].append(obs_sum[recorded].clone())
            rec["sumsq"].append(obs_sumsq[recorded].clone())
            rec["count"].append(slot_steps[recorded].double())
        refilled = fill(finished)
        if refilled.numel() == 0 or not (slot_job >= 0).any():
            td = nxt
            continue
        mask = torch.zeros(k, dtype=torch.bool)
        mask[refilled] = True
        seeds = torch.zeros(k, dtype=torch.int64)
        seeds[refilled] = jobs.seeds[slot_job[refilled]]
        reset = reset_env(env, mask, seeds, nxt)
        td = _merge_reset(nxt, reset, mask) if k > 1 else reset
    lengths = torch.cat(out["length"])
    no_obs = torch.zeros(0, policy.obs_dim, dtype=torch.float64)
    return Evaluation(
        indices=torch.cat(out["index"]),
        fitness=torch.cat(out["fitness"]).double(),
        bc=torch.cat(out["bc"]).double(),
        extras={
            **{key: torch.cat(out[key]) for key in extra_keys},
            "episode_length": lengths,
            "invalid": torch.cat(out["invalid"]),
        },
        steps=int(lengths.sum()),
        obs_index=_cat(rec["index"], torch.zeros(0, dtype=torch.int64)),
        obs_sum=_cat(rec["sum"], no_obs),
        obs_sumsq=_cat(rec["sumsq"], no_obs),
        obs_count=_cat(rec["count"], torch.zeros(0, dtype=torch.float64)),
    )


def guarded(fn, name: str, slot_job: Tensor, jobs: Jobs):
    """``fn`` with an env failure re-raised as an ``EpisodeError`` naming the env, job and episode seed
    (the slot comes from a batched env's ``SlotError``; an unbatched env has one slot)."""

    def call(*args):
        try:
            return fn(*args)
        except Exception as err:
            slot = err.slot if isinstance(err, SlotError) else 0
            cause = err.cause if isinstance(err, SlotError) else err
            job = int(slot_job[slot])
            raise EpisodeError(name, job, int(jobs.seeds[job]) if job >= 0 else None, cause) from err

    return call


def _cat(parts: list[Tensor], empty: Tensor) -> Tensor:
    return torch.cat(parts) if parts else empty


def _merge_reset(nxt: TensorDict, reset: TensorDict, mask: Tensor) -> TensorDict:
    """Observations after a partial reset: the reset slots' new state, the others' stepped state."""
    merged = nxt.clone(False)
    merged["observation"] = torch.where(mask[:, None], reset["observation"], nxt["observation"])
    return merged
