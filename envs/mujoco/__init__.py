"""gymnasium's MuJoCo Ant and Humanoid (``Ant-v5``, ``Humanoid-v5``) with the paper's task semantics (the
``[mujoco]`` extra; nothing here imports ``mujoco`` until an env is made).

One job a module:

- ``qe.envs.mujoco.model``: the tasks' walls (``CONTI_TRAP``, ``ANT_MAZE``) and gymnasium's model XML
  with them added (``walled_xml``);
- ``qe.envs.mujoco.gymnasium_settings``: what gymnasium's env was made with, read from its private attributes
  in that one place (``GymnasiumSettings``), for the versions tested;
- ``qe.envs.mujoco.step``: one world's step, ``InPlaceStep`` (gymnasium's ``step`` computed on buffers made
  once: the same numbers without its per-step Python), and the task's fitness (``outcome``);
- ``qe.envs.mujoco.task``: ``MujocoTask``, the gymnasium env reporting the task's ``fitness``, ``bc`` and
  ``escaped``;
- ``qe.envs.mujoco.batch``: ``MujocoBatch``, K tasks in the training loop's ``BatchedGymEnv`` stepped as one
  (two compiled passes around the K worlds' physics).

This package re-exports their public names, the import path users, the configs' comments and the gymnasium
ids use (``qe.envs.mujoco:MujocoTask``); each is defined in its module alone.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering unless the user chose a backend

from .batch import MujocoBatch  # noqa: E402  (after MUJOCO_GL, as every import below)
from .gymnasium_settings import TESTED_GYMNASIUM, GymnasiumSettings, time_limit  # noqa: E402
from .model import (  # noqa: E402
    ANT_MAZE,
    CONTI_TRAP,
    ESCAPE_X,
    MAZE_GOAL,
    MAZE_START,
    MAZE_STEPS,
    MAZE_TIMESTEP,
    WALL_HALF_HEIGHT,
    walled_xml,
)
from .step import InPlaceStep, centre_of_mass, outcome  # noqa: E402
from .task import GYMNASIUM_IDS, MujocoTask  # noqa: E402

__all__ = [
    "ANT_MAZE",
    "CONTI_TRAP",
    "ESCAPE_X",
    "GYMNASIUM_IDS",
    "MAZE_GOAL",
    "MAZE_START",
    "MAZE_STEPS",
    "MAZE_TIMESTEP",
    "TESTED_GYMNASIUM",
    "WALL_HALF_HEIGHT",
    "GymnasiumSettings",
    "InPlaceStep",
    "MujocoBatch",
    "MujocoTask",
    "centre_of_mass",
    "outcome",
    "time_limit",
    "walled_xml",
]
