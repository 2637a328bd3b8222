"""gymnasium's MuJoCo Ant and Humanoid (``Ant-v5``, ``Humanoid-v5``) with the paper's task semantics.

``MujocoTask`` wraps the gymnasium env as it ships (its physics, observation, termination and time limit;
any of its ``gymnasium.make`` keyword arguments pass through) and reports what the framework's tasks
report: ``fitness`` = the final x (``directional``: the final (x, y) along the episode's direction, one of
the 8 of ``DIRECTIONS`` drawn from the episode's seed and appended to the observation), ``bc`` = the final
(x, y), and with ``deceptive`` the trap's ``escaped``. (x, y) is gymnasium's ``x_position`` and
``y_position``: the Ant's torso, the Humanoid's centre of mass (Conti et al.'s BC). Actions are clipped
into the action space (a policy's outputs are unbounded).

``deceptive=True`` adds Conti et al.'s U-shaped trap (``CONTI_TRAP``, as in ME-ES's ``humanoid_maze.xml``)
to the model as three static boxes: a front wall of half-extents (0.1, 1.5, 2) at (5.5, 0) and side walls
(1.5, 0.1, 2) at (4, ±1.5), open towards the start. The model is gymnasium's XML with the boxes added,
written once per process into a temporary directory.
"""

from __future__ import annotations

import hashlib
import os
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
WALL_HALF_HEIGHT = 2.0


def trap_xml(robot: str, walls: tuple = CONTI_TRAP) -> str:
    """gymnasium's XML of ``robot`` with ``walls`` added as static boxes; the path of the written file."""
    source = files("gymnasium.envs.mujoco").joinpath("assets", f"{robot}.xml").read_text()
    boxes = "".join(
        f'<geom name="trap_{i}" type="box" pos="{x} {y} {WALL_HALF_HEIGHT}" '
        f'size="{hx} {hy} {WALL_HALF_HEIGHT}" contype="1" conaffinity="1" condim="3" rgba="0.55 0.55 0.6 1"/>'
        for i, (x, y, hx, hy) in enumerate(walls)
    )
    text = source.replace("</worldbody>", boxes + "</worldbody>", 1)
    directory = Path(tempfile.gettempdir()) / f"qe-mujoco-{os.getuid()}"
    directory.mkdir(exist_ok=True)
    path = directory / f"{robot}_trap_{hashlib.sha1(text.encode()).hexdigest()[:12]}.xml"
    if not path.exists():  # written beside, then renamed: processes making it at once see a whole file
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)
    return str(path)


class MujocoTask(gym.Wrapper):
    """A gymnasium MuJoCo robot reporting the framework's ``fitness``, ``bc`` (and ``escaped``,
    ``direction``) in every ``info`` (module docstring)."""

    metadata = {"render_modes": ["rgb_array"]}  # the inner env renders (render_mode passes through)

    def __init__(
        self, robot: str = "ant", directional: bool = False, deceptive: bool = False, **kwargs
    ) -> None:
        if robot not in GYMNASIUM_IDS:
            raise ValueError(f"robot={robot!r} is not allowed; it must be one of {sorted(GYMNASIUM_IDS)}")
        if deceptive:
            kwargs = {"xml_file": trap_xml(robot), **kwargs}
        super().__init__(gym.make(GYMNASIUM_IDS[robot], **kwargs))
        self.robot, self.directional, self.deceptive = robot, directional, deceptive
        space = self.env.observation_space
        if directional:
            low, high = np.append(space.low, [-1.0, -1.0]), np.append(space.high, [1.0, 1.0])
            self.observation_space = gym.spaces.Box(low, high, dtype=space.dtype)
        self.escape_x = CONTI_TRAP[0][0] + CONTI_TRAP[0][2]  # the front wall's far face
        self._direction = DIRECTIONS[0]

    @property
    def geometry(self) -> dict | None:
        """The trap's walls seen from above, for plots: boxes [x_lo, x_hi, y_lo, y_hi] (None without)."""
        if not self.deceptive:
            return None
        return {"boxes": [[x - hx, x + hx, y - hy, y + hy] for x, y, hx, hy in CONTI_TRAP]}

    def _observe(self, obs: np.ndarray) -> np.ndarray:
        return np.concatenate([obs, self._direction]).astype(obs.dtype) if self.directional else obs

    def _info(self, info: dict) -> dict:
        xy = np.array([info["x_position"], info["y_position"]], np.float32)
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
