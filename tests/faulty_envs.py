"""Point robots with injected faults, as gymnasium ids (``tests.faulty_envs:qe_test/...``)."""

import numpy as np
from gymnasium.envs.registration import register

from envs import point_robot
from envs.point import PointGymEnv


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
