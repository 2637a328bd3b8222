"""Tasks: what the ES optimises. Environment tasks roll out MLP policies; function tasks call a function."""

from .base import Task
from .device import DeviceEnvTask
from .env import EnvTask
from .function import FunctionTask, import_callable
from .gym import BatchedGymEnv, make_gym_env, make_torchrl_gym_env

__all__ = [
    "Task",
    "EnvTask",
    "DeviceEnvTask",
    "FunctionTask",
    "import_callable",
    "make_gym_env",
    "make_torchrl_gym_env",
    "BatchedGymEnv",
]
