"""The framework's MuJoCo tasks on MuJoCo Warp (the ``[gpu]`` extra: ``mujoco-warp``; nothing here imports
``warp`` or ``mujoco_warp`` until an env is made).

One job a module:

- ``qe.envs.warp.worlds``: ``WarpWorlds``, N worlds of one ``mujoco_warp.Data`` on one device, their arrays as
  torch tensors, and ``warp_solver`` (Humanoid-v5's PGS solver, which MuJoCo Warp lacks, switched to Newton);
- ``qe.envs.warp.env``: ``WarpEnv``, the TorchRL env of K slots (the K worlds) with ``qe.envs.mujoco``'s task
  semantics computed in torch, and ``make_warp_env``, the ``warp_*`` configs' ``make_env``.

This package re-exports their public names (``qe.envs.warp:make_warp_env``); each is defined in its module
alone.
"""

from .env import KEYS, WarpEnv, make_warp_env, resolve, task_of
from .worlds import VIEWS, WarpWorlds, warp_solver

__all__ = ["KEYS", "VIEWS", "WarpEnv", "WarpWorlds", "make_warp_env", "resolve", "task_of", "warp_solver"]
