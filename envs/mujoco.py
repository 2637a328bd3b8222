"""gymnasium's MuJoCo Ant and Humanoid (``Ant-v5``, ``Humanoid-v5``) with the paper's task semantics.

``MujocoTask`` wraps the gymnasium env as it ships (its physics, observation, termination and time limit;
any of its ``gymnasium.make`` keyword arguments pass through) and reports what the framework's tasks
report: ``fitness`` = the final x (``directional``: the final (x, y) along the episode's direction, one of
the 8 of ``DIRECTIONS`` drawn from the episode's seed and appended to the observation; ``maze``: minus the
final distance to the goal), ``bc`` = the final (x, y), and with ``deceptive`` the trap's ``escaped``.
(x, y) is gymnasium's ``x_position`` and ``y_position``: the Ant's torso, the Humanoid's centre of mass
(Conti et al.'s BC). Actions are clipped into the action space (a policy's outputs are unbounded).

``deceptive=True`` adds Conti et al.'s U-shaped trap (``CONTI_TRAP``, as in ME-ES's ``humanoid_maze.xml``)
to the model as three static boxes: a front wall of half-extents (0.1, 1.5, 2) at (5.5, 0) and side walls
(1.5, 0.1, 2) at (4, ±1.5), open towards the start. ``maze=True`` (the Ant) is ME-ES's Ant maze
(``ANT_MAZE``, as in its ``ant_obstaclesbig2.xml``): arena walls at x = −30, 40 and y = −30, 40, inner walls
x = −15 (y ∈ [3, 37]), y = −15 (x ∈ [−16, 10]) and x = 10 (y ∈ [−30, 0]), the torso starting at (−25, −25)
and the goal at (35, −25), behind two walls; a step of 0.025 s (its timestep of 0.005 s, 5 frames),
3,000 steps, never ending early. The robot stays gymnasium's Ant (ME-ES's own model differs in mass and
gear). The model is gymnasium's XML with the walls added (boxes 4 m tall standing on the floor), written
once per process into a temporary directory.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from importlib.resources import files
from pathlib import Path

import gymnasium as gym
import numpy as np

from .directions import DIRECTIONS

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering unless the user chose a backend

GYMNASIUM_IDS = {"ant": "Ant-v5", "humanoid": "Humanoid-v5"}
#: Conti et al.'s trap: (centre x, centre y, half-extent x, half-extent y), half-height 2, on the floor
CONTI_TRAP = ((5.5, 0.0, 0.1, 1.5), (4.0, 1.5, 1.5, 0.1), (4.0, -1.5, 1.5, 0.1))
#: ME-ES's Ant maze, in the same form: the arena's four walls, then the inner three
ANT_MAZE = (
    (5.0, 40.0, 35.0, 0.3),
    (5.0, -30.0, 35.0, 0.3),
    (40.0, 5.0, 0.3, 35.0),
    (-30.0, 5.0, 0.3, 35.0),
    (-15.0, 20.0, 0.3, 17.0),
    (-3.0, -15.0, 13.0, 0.3),
    (10.0, -15.0, 0.3, 15.0),
)
MAZE_START, MAZE_GOAL = (-25.0, -25.0), (35.0, -25.0)
MAZE_TIMESTEP, MAZE_STEPS = 0.005, 3000  # × gymnasium's 5 frames a step: ME-ES's 0.025 s a step
WALL_HALF_HEIGHT = 2.0


def walled_xml(robot: str, walls: tuple, start: tuple | None = None, timestep: float | None = None) -> str:
    """gymnasium's XML of ``robot`` with ``walls`` added as static boxes, its torso starting at ``start``
    (x, y) and the physics' ``timestep`` where given; the path of the written file."""
    source = files("gymnasium.envs.mujoco").joinpath("assets", f"{robot}.xml").read_text()
    boxes = "".join(
        f'<geom name="wall_{i}" type="box" pos="{x} {y} {WALL_HALF_HEIGHT}" '
        f'size="{hx} {hy} {WALL_HALF_HEIGHT}" contype="1" conaffinity="1" condim="3" rgba="0.55 0.55 0.6 1"/>'
        for i, (x, y, hx, hy) in enumerate(walls)
    )
    text = source.replace("</worldbody>", boxes + "</worldbody>", 1)
    if start is not None:
        text = _replace_once(
            text, r'(<body name="torso" pos=")[-0-9.]+ [-0-9.]+', rf"\g<1>{start[0]} {start[1]}"
        )
    if timestep is not None:
        text = _replace_once(text, r'(<option [^>]*timestep=")[0-9.e-]+', rf"\g<1>{timestep}")
    directory = Path(tempfile.gettempdir()) / f"qe-mujoco-{os.getuid()}"
    directory.mkdir(exist_ok=True)
    path = directory / f"{robot}_walls_{hashlib.sha1(text.encode()).hexdigest()[:12]}.xml"
    if not path.exists():  # written beside, then renamed: processes making it at once see a whole file
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)
    return str(path)


def _replace_once(text: str, pattern: str, replacement: str) -> str:
    """``text`` with the one match of ``pattern`` replaced (gymnasium's XML changed if there is not one)."""
    new, count = re.subn(pattern, replacement, text, count=1)
    if count != 1:
        raise RuntimeError(f"gymnasium's model has no {pattern!r} to edit: its XML has changed")
    return new


class MujocoTask(gym.Wrapper):
    """A gymnasium MuJoCo robot reporting the framework's ``fitness``, ``bc`` (and ``escaped``,
    ``direction``) in every ``info`` (module docstring)."""

    metadata = {"render_modes": ["rgb_array"]}  # the inner env renders (render_mode passes through)

    def __init__(
        self,
        robot: str = "ant",
        directional: bool = False,
        deceptive: bool = False,
        maze: bool = False,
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
        self.escape_x = CONTI_TRAP[0][0] + CONTI_TRAP[0][2]  # the front wall's far face
        self._direction = DIRECTIONS[0]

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

    def _info(self, info: dict) -> dict:
        xy = np.array([info["x_position"], info["y_position"]], np.float32)
        if self.maze:
            fitness = -float(np.hypot(*(xy - np.asarray(MAZE_GOAL, np.float32))))
        else:
            fitness = float(xy @ self._direction) if self.directional else float(xy[0])
        out = {**info, "fitness": np.float32(fitness), "bc": xy}
        if self.deceptive:
            out["escaped"] = np.bool_(xy[0] > self.escape_x)
        if self.directional:
            out["direction"] = self._direction.copy()
        return out

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        if self.directional:
            self._direction = DIRECTIONS[int(self.env.unwrapped.np_random.integers(8))]
        return self._observe(obs), self._info(info)

    def step(self, action):
        space = self.env.action_space  # a policy's outputs are unbounded: clipped as the robots' torques are
        obs, reward, terminated, truncated, info = self.env.step(np.clip(action, space.low, space.high))
        return self._observe(obs), reward, terminated, truncated, self._info(info)
