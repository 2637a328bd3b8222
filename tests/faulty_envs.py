"""Test envs as gymnasium ids (``tests.faulty_envs:qe_test/...``): point robots with injected faults, and
Box envs of shapes and dtypes the MLP policies cannot take as they are."""

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import register

from qe.envs import point_robot
from qe.envs.point import PointGymEnv


class FaultyPointEnv(PointGymEnv):
    """Every ``every``-th episode seed goes bad at step ``at``: its observation becomes NaN (``nan_obs``),
    its reported fitness infinite (``inf_fitness``), or ``step`` raises (``raise_``)."""

    def __init__(self, fault: str = "nan_obs", every: int = 5, at: int = 10, **world_kwargs) -> None:
        super().__init__(**world_kwargs)
        self.fault, self.every, self.at = fault, every, at

    def reset(self, *, seed=None, options=None):
        self._bad = seed is not None and seed % self.every == 0
        self._steps = 0
        return super().reset(seed=seed, options=options)

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        self._steps += 1
        if self._bad and self._steps >= self.at:
            if self.fault == "raise_":
                raise RuntimeError("injected fault: the physics blew up")
            if self.fault == "nan_obs":
                obs = np.full_like(obs, np.nan)
            if self.fault == "inf_fitness":
                info = {**info, "fitness": np.float32(np.inf)}
        return obs, reward, terminated, truncated, info


for fault in ("nan_obs", "inf_fitness", "raise_"):
    register(
        id=f"qe_test/Point-{fault}-v0",
        entry_point="tests.faulty_envs:FaultyPointEnv",
        kwargs={"fault": fault, **point_robot(max_steps=50)},
    )


class BoxEnv(gym.Env):
    """An env of any Box observation and action space: each observation a draw from the observation space
    (seeded by the episode's seed), the reward minus the action's squared norm, ``steps`` steps an episode.

    Args:
        obs_shape: The observation space's shape.
        obs_dtype: The observation space's dtype (an integer dtype draws in [0, 255]).
        act_shape: The action space's shape.
        act_dtype: The action space's dtype.
        steps: The steps an episode takes.
    """

    def __init__(
        self,
        obs_shape: tuple[int, ...] = (3,),
        obs_dtype: str = "float32",
        act_shape: tuple[int, ...] = (2,),
        act_dtype: str = "float32",
        steps: int = 20,
    ) -> None:
        integer = np.issubdtype(np.dtype(obs_dtype), np.integer)
        low, high = (0, 255) if integer else (-1.0, 1.0)
        self.observation_space = gym.spaces.Box(low, high, shape=tuple(obs_shape), dtype=obs_dtype)
        self.action_space = gym.spaces.Box(-1, 1, shape=tuple(act_shape), dtype=act_dtype)
        self.steps, self._t = steps, 0

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.observation_space.seed(None if seed is None else seed)
        self._t = 0
        return self.observation_space.sample(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self._t += 1
        reward = -float(np.sum(np.square(action)))
        return self.observation_space.sample(), reward, False, self._t >= self.steps, {}


BOX_ENVS = {
    "Image": {"obs_shape": (8, 8, 3), "obs_dtype": "uint8"},  # an (8, 8, 3) uint8 image
    "Matrix": {"obs_shape": (4, 2)},  # a (4, 2) float observation
    "MatrixAction": {"act_shape": (2, 2)},  # a (2, 2) action
    "IntegerAction": {"act_dtype": "int64"},
    "Bytes": {"obs_shape": (6,), "obs_dtype": "uint8"},  # a 1-D uint8 observation: taken, as float32
}
for name, kwargs in BOX_ENVS.items():
    register(id=f"qe_test/{name}-v0", entry_point="tests.faulty_envs:BoxEnv", kwargs=kwargs)
