"""What a gymnasium MuJoCo env was made with, read from gymnasium's private attributes: in this one place.

``InPlaceStep`` and ``MujocoBatch`` compute ``Ant-v5``'s and ``Humanoid-v5``'s ``step`` themselves (the same
physics calls and floating-point operations on buffers made once, without gymnasium's per-step Python), so
they need the settings the env was made with: its reward weights, healthy range, contact ranges and
observation switches. gymnasium keeps these only as private attributes, each ``_`` + the ``gymnasium.make``
keyword argument that sets it (``ctrl_cost_weight`` → ``_ctrl_cost_weight``), with no public way to read
them; likewise its ``TimeLimit`` keeps its limit as ``_max_episode_steps``. Reading them here alone means a
gymnasium that renames or drops one fails here, naming it, and nowhere else.

Tested with the gymnasium versions of ``TESTED_GYMNASIUM``, hence the ``[mujoco]`` extra's bound
``>=1.0,<1.5``: ``tests/envs/test_mujoco.py`` checks that each setting is the keyword argument it is read as,
and that the framework's step equals gymnasium's own step, bit for bit, from the same state and actions; a
gymnasium whose step differs fails those tests.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import gymnasium as gym

#: The gymnasium versions the step computed here was checked against, by those tests (one release a minor).
TESTED_GYMNASIUM = ("1.0.0", "1.1.1", "1.2.3", "1.3.0", "1.4.0")
#: The settings each robot has, by its keyword argument's name (the others are None).
_COMMON = (
    "forward_reward_weight",
    "healthy_reward",
    "ctrl_cost_weight",
    "contact_cost_weight",
    "healthy_z_range",
    "terminate_when_unhealthy",
    "exclude_current_positions_from_observation",
    "include_cfrc_ext_in_observation",
)
_OWN = {
    "ant": ("contact_force_range", "main_body"),
    "humanoid": (
        "contact_cost_range",
        "include_cinert_in_observation",
        "include_cvel_in_observation",
        "include_qfrc_actuator_in_observation",
    ),
}


@dataclass(frozen=True)
class GymnasiumSettings:
    """The settings of a gymnasium ``AntEnv`` or ``HumanoidEnv``, each named as the keyword argument of
    ``gymnasium.make`` that sets it (its documentation is gymnasium's); None where the robot has none.

    Args:
        forward_reward_weight: the forward reward's weight.
        healthy_reward: the reward for each healthy step.
        ctrl_cost_weight: the control cost's weight.
        contact_cost_weight: the contact cost's weight.
        healthy_z_range: the torso heights of a healthy robot, (low, high).
        terminate_when_unhealthy: whether an unhealthy robot ends its episode.
        exclude_current_positions_from_observation: whether the observation leaves out the root's (x, y).
        include_cfrc_ext_in_observation: whether the observation holds the external contact forces.
        contact_force_range: the Ant's contact forces' clip range, (low, high).
        main_body: the Ant's body whose (x, y) the forward reward differences (name or id).
        contact_cost_range: the Humanoid's contact cost's clip range, (low, high).
        include_cinert_in_observation: whether the Humanoid's observation holds the bodies' inertias.
        include_cvel_in_observation: whether it holds the bodies' velocities.
        include_qfrc_actuator_in_observation: whether it holds the actuator forces.
    """

    forward_reward_weight: float
    healthy_reward: float
    ctrl_cost_weight: float
    contact_cost_weight: float
    healthy_z_range: tuple[float, float]
    terminate_when_unhealthy: bool
    exclude_current_positions_from_observation: bool
    include_cfrc_ext_in_observation: bool
    contact_force_range: tuple[float, float] | None = None
    main_body: int | str | None = None
    contact_cost_range: tuple[float, float] | None = None
    include_cinert_in_observation: bool | None = None
    include_cvel_in_observation: bool | None = None
    include_qfrc_actuator_in_observation: bool | None = None

    @classmethod
    def of(cls, env: gym.Env, robot: str) -> GymnasiumSettings:
        """The settings ``env`` was made with, each read as it is (no copy, no conversion).

        Args:
            env: gymnasium's unwrapped ``AntEnv`` or ``HumanoidEnv``.
            robot: ``ant`` or ``humanoid``.

        Returns:
            The settings.

        Raises:
            RuntimeError: the env lacks one (a gymnasium this was not tested with).
        """
        names = _COMMON + _OWN[robot]
        missing = ", ".join("_" + name for name in names if not hasattr(env, "_" + name))
        if missing:
            raise RuntimeError(
                f"gymnasium {gym.__version__}'s {type(env).__name__} has no {missing}: its step is computed "
                f"here as gymnasium {', '.join(TESTED_GYMNASIUM)} compute it; pass gymnasium_step=True or "
                "install a tested gymnasium"
            )
        return cls(**{name: getattr(env, "_" + name) for name in names})

    @classmethod
    def names(cls, robot: str) -> tuple[str, ...]:
        """The settings ``robot`` has.

        Args:
            robot: ``ant`` or ``humanoid``.

        Returns:
            Their names, the keyword arguments that set them.
        """
        return tuple(f.name for f in fields(cls) if f.name in _COMMON + _OWN[robot])


def max_episode_steps(limit: gym.wrappers.TimeLimit) -> int:
    """The ``max_episode_steps`` a ``TimeLimit`` wrapper was made with.

    Args:
        limit: the wrapper.

    Returns:
        Its limit.
    """
    return limit._max_episode_steps


def time_limit(env: gym.Env) -> int | None:
    """The ``max_episode_steps`` of ``env``'s outermost ``TimeLimit`` wrapper (None without one).

    Args:
        env: the env, wrapped or not.

    Returns:
        The limit, or None.
    """
    while isinstance(env, gym.Wrapper):
        if isinstance(env, gym.wrappers.TimeLimit):
            return max_episode_steps(env)
        env = env.env
    return None
