"""The point robots as a TorchRL env: ``PointEnv``, a batch of robots (one per offspring) behind one
TensorDict, stepped in one compiled pass."""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from .dynamics import F32, UNBOUNDED
from .world import PointState, PointWorld


class PointEnv(EnvBase):
    """A TorchRL env of ``num_envs`` point robots stepped together; finished robots stay frozen.

    ``reset`` reads an optional ``episode_seed`` (num_envs,) entry: each robot's episode is a pure
    function of its seed. Every step's output carries what ``PointWorld.results`` reports. With
    ``reuse_outputs`` set (the rollout loop sets it while it runs), ``_step`` returns one TensorDict made
    once whose entries are views of the env's own numpy buffers, overwritten by the next step; off (the
    default), every step returns new tensors, as TorchRL callers expect.

    Args:
        num_envs: the number of robots K.
        world: the robots' world; None: one made from ``world_kwargs``.
        **world_kwargs (Any): ``PointWorld``'s arguments, where ``world`` is None.
    """

    reuse_outputs: bool = False

    def __init__(self, num_envs: int = 1, world: PointWorld | None = None, **world_kwargs) -> None:
        super().__init__(batch_size=torch.Size([num_envs]))
        self.world = world if world is not None else PointWorld(**world_kwargs)
        n, w = num_envs, self.world
        keys = w.result_keys()
        obs = Composite(shape=(n,))
        for key, (shape, dtype) in keys.items():
            flag = dtype is np.bool_
            obs[key] = Categorical(2, shape=(n,), dtype=torch.bool) if flag else Unbounded(shape=(n, *shape))
        self.observation_spec = obs
        smooth = w.dynamics in UNBOUNDED
        self.action_spec = Unbounded(shape=(n, w.act_dim)) if smooth else Bounded(-1.0, 1.0, (n, w.act_dim))
        self.reward_spec = Unbounded(shape=(n, 1))
        flag = Categorical(2, shape=(n, 1), dtype=torch.bool)
        self.done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(), shape=(n,))
        self._seeds = torch.zeros(n, dtype=torch.int64)
        self._state = PointState.initial(w.directions(self._seeds), w.counters)
        self._results = {key: np.zeros((n, *shape), dtype) for key, (shape, dtype) in keys.items()}
        self._reward = np.zeros((n, 1), F32)
        self._done = np.zeros((n, 1), bool)
        views = {**self._results, "reward": self._reward, "done": self._done, "truncated": self._done}
        views["terminated"] = np.zeros((n, 1), bool)
        self._outputs = TensorDict._new_unsafe(
            {key: torch.from_numpy(value) for key, value in views.items()}, batch_size=self.batch_size
        )

    @property
    def geometry(self) -> dict | None:
        """What the trap's walls look like from above, for plots (``Task.geometry``)."""
        return self.world.geometry

    def _report(self) -> None:
        self.world.report(self._state, self._results)
        np.greater_equal(self._state.arrays.t[:, None], self.world.max_steps, out=self._done)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        """Reset every robot, or those in ``_reset``; ``episode_seed`` seeds each reset episode."""
        n = self.batch_size[0]
        mask = torch.ones(n, dtype=torch.bool)
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict["_reset"].reshape(n)
        if tensordict is not None and "episode_seed" in tensordict.keys():
            seeds = tensordict["episode_seed"].reshape(n).to(torch.int64)
            self._seeds = torch.where(mask, seeds, self._seeds)
        rows = mask.numpy()
        self._state.restart(rows, self.world.directions(self._seeds[mask]))
        self._report()
        return self._outputs.exclude("reward").clone()

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        fitness, reward = self._results["fitness"], self._reward[:, 0]
        np.copyto(reward, fitness)  # the fitness before the step, in the reward's own buffer
        self.world.step(self._state, tensordict["action"], self._results)
        np.greater_equal(self._state.arrays.t[:, None], self.world.max_steps, out=self._done)
        np.subtract(fitness, reward, out=reward)
        return self._outputs if self.reuse_outputs else self._outputs.clone()

    def _set_seed(self, seed: int | None) -> None:
        base = 0 if seed is None else int(seed)
        self._seeds = base + torch.arange(self.batch_size[0], dtype=torch.int64)
