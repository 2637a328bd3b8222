"""The point robot's U-shaped trap: its shape in units of the reach and its walls in metres (what the walls do
to a move is the compiled step's, ``qe.envs.point.dynamics``).

The trap is open towards the start and stands in the way of straight progress: going straight ends at its
front wall, and escaping needs a detour sideways first. ``PAPER_TRAP`` is the paper's proportions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import torch
from torch import Tensor


@dataclass(frozen=True)
class TrapShape:
    """A U-shaped trap in units of the robot's reach (``max_steps × speed``): the side walls start
    ``opening`` from the start, run ``depth`` to the front wall, and stand ``width`` apart
    (``PAPER_TRAP`` is the paper's proportions).

    Args:
        opening: the distance from the start to where the side walls start, a fraction of the reach above 0.
        depth: the side walls' length, up to the front wall, a fraction of the reach above 0.
        width: the distance between the side walls, a fraction of the reach above 0.

    Raises:
        ValueError: a value that is not a positive finite number.
    """

    opening: float
    depth: float
    width: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"trap {f.name} must be a positive fraction of the reach, got {value!r}")

    def in_metres(self, reach: float, thickness: float) -> Trap:
        """The trap in metres, for a robot of reach ``reach``.

        Args:
            reach: the robot's reach, ``max_steps × speed``, in metres.
            thickness: the walls' thickness, in metres.

        Returns:
            The ``Trap`` of this shape.
        """
        return Trap(self.opening * reach, self.depth * reach, self.width * reach / 2, thickness)


#: The paper's trap (``env=deceptive_point``): the Humanoid trap of Conti et al. 2018 in units of a 35 m
#: reach, side walls from x = 2.5 m to the front wall at 5.5 m, 3 m apart (2.5/35, 3/35, 3/35, to 7 digits).
PAPER_TRAP = TrapShape(opening=0.0714286, depth=0.0857143, width=0.0857143)


@dataclass(frozen=True)
class Trap:
    """A U of three walls, in metres: side walls from x = opening_x to the front wall, at y = ±half_width.

    Args:
        opening_x: the x where the side walls start.
        depth: the side walls' length, up to the front wall's centre line.
        half_width: the side walls' distance from the x axis.
        thickness: the walls' thickness.
    """

    opening_x: float = 2.5
    depth: float = 3.0
    half_width: float = 1.5
    thickness: float = 0.2

    @property
    def front_x(self) -> float:
        """The x of the front wall's centre line."""
        return self.opening_x + self.depth

    @property
    def escape_x(self) -> float:
        """A robot whose final x is past the front wall's far face has escaped."""
        return self.front_x + self.thickness / 2

    def boxes(self) -> Tensor:
        """Walls as (n, 4) boxes [x_lo, x_hi, y_lo, y_hi].

        Returns:
            A float32 tensor (3, 4): the front wall, then the side walls at +y and −y.
        """
        t, w, x0, x1 = self.thickness / 2, self.half_width, self.opening_x, self.front_x
        return torch.tensor(
            [
                [x1 - t, x1 + t, -w - t, w + t],
                [x0, x1, w - t, w + t],
                [x0, x1, -w - t, -w + t],
            ],
            dtype=torch.float32,
        )
