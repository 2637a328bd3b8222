"""Parts with the settings the configs give them, for tests that build parts directly."""

from qe.envs import paper_trap, point_robot
from qe.evaluation.tasks import EnvTask

OBS_NORM = {"clip": 5.0, "min_var": 0.01}  # conf/config.yaml's obs_norm

__all__ = ["OBS_NORM", "env_task", "paper_trap", "point_robot"]


def env_task(
    make_env, policy, max_steps, batch_size, obs_record_prob=0.01, extra_keys=(), **kwargs
) -> EnvTask:
    """An EnvTask as the configs make one: a tanh policy unless ``policy`` says otherwise, the run's
    observation statistics' settings."""
    policy = {"activation": "tanh", "output_init_scale": 1.0, **policy}
    return EnvTask(make_env, policy, max_steps, batch_size, obs_record_prob, extra_keys, OBS_NORM, **kwargs)
