"""Tasks: what the ES optimises. Environment tasks roll out MLP policies; function tasks call a function."""

from .base import Evaluation, Task
from .env import EnvTask
from .function import FunctionTask, import_callable
from .gym import make_gym_env

__all__ = ["Evaluation", "Task", "EnvTask", "FunctionTask", "import_callable", "make_gym_env"]
