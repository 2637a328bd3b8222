"""Tasks of one's own: a function, any gymnasium env, and a new PyBullet robot.

- ``rosenbrock``: a function task is a callable from (P, D) parameters to fitness (P,) and BC (P, d):
  ``env=function env.fn=docs.examples.tasks:rosenbrock env.dim=10``.
- ``ReportsFitness``: any gymnasium env becomes a task once its ``info`` reports the episode's
  ``fitness`` and ``bc``; this wrapper adds them (the return so far, and the first two observations).
  ``examples/Pendulum-v0`` is gymnasium's Pendulum wrapped so: ``env=gym
  env.id=docs.examples.tasks:examples/Pendulum-v0`` (the module part makes every process import this file,
  which registers the id).
- ``LOW_POWER_ANT``: a new PyBullet robot is a ``RobotSpec`` (its MJCF, motors, torques, feet, fall
  height, trap); this one is the Ant with 60% of its torque, registered as ``examples/LowPowerAnt-v0``
  (``conf/env/low_power_ant.yaml`` makes it an env of the config).
"""

from dataclasses import replace

import gymnasium as gym
import numpy as np
from torch import Tensor

from envs.bullet.robots import ANT


def rosenbrock(params: Tensor) -> dict[str, Tensor]:
    """Fitness −Σ (100 (θ_{i+1} − θ_i²)² + (1 − θ_i)²), best 0 at θ = 1; BC the first two coordinates."""
    x = params.double()
    value = (100 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1 - x[:, :-1]) ** 2).sum(dim=1)
    return {"fitness": -value, "bc": params[:, :2].clone()}


class ReportsFitness(gym.Wrapper):
    """Adds ``fitness`` (the return so far) and ``bc`` (the first two observations) to every ``info``."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.total = 0.0
        return obs, {**info, "fitness": np.float32(0.0), "bc": np.asarray(obs[:2], np.float32)}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.total += float(reward)
        info = {**info, "fitness": np.float32(self.total), "bc": np.asarray(obs[:2], np.float32)}
        return obs, reward, terminated, truncated, info


def wrapped_pendulum(**kwargs) -> gym.Env:
    return ReportsFitness(gym.make("Pendulum-v1", **kwargs))


LOW_POWER_ANT = replace(ANT, name="low_power_ant", power=tuple(0.6 * p for p in ANT.power))

if "examples/Pendulum-v0" not in gym.registry:
    gym.register("examples/Pendulum-v0", entry_point=wrapped_pendulum, max_episode_steps=200)
if "examples/LowPowerAnt-v0" not in gym.registry:
    gym.register("examples/LowPowerAnt-v0", entry_point="envs.bullet.walker:WalkerEnv",
                 kwargs={"robot": LOW_POWER_ANT})  # fmt: skip
