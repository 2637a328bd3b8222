"""Tasks of one's own: a function, any gymnasium env, and a new PyBullet robot.

- ``rosenbrock``: a function task is a callable from (P, D) parameters to fitness (P,) and BC (P, d):
  ``env=function env.fn=docs.examples.tasks:rosenbrock env.dim=10``.
- Any gymnasium id needs no code: ``env=gym env.id=Pendulum-v1`` (fitness the return, BC the first two
  observations: ``env.outcome``); an id registered by a module of one's own is ``env.id=module:name``
  (every process imports the module, which registers the id).
- ``LOW_POWER_ANT``: a new PyBullet robot is a ``RobotSpec`` (its MJCF, motors, torques, feet, fall
  height, trap); this one is the Ant with 60% of its torque, registered as ``examples/LowPowerAnt-v0``
  (``conf/env/low_power_ant.yaml`` makes it an env of the config).
"""

from dataclasses import replace

import gymnasium as gym
from torch import Tensor

from qe.envs.bullet.robots import ANT


def rosenbrock(params: Tensor) -> dict[str, Tensor]:
    """Fitness −Σ (100 (θ_{i+1} − θ_i²)² + (1 − θ_i)²), best 0 at θ = 1; BC the first two coordinates."""
    x = params.double()
    value = (100 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1 - x[:, :-1]) ** 2).sum(dim=1)
    return {"fitness": -value, "bc": params[:, :2].clone()}


LOW_POWER_ANT = replace(ANT, name="low_power_ant", power=tuple(0.6 * p for p in ANT.power))

if "examples/LowPowerAnt-v0" not in gym.registry:
    gym.register("examples/LowPowerAnt-v0", entry_point="qe.envs.bullet.walker:WalkerEnv",
                 kwargs={"robot": LOW_POWER_ANT})  # fmt: skip
