"""gymnasium's MuJoCo Ant and Humanoid (``Ant-v5``, ``Humanoid-v5``) with the paper's task semantics.

``MujocoTask`` wraps the gymnasium env as it ships (its model, reset, observation, reward, termination and
time limit; any of its ``gymnasium.make`` keyword arguments pass through) and reports what the framework's
tasks report: ``fitness`` = the final x (``directional``: the final (x, y) along the episode's direction, one
of the 8 of ``DIRECTIONS`` drawn from the episode's seed and appended to the observation; ``maze``: minus
the final distance to the goal), ``bc`` = the final (x, y), and with ``deceptive`` the trap's ``escaped``.
(x, y) is the Ant's torso (gymnasium's ``x_position``, ``y_position``) and the Humanoid's centre of mass
(Conti et al.'s BC; gymnasium's ``x_position`` is its torso). Actions are clipped into the action space (a
policy's outputs are unbounded). A step is ``InPlaceStep``'s (``gymnasium_step=True``: gymnasium's own).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from ..directions import DIRECTIONS
from .batch import MujocoBatch
from .gymnasium_settings import max_episode_steps, time_limit
from .model import (
    ANT_MAZE,
    CONTI_TRAP,
    ESCAPE_X,
    MAZE_GOAL,
    MAZE_START,
    MAZE_STEPS,
    MAZE_TIMESTEP,
    walled_xml,
)
from .step import DIRECTIONAL, MAZE, PLAIN, InPlaceStep, outcome

GYMNASIUM_IDS = {"ant": "Ant-v5", "humanoid": "Humanoid-v5"}


class MujocoTask(gym.Wrapper):
    """A gymnasium MuJoCo robot reporting the framework's ``fitness``, ``bc`` (and ``escaped``,
    ``direction``) in every ``info`` (module docstring).

    Args:
        robot: ``ant`` or ``humanoid``.
        directional: whether each episode draws one of the 8 directions, appended to the observation.
        deceptive: whether to add Conti et al.'s trap (``CONTI_TRAP``) and report ``escaped``.
        maze: whether the task is ME-ES's Ant maze (the Ant alone, neither deceptive nor directional).
        gymnasium_step: whether to call gymnasium's ``step`` instead of ``InPlaceStep`` (so does
            ``render_mode="human"``).
        **kwargs (Any): ``gymnasium.make``'s keyword arguments for the robot (they override the maze's).

    Raises:
        ValueError: another robot, or a maze for another task.
    """

    metadata = {"render_modes": ["rgb_array"]}  # the inner env renders (render_mode passes through)

    def __init__(
        self,
        robot: str = "ant",
        directional: bool = False,
        deceptive: bool = False,
        maze: bool = False,
        gymnasium_step: bool = False,
        **kwargs,
    ) -> None:
        if robot not in GYMNASIUM_IDS:
            raise ValueError(f"robot={robot!r} is not allowed; it must be one of {sorted(GYMNASIUM_IDS)}")
        if maze and (robot != "ant" or deceptive or directional):
            raise ValueError("maze=True is the Ant's maze alone: robot='ant', not deceptive nor directional")
        if deceptive:
            kwargs = {"xml_file": walled_xml(robot, CONTI_TRAP), **kwargs}
        if maze:
            xml = walled_xml(robot, ANT_MAZE, start=MAZE_START, timestep=MAZE_TIMESTEP)
            never_early = {"max_episode_steps": MAZE_STEPS, "terminate_when_unhealthy": False}
            kwargs = {"xml_file": xml, **never_early, **kwargs}
        super().__init__(gym.make(GYMNASIUM_IDS[robot], **kwargs))
        self.robot, self.directional, self.deceptive, self.maze = robot, directional, deceptive, maze
        space = self.env.observation_space
        if directional:
            low, high = np.append(space.low, [-1.0, -1.0]), np.append(space.high, [1.0, 1.0])
            self.observation_space = gym.spaces.Box(low, high, dtype=space.dtype)
        self._direction = DIRECTIONS[0]
        inner = self.env.unwrapped
        self._physics = InPlaceStep(inner, robot, extra=2 if directional else 0)
        self._gymnasium_step = gymnasium_step or inner.render_mode == "human"  # gymnasium's step draws
        self._limit, self._steps = time_limit(self.env), 0

    @property
    def physics(self) -> InPlaceStep:
        """The world's in-place step (its buffers and settings: ``MujocoBatch`` steps the same world)."""
        return self._physics

    @property
    def direction(self) -> np.ndarray:
        """The episode's direction, (2,) float32 (+x unless directional)."""
        return self._direction

    @property
    def geometry(self) -> dict | None:
        """The walls seen from above, for plots: boxes [x_lo, x_hi, y_lo, y_hi] (None without), and the
        maze's start and goal."""
        if not (self.deceptive or self.maze):
            return None
        walls = ANT_MAZE if self.maze else CONTI_TRAP
        boxes = {"boxes": [[x - hx, x + hx, y - hy, y + hy] for x, y, hx, hy in walls]}
        return {**boxes, "start": list(MAZE_START), "goal": list(MAZE_GOAL)} if self.maze else boxes

    def _observe(self, obs: np.ndarray) -> np.ndarray:
        return np.concatenate([obs, self._direction]).astype(obs.dtype) if self.directional else obs

    @classmethod
    def batched(cls, envs: list[gym.Env], info_keys) -> MujocoBatch | None:  # noqa: ANN001
        """``envs`` stepped as one (``MujocoBatch``), or None where they cannot be: each must be a
        ``MujocoTask`` stepped in place behind gymnasium's ``TimeLimit``, ``OrderEnforcing`` or
        ``PassiveEnvChecker`` alone, all the same task, asked only for ``MujocoBatch.KEYS``.

        Args:
            envs: the K envs, as ``BatchedGymEnv`` made them.
            info_keys (Sequence[str]): the keys each step's ``info`` gives the run.

        Returns:
            The ``MujocoBatch``, or None.
        """
        passive = (gym.wrappers.TimeLimit, gym.wrappers.OrderEnforcing, gym.wrappers.PassiveEnvChecker)
        tasks, limits = [], []
        for env in envs:
            while isinstance(env, passive):
                if isinstance(env, gym.wrappers.TimeLimit):
                    limits.append(max_episode_steps(env))
                env = env.env
            if not isinstance(env, cls) or env._gymnasium_step:
                return None
            tasks.append(env)
            limits.append(env._limit)
        same = {(t.robot, t.kind, t.deceptive, t.observation_space.shape) for t in tasks}
        if len(same) != 1 or not set(info_keys) <= MujocoBatch.KEYS:
            return None
        return MujocoBatch(tasks, limits)

    @property
    def kind(self) -> int:
        """What the fitness is: ``PLAIN``, ``DIRECTIONAL`` or ``MAZE`` (``outcome``)."""
        return MAZE if self.maze else DIRECTIONAL if self.directional else PLAIN

    def _info(self, info: dict) -> dict:
        xy = self._physics.robot_xy()
        fitness, escaped = outcome(xy[0], xy[1], self._direction[0], self._direction[1], self.kind, ESCAPE_X)
        out = {**info, "fitness": np.float32(fitness), "bc": xy}
        if self.deceptive:
            out["escaped"] = np.bool_(escaped)
        if self.directional:
            out["direction"] = self._direction.copy()
        return out

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """gymnasium's reset, then the episode's direction drawn from the env's RNG if directional.

        Args:
            seed: seeds gymnasium's env.
            options: passed to gymnasium's ``reset``.

        Returns:
            (tuple[np.ndarray, dict]): (obs, info), ``info`` with ``fitness`` and ``bc``.
        """
        obs, info = self.env.reset(seed=seed, options=options)
        if self.directional:
            self._direction = DIRECTIONS[int(self.env.unwrapped.np_random.integers(8))]
            self._physics.obs[-2:] = self._direction
        self._steps = 0
        return self._observe(obs), self._info(info)

    def step(self, action):
        # a policy's outputs are unbounded: clipped into the action space, as the robots' torques are
        """One step with ``action`` clipped into the action space, by ``InPlaceStep`` (or gymnasium's
        ``step``).

        Args:
            action (np.ndarray): the policy's action.

        Returns:
            (tuple[np.ndarray, float, bool, bool, dict]): (obs, reward, terminated, truncated, info);
                gymnasium's reward and termination, truncated at the time limit; ``info`` holds gymnasium's
                positions, velocities and reward terms with ``fitness`` and ``bc``.
        """
        if self._gymnasium_step:
            space = self.env.action_space
            obs, reward, terminated, truncated, info = self.env.step(np.clip(action, space.low, space.high))
            return self._observe(obs), reward, terminated, truncated, self._info(info)
        reward, terminated, x_velocity, y_velocity, terms = self._physics(action)
        self._steps += 1
        truncated = self._limit is not None and self._steps >= self._limit
        qpos = self._physics.qpos
        info = {
            "x_position": qpos[0],
            "y_position": qpos[1],
            "x_velocity": x_velocity,
            "y_velocity": y_velocity,
            **terms,
        }
        return self._physics.obs.copy(), reward, terminated, truncated, self._info(info)
