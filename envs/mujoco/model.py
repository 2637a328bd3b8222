"""The MuJoCo tasks' worlds: Conti et al.'s trap and ME-ES's Ant maze as walls, and gymnasium's model XML
with them added.

``CONTI_TRAP`` (as in ME-ES's ``humanoid_maze.xml``) is three static boxes: a front wall of half-extents
(0.1, 1.5, 2) at (5.5, 0) and side walls (1.5, 0.1, 2) at (4, ±1.5), open towards the start. ``ANT_MAZE``
(as in ME-ES's ``ant_obstaclesbig2.xml``) is arena walls at x = −30, 40 and y = −30, 40, inner walls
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
ESCAPE_X = CONTI_TRAP[0][0] + CONTI_TRAP[0][2]  # the front wall's far face: past it, escaped


def walled_xml(robot: str, walls: tuple, start: tuple | None = None, timestep: float | None = None) -> str:
    """gymnasium's XML of ``robot`` with ``walls`` added as static boxes, its torso starting at ``start``
    (x, y) and the physics' ``timestep`` where given; the path of the written file.

    Args:
        robot: ``ant`` or ``humanoid``, gymnasium's asset of that name.
        walls: the boxes, each (centre x, centre y, half-extent x, half-extent y), ``WALL_HALF_HEIGHT`` tall
            on the floor (``CONTI_TRAP``, ``ANT_MAZE``).
        start: the torso's starting (x, y); None keeps gymnasium's.
        timestep: the physics' timestep in seconds; None keeps gymnasium's.

    Returns:
        The path of the XML file, named by a digest of its text in a per-user temporary directory.

    Raises:
        RuntimeError: gymnasium's XML lacks what is edited (its format has changed).
    """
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
