"""Gymnasium environments through TorchRL's ``GymEnv`` wrapper, with episode-end info read out."""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
import torch
from torchrl.data import Categorical, Unbounded
from torchrl.envs import GymEnv
from torchrl.envs.gym_like import default_info_dict_reader

import envs  # noqa: F401  (registers the qe/* gymnasium ids)


def make_gym_env(
    num_envs: int, env_id: str, info_keys: Sequence[str] = ("fitness", "bc"), **kwargs
) -> GymEnv:
    """A TorchRL ``GymEnv`` for ``env_id`` whose step outputs carry the ``info_keys`` entries.

    The gymnasium env must put those keys in ``info`` (at least at the episode's end). One episode at
    a time: ``num_envs`` must be 1.
    """
    if num_envs != 1:
        raise ValueError(
            f"make_gym_env runs one env at a time; set the task's batch_size to 1, not {num_envs}"
        )
    probe = gym.make(env_id, **kwargs)
    _, info = probe.reset(seed=0)
    walls = getattr(probe.unwrapped, "walls_xy", None)
    probe.close()
    missing = [k for k in info_keys if k not in info]
    if missing:
        raise ValueError(f"env {env_id!r} does not report {missing} in its info (it reports {sorted(info)})")
    spec = {}
    for key in info_keys:
        value = np.asarray(info[key])
        if value.dtype == np.bool_:
            spec[key] = Categorical(2, shape=value.shape, dtype=torch.bool)
        else:
            spec[key] = Unbounded(shape=value.shape, dtype=torch.float32)
    env = GymEnv(env_id, **kwargs)
    env.set_info_dict_reader(default_info_dict_reader(list(info_keys), spec=spec))
    env.walls = None if walls is None else torch.as_tensor(walls, dtype=torch.float32)
    return env
