"""One point robot as a gymnasium env: ``PointGymEnv`` (the ids ``qe/Point-v0`` and the others)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch

from .dynamics import UNBOUNDED
from .world import DIRECTIONS, PointState, PointWorld


class PointGymEnv(gym.Env):
    """One point robot as a gymnasium env; ``info`` carries what ``PointWorld.results`` reports.

    Args:
        **world_kwargs (Any): ``PointWorld``'s arguments.
    """

    metadata = {"render_modes": []}

    def __init__(self, **world_kwargs) -> None:
        self.world = PointWorld(**world_kwargs)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.world.obs_dim,), np.float32)
        bound = np.inf if self.world.dynamics in UNBOUNDED else 1.0
        self.action_space = gym.spaces.Box(-bound, bound, (self.world.act_dim,), np.float32)

    @property
    def geometry(self) -> dict | None:
        """What the trap's walls look like from above, for plots (``Task.geometry``)."""
        return self.world.geometry

    def _observe(self) -> tuple[np.ndarray, dict]:
        res = {k: v[0].numpy()[()] for k, v in self.world.results(self._state).items()}  # scalars as numpy's
        self._fitness = float(res["fitness"])
        return res.pop("observation"), res

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A robot at rest at the origin, its direction drawn from the env's RNG if directional.

        Args:
            seed: seeds the env's RNG (gymnasium's); None keeps its stream.
            options: unused (gymnasium's API).

        Returns:
            (tuple[np.ndarray, dict]): (obs, info), ``info`` holding what ``PointWorld.results`` reports but
                the observation.
        """
        super().reset(seed=seed)
        k = int(self.np_random.integers(8)) if self.world.directional else 0
        self._state = PointState.initial(DIRECTIONS[k][None], self.world.counters)
        return self._observe()

    def step(self, action):
        """One step of the robot.

        Args:
            action (np.ndarray): the action, (2,).

        Returns:
            (tuple[np.ndarray, float, bool, bool, dict]): (obs, reward, terminated, truncated, info); the
                reward is the step's change of fitness; never terminated, truncated after ``max_steps``.
        """
        before = self._fitness
        self.world.advance(self._state, torch.as_tensor(np.asarray(action, dtype=np.float32)).reshape(1, -1))
        obs, info = self._observe()
        truncated = bool(self._state.t[0] >= self.world.max_steps)
        return obs, float(info["fitness"]) - before, False, truncated, info
