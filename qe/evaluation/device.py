"""Episodes whose physics, task and policies all run on one torch device (a GPU, or the CPU for tests):
the N offspring's MLPs as one batched product a layer, the observations normalised there, the env's
outputs read there (``qe.envs.warp.WarpEnv``'s ``start`` / ``advance``), nothing copied to the host until
the episodes end.

Unlike ``EpisodeStream``'s slots, which refill as episodes end, a wave of N episodes starts together and
runs until every one has ended or the step limit is reached; an episode that ends waits, masked, its
results kept from the step it ended. The work source hands out the next wave.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from qe import stopping

from .policy import ACTIVATIONS, TANH, MLPPolicy
from .records import EMPTY, EpisodeError, Evaluation, Jobs, concat

RESULT_KEYS = ("fitness", "bc")


class DevicePolicies:
    """n policies of ``policy``'s shape from their parameter rows θ (n, D) on a device, applied as one
    ``torch.baddbmm`` a layer: W_l and b_l are views of the rows (no copy), so θ_i = μ + σ·s_i·ε_i is
    materialised once, where the rows were built.

    Args:
        policy: the network's shape.
        params: the parameter rows θ (n, D), float32, on the device the observations will be on.
    """

    def __init__(self, policy: MLPPolicy, params: Tensor) -> None:
        n = params.shape[0]
        self.layers = [
            (params[:, w_off:b_off].view(n, n_in, n_out), params[:, b_off : b_off + n_out].unsqueeze(1))
            for w_off, n_in, n_out, b_off in policy.layers
        ]
        self.hidden_tanh = ACTIVATIONS[policy.activation] == TANH

    def __call__(self, obs: Tensor) -> Tensor:
        """The actions (n, act_dim) for the normalised observations ``obs`` (n, obs_dim).

        Args:
            obs: the observations, float32 on the rows' device.

        Returns:
            The actions (the env clips them).
        """
        h = obs.unsqueeze(1)
        last = len(self.layers) - 1
        for i, (w, b) in enumerate(self.layers):
            h = torch.baddbmm(b, h, w)
            if i < last:
                h = torch.tanh(h) if self.hidden_tanh else torch.relu(h)
        return h.squeeze(1)


class DeviceEpisodes:
    """The jobs ``work`` hands out, a wave of up to N (the env's slots) at a time, all on ``env.device``.

    The results are ``EpisodeStream``'s: each episode's final ``fitness``, ``bc`` and extras, its length,
    whether it is ``invalid`` (a non-finite observation ended it, or its fitness or BC is not finite), and
    the observation sums of the recorded ones (the observations the policy was given, before
    normalisation, in float64). An episode ends when the env says so, at ``max_steps``, or at a non-finite
    observation.

    Args:
        env (qe.envs.warp.WarpEnv): the env of N slots, stepped with ``start`` / ``advance``.
        policy: the policies' shape.
        jobs: the generation's jobs (``params(indices, device)`` builds their rows on the device).
        work (LocalWork | StoreWork): hands out the job indices this process evaluates.
        obs_mean: the observation means (obs_dim,), frozen for the generation.
        obs_std: the observation standard deviations (obs_dim,).
        obs_clip: the bound of a normalised observation.
        max_steps: the most env steps of an episode.
        extra_keys: the env's further per-episode entries to keep as extras.
        name: the env's name, for an ``EpisodeError``.

    Raises:
        EpisodeError: a wave's worlds outgrew their contacts or constraint rows (MuJoCo Warp drops the
            excess, so those episodes are not MuJoCo's physics), naming the first such job.
    """

    def __init__(
        self,
        env,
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
        self.device = env.worlds.torch_device
        self.mean = obs_mean.to(self.device, torch.float64)
        self.std = obs_std.to(self.device, torch.float64)
        self.clip, self.max_steps = float(obs_clip), int(max_steps)
        self.keys = (*RESULT_KEYS, *extra_keys)
        self.extra_keys = tuple(extra_keys)
        self.name = name

    def run(self) -> Evaluation:
        """Every job's episode, wave after wave.

        Returns:
            The evaluation of every job ``work`` handed out; an empty one if it handed none.
        """
        waves = []
        while len(idx := self.work.take(self.env.batch_size[0])):
            waves.append(self.wave(idx))
        return concat(waves) if waves else EMPTY

    def normalise(self, obs: Tensor) -> Tensor:
        """(obs − mean) / std in float64, clipped to ±clip, NaN → 0, as float32 (``normalize_rows``'s rule).

        Args:
            obs: the observations (n, obs_dim).

        Returns:
            The policies' input (n, obs_dim), float32.
        """
        norm = ((obs.double() - self.mean) / self.std).clamp(-self.clip, self.clip)
        return torch.nan_to_num(norm, nan=0.0).float()

    def check_room(self, idx: Tensor) -> None:
        """Refuse a wave in which a world outgrew what MuJoCo Warp allocated (``WarpWorlds.overflowed``).

        Args:
            idx: the wave's jobs, slot i running job ``idx[i]``.

        Raises:
            EpisodeError: naming the first such job and how to give the worlds more room.
        """
        worlds = self.env.worlds
        over = worlds.overflowed()[: idx.numel()]
        if not bool(over.any()):
            return
        first = int(idx[int(torch.nonzero(over)[0])])
        cause = RuntimeError(
            f"MuJoCo Warp ran out of contacts or constraint rows in {int(over.sum())} of {idx.numel()} "
            f"worlds (nconmax={worlds.nconmax}, njmax={worlds.njmax} a world) and dropped the excess: raise "
            "env.task.make_env.nconmax and env.task.make_env.njmax"
        )
        raise EpisodeError(self.name, first, int(self.jobs.seeds[first]), cause)

    def wave(self, idx: Tensor) -> Evaluation:
        """The episodes of the jobs ``idx`` (at most N), started together in slots 0..n − 1.

        Args:
            idx: the jobs' indices, an int64 tensor (n,).

        Returns:
            Their evaluation, in ``idx``'s order.
        """
        env, dev, n = self.env, self.device, idx.numel()
        out = env.device_outputs
        policies = DevicePolicies(self.policy, self.jobs.params(idx, dev))
        env.idle()  # the slots beyond n (and any left running by the last wave) wait
        env.start(torch.arange(n), self.jobs.seeds[idx].tolist())
        env.worlds.clear_overflow()
        record = self.jobs.record[idx].to(dev)
        obs_sum = torch.zeros(n, self.policy.obs_dim, dtype=torch.float64, device=dev)
        obs_sumsq = torch.zeros_like(obs_sum)
        running = torch.ones(n, dtype=torch.bool, device=dev)
        broken_seen = torch.zeros(n, dtype=torch.bool, device=dev)  # a non-finite observation ended it
        length = torch.zeros(n, dtype=torch.int64, device=dev)
        kept = {key: out[key][:n].clone() for key in self.keys}
        actions = torch.zeros(env.batch_size[0], env.action_spec.shape[-1], device=dev)
        obs = out["observation"][:n]
        for t in range(1, self.max_steps + 1):
            stopping.check()
            seen = obs.double()
            rows = (record & running)[:, None]
            obs_sum += torch.where(rows, seen, 0.0)
            obs_sumsq += torch.where(rows, seen * seen, 0.0)
            actions[:n] = policies(self.normalise(obs))
            env.advance(actions)
            obs = out["observation"][:n]
            broken = running & ~torch.isfinite(obs).all(1)
            ended = running & (out["done"][:n, 0] | broken | (t >= self.max_steps))
            broken_seen |= broken
            length = torch.where(ended, t, length)
            for key in self.keys:
                value = out[key][:n]
                kept[key] = torch.where(ended.reshape(-1, *([1] * (value.dim() - 1))), value, kept[key])
            running &= ~ended
            if not bool(running.any()):  # one host sync a step: whether to go on
                break
        self.check_room(idx)
        recorded = record & ~broken_seen  # as EpisodeStream: what a finite episode saw counts
        return self.evaluation(idx, kept, length, broken_seen, recorded, obs_sum, obs_sumsq)

    def evaluation(
        self,
        idx: Tensor,
        kept: dict[str, Tensor],
        length: Tensor,
        broken: Tensor,
        recorded: Tensor,
        obs_sum: Tensor,
        obs_sumsq: Tensor,
    ) -> Evaluation:
        """A wave's results, brought to the host as ``EpisodeStream`` returns them.

        Args:
            idx: the wave's jobs (n,).
            kept: each per-episode key's value at the step its episode ended, on the device.
            length: each episode's steps (n,).
            broken: the episodes a non-finite observation ended (n,).
            recorded: the episodes whose observation sums count (n,).
            obs_sum: Σ obs of each episode (n, obs_dim), float64.
            obs_sumsq: Σ obs² of each episode (n, obs_dim), float64.

        Returns:
            The evaluation, in ``idx``'s order.
        """
        fitness, bc = kept["fitness"], kept["bc"].reshape(idx.numel(), -1)
        invalid = broken | ~torch.isfinite(fitness) | ~torch.isfinite(bc).all(1)
        lengths = length.cpu()
        return Evaluation(
            indices=idx.clone(),
            fitness=fitness.double().cpu(),
            bc=bc.double().cpu(),
            extras={
                **{key: kept[key].cpu() for key in self.extra_keys},
                "episode_length": lengths,
                "invalid": invalid.cpu(),
            },
            steps=int(lengths.sum()),
            obs_index=idx[recorded.cpu()],
            obs_sum=obs_sum[recorded].cpu(),
            obs_sumsq=obs_sumsq[recorded].cpu(),
            obs_count=length[recorded].double().cpu(),
        )
