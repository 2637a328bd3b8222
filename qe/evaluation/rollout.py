"""Episodes in a TorchRL env of K slots: obs → normalise → policy (K networks at once) → step.

A slot whose episode ends takes the next job from the work source and is reset alone, so K policies keep
stepping together until the work runs out. Each episode's final ``fitness``, ``bc`` (and any other
per-episode entries the env reports, such as ``escaped``), its length, whether it is ``invalid`` (a
non-finite observation ended it, or its fitness or BC is not finite) and, for recorded valid episodes,
its observation sums are returned per job.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torch import Tensor
from torchrl.envs import EnvBase

from qe import stopping

from .obs_norm import check_rows, normalize_rows
from .policy import MLPPolicy
from .records import EMPTY, EpisodeError, Evaluation, Jobs, SlotError

RESULT_KEYS = ("fitness", "bc")


def reset_slots(env: EnvBase, mask: Tensor, seeds: Tensor, current: TensorDict | None = None) -> TensorDict:
    """Reset the slots in ``mask`` with their episode seeds; the output holds every slot's state.

    Batched envs of this project read ``_reset`` and ``episode_seed``; an unbatched env (TorchRL's
    ``GymEnv``, one slot) is reset with gymnasium's ``seed=``.

    Args:
        env: the env of K slots (or an unbatched one).
        mask: which slots to reset, a bool tensor (K,).
        seeds: the slots' episode seeds, an int64 tensor (K,) (only the masked ones are read).
        current: the env's current state, whose done flags the reset TensorDict carries; None at the start.

    Returns:
        The env's state after the reset.
    """
    if env.batch_size == torch.Size([]):
        return env.reset(seed=int(seeds.reshape(-1)[0]))
    k = env.batch_size[0]
    td = TensorDict(
        {"_reset": mask.reshape(k, 1), "episode_seed": seeds.reshape(k)}, batch_size=env.batch_size
    )
    for key in ("done", "terminated", "truncated"):
        td[key] = current[key].clone() if current is not None else torch.zeros(k, 1, dtype=torch.bool)
    return env.reset(td)


class DirectStep:
    """``env.step`` without ``EnvBase.step``'s per-call work, as TorchRL's own ``SerialEnv`` and
    ``TransformedEnv`` step their inner envs: ``env._step(td)`` returns the next state directly.

    What ``EnvBase.step`` adds is skipped because the loop never uses it (a partial-step ``_step`` mask,
    a preset ``next``, the shape assertion of a TensorDict it built with the env's batch size), except
    ``_step_proc_data`` (reward reshaped to its spec, missing done keys filled, type checks): it runs on
    the first step, and on every later one only if it changed that first output or the env runs type
    checks. An env that overrides ``step`` itself is stepped through it.

    Args:
        env: the env stepped.
    """

    def __init__(self, env: EnvBase) -> None:
        self.env = env
        self.complete: bool | None = None  # whether _step's own output needs no completion
        self.keys = (*env.done_keys, *env.reward_keys)
        self.own_step = type(env).step is not EnvBase.step

    def __call__(self, td: TensorDictBase) -> TensorDictBase:
        env = self.env
        if self.own_step:
            return env.step(td).get("next")
        # TorchRL's private _step (and _step_proc_data below), as its own SerialEnv and TransformedEnv call
        # them: the public step would add its per-call work on every step of every slot, and that per-step
        # cost of the loop beside the physics is what `python -m qe.bench throughput` measures (its step split
        # with mj_step a no-op); tests/evaluation/test_rollout.py checks the output is completed as step's.
        out = env._step(td)
        if self.complete:
            return out
        if self.complete is False:
            return env._step_proc_data(out)
        before = [out.get(key, None) for key in self.keys]
        out = env._step_proc_data(out)
        same = all(b is not None and out.get(key) is b for key, b in zip(self.keys, before, strict=True))
        self.complete = same and not env.run_type_checks
        return out


class EpisodeStream:
    """The jobs ``work`` hands out, K at a time in an env of K slots, refilling slots as episodes end.

    The per-slot bookkeeping (which job a slot runs, since when, whether it records, whether it met a
    non-finite observation) is numpy arrays held here and touched only when an episode ends; the
    normalised observations and the actions are written into buffers made once (``BoundPolicy``'s), the
    env is stepped with ``DirectStep``, and an env that offers it (``reuse_outputs``, as
    ``BatchedGymEnv``) hands back the same output TensorDict every step, since the loop copies whatever it
    keeps. ``name`` names the env in the ``EpisodeError`` raised if it fails.

    Args:
        env: the env of K slots.
        policy: the policies' shape; K of them are bound to the slots.
        jobs: the generation's jobs.
        work (LocalWork | StoreWork): hands out the job indices this process evaluates.
        obs_mean: the observation means, a (obs_dim,) tensor, frozen for the generation.
        obs_std: the observation standard deviations, a (obs_dim,) tensor.
        obs_clip: the bound of a normalised observation.
        max_steps: the most env steps of an episode.
        extra_keys: the env's further per-episode entries to keep as extras.
        name: the env's name, for an ``EpisodeError``.
    """

    def __init__(
        self,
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
    ) -> None:
        self.env, self.policy, self.jobs, self.work = env, policy, jobs, work
        self.obs_mean, self.obs_std, self.obs_clip, self.max_steps = obs_mean, obs_std, obs_clip, max_steps
        self.extra_keys = tuple(extra_keys)
        self.keys = (*RESULT_KEYS, *self.extra_keys)
        k = self.k = 1 if env.batch_size == torch.Size([]) else env.batch_size[0]
        self.t = 0  # steps taken so far; a slot's episode has taken t - slot_start[slot]
        self.slot_job = np.full(k, -1, dtype=np.int64)
        self.slot_start = np.zeros(k, dtype=np.int64)
        self.active = np.zeros(k, dtype=bool)
        self.invalid = np.zeros(k, dtype=bool)  # the slot's episode met a non-finite observation
        self.recording = np.zeros(k, dtype=bool)  # the slot's episode records its observations
        self.n_active = self.n_recording = 0
        self.job_records = jobs.record.numpy()
        self.forward = policy.bind(k)
        self.obs_sum = torch.zeros(k, policy.obs_dim, dtype=torch.float64)
        self.obs_sumsq = torch.zeros_like(self.obs_sum)
        self.recorders = np.zeros(0, dtype=np.int64)  # the slots whose episode records: ``recording``'s
        self.out: dict[str, list[Tensor]] = {key: [] for key in (*self.keys, "index", "length", "invalid")}
        self.rec: dict[str, list[Tensor]] = {key: [] for key in ("index", "sum", "sumsq", "count")}
        self.reset_env = guarded(reset_slots, name, self.slot_job, jobs)
        self.step_env = guarded(DirectStep(env), name, self.slot_job, jobs)
        self.reuse = getattr(env, "reuse_outputs", None)  # None: the env does not offer it; else its setting
        self.seen: list = [None, None]  # the last state TensorDict read, and its (obs, obs numpy, done) views
        self.rows: tuple | None = None  # normalize_rows's mean, std and out, once ``normaliser`` made them

    def fill(self, free: np.ndarray) -> np.ndarray:
        """Give the free slots new jobs; returns the slots that got one.

        Args:
            free: the free slots' indices.

        Returns:
            The slots that got a job, the first of ``free``; fewer (or none) when the work runs out.
        """
        new = self.work.take(len(free))
        slots = free[: new.numel()]
        self.slot_job[free], self.active[free], self.recording[free] = -1, False, False
        if len(slots):
            numbers, rows = new.numpy(), torch.from_numpy(slots)
            self.slot_job[slots], self.active[slots], self.slot_start[slots] = numbers, True, self.t
            self.invalid[slots], self.recording[slots] = False, self.job_records[numbers]
            self.forward.load(slots, self.jobs.params(new))
            self.obs_sum[rows] = 0.0
            self.obs_sumsq[rows] = 0.0
        self.recorders = np.flatnonzero(self.recording)
        self.n_active, self.n_recording = int(self.active.sum()), len(self.recorders)
        return slots

    def keep(self, finished: np.ndarray, steps: np.ndarray, state: TensorDictBase) -> None:
        """Copy out the results of the episodes that ended in the ``finished`` slots.

        Args:
            finished: the slots' indices.
            steps: each slot's episode length so far, (K,).
            state: the env's state at the step the episodes ended.
        """
        out, k = self.out, self.k
        rows = torch.from_numpy(finished)
        for key in self.keys:
            value = state.get(key)
            out[key].append(value.reshape(k, *value.shape[len(state.batch_size) :])[rows].clone())
        fitness, bc = out["fitness"][-1], out["bc"][-1].reshape(len(finished), -1)
        bad = ~torch.isfinite(fitness) | ~torch.isfinite(bc).all(dim=1)
        out["invalid"].append(torch.from_numpy(self.invalid[finished]) | bad)
        out["index"].append(torch.from_numpy(self.slot_job[finished]))
        out["length"].append(torch.from_numpy(steps[finished]))
        recorded = finished[self.recording[finished] & ~self.invalid[finished]]
        if len(recorded):
            rows = torch.from_numpy(recorded)
            self.rec["index"].append(torch.from_numpy(self.slot_job[recorded]))
            self.rec["sum"].append(self.obs_sum[rows].clone())
            self.rec["sumsq"].append(self.obs_sumsq[rows].clone())
            self.rec["count"].append(torch.from_numpy(steps[recorded]).double())

    def reset(self, slots: np.ndarray, current: TensorDict | None) -> TensorDict:
        """Reset ``slots`` with their jobs' episode seeds; the others keep ``current``'s state.

        Args:
            slots: the slots' indices.
            current: the env's current state; None at the start.

        Returns:
            The state of every slot.
        """
        k, idx = self.k, torch.from_numpy(slots)
        mask = torch.zeros(k, dtype=torch.bool)
        mask[idx] = True
        seeds = torch.zeros(k, dtype=torch.int64)
        seeds[idx] = self.jobs.seeds[torch.from_numpy(self.slot_job[slots])]
        state = self.reset_env(self.env, mask, seeds, current)
        return _merge_reset(current, state, mask) if current is not None and k > 1 else state

    def read(self, state: TensorDictBase) -> tuple[Tensor, np.ndarray, np.ndarray]:
        """The state's observations (K, obs_dim), them as numpy, and its done flags (K,) as numpy; an
        env that reuses its output TensorDict hands back the same views, so they are made once, and each
        new view is checked against ``normalize_rows``'s other arrays (``check_rows``) once.

        Args:
            state: the env's state.

        Returns:
            (observations (K, obs_dim), their numpy view, done flags (K,)).
        """
        if state is not self.seen[0] or self.reuse is None:
            obs = state.get("observation").reshape(self.k, -1)
            obs_np = obs.numpy()
            if self.rows is not None:
                check_rows(obs_np, *self.rows)
            self.seen[:] = state, (obs, obs_np, state.get("done").reshape(self.k).numpy())
        return self.seen[1]

    def run(self) -> Evaluation:
        """Every job's episode.

        Returns:
            The evaluation of every job ``work`` handed out (``result``); an empty one if it handed none.
        """
        if not len(self.fill(np.arange(self.k))):
            return EMPTY
        if self.reuse is not None:
            self.env.reuse_outputs = True
        try:
            self.loop()
        finally:
            if self.reuse is not None:
                self.env.reuse_outputs = self.reuse
        return self.result()

    def loop(self) -> None:
        """Step the K slots until the work runs out: record, act, step, normalise the new observations; at
        the steps where episodes end, keep their results and refill their slots."""
        k, forward, max_steps = self.k, self.forward, self.max_steps
        active, slot_start = self.active, self.slot_start
        obs_sum, obs_sumsq = self.obs_sum.numpy(), self.obs_sumsq.numpy()  # views: fill() zeroes rows
        td = self.reset(np.flatnonzero(active), None)
        obs, obs_np, _ = self.read(td)
        norm, norm_np, mean_np, std_np, clip = self.normaliser(obs)
        normalize_rows(obs_np, mean_np, std_np, clip, norm_np)
        action, action_key = forward.actions.view(*self.env.batch_size, -1), self.env.action_key
        if action.shape != self.env.action_spec.shape:  # the env (or its compiled stepper) reads them as is
            raise ValueError(
                f"the policies give actions of shape {tuple(action.shape)}; the env takes"
                f" {tuple(self.env.action_spec.shape)}"
            )
        deadline = self.t + max_steps
        armed = None  # the state TensorDict that already holds the action buffer
        while self.n_active:
            stopping.check()
            if self.n_recording:
                rows = self.recorders
                o = obs_np[rows].astype(np.float64)
                obs_sum[rows] += o
                obs_sumsq[rows] += o * o
            if norm is None:  # normalised straight into the policy's input buffer
                forward.step()
            else:
                forward(norm)
            if td is not armed:
                if td.get(action_key, None) is not action:
                    td.set(action_key, action)
                armed = td
            nxt = td = self.step_env(td)
            self.t += 1
            obs, obs_np, done_np = self.read(nxt)
            finite_obs = normalize_rows(obs_np, mean_np, std_np, clip, norm_np)
            if self.t < deadline and finite_obs:
                if not (done_np.any() if self.n_active == k else (done_np & active).any()):
                    continue
            refilled = self.end_episodes(done_np, obs_np, nxt)
            if refilled is None:
                continue
            if not self.n_active:
                break
            deadline = int(slot_start[active].min()) + max_steps
            if len(refilled):
                td = self.reset(refilled, nxt)
                obs, obs_np, _ = self.read(td)
                normalize_rows(obs_np, mean_np, std_np, clip, norm_np)

    def normaliser(self, obs: Tensor) -> tuple:
        """Where the loop writes (obs − mean) / std clipped, NaN → 0 (``normalize_rows``, one compiled pass
        that also tells whether the observations are finite): in the dtype torch promotes obs and the
        statistics to (the same bits as its ops), straight into the policy's input buffer where that is
        the policy's dtype (then the tensor ``norm`` is None). Returns (norm, its numpy view, mean, std,
        clip), the last three in that dtype.

        Args:
            obs: the first observations, (K, obs_dim), which set the dtype.

        Returns:
            (norm or None, norm's numpy buffer, mean, std, clip).
        """
        dtype = torch.promote_types(obs.dtype, self.obs_mean.dtype)
        into_policy = dtype == self.forward.actions.dtype
        norm = None if into_policy else torch.empty(self.k, self.policy.obs_dim, dtype=dtype)
        norm_np = self.forward.input if into_policy else norm.numpy()
        mean_np, std_np = self.obs_mean.to(dtype).numpy(), self.obs_std.to(dtype).numpy()
        check_rows(obs.numpy(), mean_np, std_np, norm_np)
        self.rows = (mean_np, std_np, norm_np)
        return norm, norm_np, mean_np, std_np, norm_np.dtype.type(self.obs_clip)

    def end_episodes(
        self, done_np: np.ndarray, obs_np: np.ndarray, state: TensorDictBase
    ) -> np.ndarray | None:
        """The episodes that ended at this step (done, a non-finite observation, or ``max_steps``): their
        results kept and their slots refilled; returns the refilled slots, None if none ended.

        Args:
            done_np: the slots' done flags, (K,).
            obs_np: the slots' new observations, (K, obs_dim).
            state: the env's state after the step.

        Returns:
            The refilled slots, or None.
        """
        active = self.active
        done = done_np & active
        finite = np.isfinite(obs_np).all(axis=1)
        steps = self.t - self.slot_start
        broken = active & ~finite
        self.invalid[broken] = True
        done |= broken | (active & (steps >= self.max_steps))
        if not done.any():
            return None
        finished = np.flatnonzero(done)
        self.keep(finished, steps, state)
        return self.fill(finished)

    def result(self) -> Evaluation:
        """The kept episodes as one Evaluation (in the order they ended; ``assemble`` orders jobs).

        Returns:
            The evaluation, with ``episode_length`` and ``invalid`` extras and the recorded observation sums.
        """
        out, rec, obs_dim = self.out, self.rec, self.policy.obs_dim
        lengths = torch.cat(out["length"])
        no_obs = torch.zeros(0, obs_dim, dtype=torch.float64)
        return Evaluation(
            indices=torch.cat(out["index"]),
            fitness=torch.cat(out["fitness"]).double(),
            bc=torch.cat(out["bc"]).double(),
            extras={
                **{key: torch.cat(out[key]) for key in self.extra_keys},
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
    (the slot comes from a batched env's ``SlotError``; an unbatched env has one slot).

    Args:
        fn (Callable[..., TensorDictBase]): the env call (``reset_slots``, a ``DirectStep``).
        name: the env's name.
        slot_job: each slot's job index (−1: none), read when an error is raised.
        jobs: the jobs, for the episode seed.

    Returns:
        (Callable[..., TensorDictBase]): A callable taking ``fn``'s positional arguments.
    """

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
