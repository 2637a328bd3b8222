"""K point robots: their state (``PointState``) and their world (``PointWorld``: the settings, the episodes'
directions, and one compiled pass a step over the robots, ``dynamics.step_robots``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from types import SimpleNamespace

import numpy as np
import torch
from torch import Tensor

from ..directions import DIRECTIONS as DIRECTION_VECTORS
from .dynamics import DYNAMICS, F32, SATURATION, UNICYCLES, collide, kernel_constants, outside_of, step_robots
from .trap import TrapShape

DIRECTIONS = torch.from_numpy(DIRECTION_VECTORS.copy())  # torch's view of the tasks' 8 directions
_NONE_2, _NO = np.zeros((0, 2), F32), np.zeros(0, np.bool_)  # no actions (report only); a flag not asked for
_NOTHING: dict[str, np.ndarray] = {}  # no results (advance only)


def episode_direction(seed: int) -> int:
    """Direction index (0..7, k·45°) drawn from an episode's seeded RNG, as gymnasium's np_random does.

    Args:
        seed: the episode's seed.

    Returns:
        The direction's index into ``DIRECTIONS``.
    """
    return int(np.random.default_rng(int(seed)).integers(8))


@dataclass
class PointState:
    """K robots: position, the part of the last move walls stopped, heading, speed, last move, steps, the
    episode's direction (a unit vector), and, where the world keeps them, how many steps so far had a
    saturated control (``flat``: the ``SATURATION`` counts; no columns otherwise). CPU tensors, which
    ``PointWorld.advance`` steps in place through their numpy views.

    Args:
        pos: the positions (x, y), (K, 2).
        blocked: the part of each last move the walls stopped, (K, 2).
        heading: the headings in radians, (K,).
        speed: the speeds, (K,).
        moved: the last moves (dx, dy), (K, 2).
        t: the steps taken, an int64 tensor (K,).
        direction: the episodes' directions, (K, 2) unit vectors.
        flat: the ``SATURATION`` counts, (K, counters).
    """

    pos: Tensor
    blocked: Tensor
    heading: Tensor
    speed: Tensor
    moved: Tensor
    t: Tensor
    direction: Tensor
    flat: Tensor

    @classmethod
    def initial(cls, direction: Tensor, counters: int = 0) -> PointState:
        """K robots at rest at the origin, facing +x.

        Args:
            direction: their episodes' directions, a (K, 2) tensor.
            counters: how many ``SATURATION`` counts the world keeps (``PointWorld.counters``).

        Returns:
            The state, every field zero but ``direction``.
        """
        n = direction.shape[0]
        return cls(
            torch.zeros(n, 2), torch.zeros(n, 2), torch.zeros(n), torch.zeros(n), torch.zeros(n, 2),
            torch.zeros(n, dtype=torch.int64), direction.clone(), torch.zeros(n, counters),
        )  # fmt: skip

    def __setattr__(self, name: str, value) -> None:
        super().__setattr__(name, value)
        super().__setattr__("_arrays", None)  # (set by __init__ too) a field replaced: views made again

    @property
    def arrays(self) -> SimpleNamespace:
        """Every field's numpy view (made once, as long as no field is replaced)."""
        if self._arrays is None:
            views = SimpleNamespace(**{f.name: getattr(self, f.name).numpy() for f in fields(self)})
            super().__setattr__("_arrays", views)
        return self._arrays

    def restart(self, rows: np.ndarray, direction: Tensor) -> None:
        """Put the robots ``rows`` back at the start, at rest facing +x, their episodes' ``direction``.

        Args:
            rows: the robots, a bool mask (K,) or indices.
            direction: their episodes' directions, one (2,) row per robot restarted.
        """
        for f in fields(self):
            view = getattr(self.arrays, f.name)
            view[rows] = direction.numpy() if f.name == "direction" else 0


class PointWorld:
    """Batched kinematics of K point robots: drive, collide with walls, observe, score.

    A step is one compiled pass over the robots (``dynamics.step_robots``, numba) on the state's own memory,
    in float32 as the state is, with no fused multiply-add and the C library's tanh, cos, sin and sqrt: the
    same bits for any batch size, and on any CPU with the same C library.

    The defaults are the robot the configs use (``conf/base/point.yaml`` names the same values): the paper's
    reach of 35 m (``max_steps × speed``, the paper's Humanoid's walk) with the soft reversing unicycle.

    Args:
        max_steps: the steps of an episode, at least 1.
        speed: the top speed, in metres a step, above 0 (below ``wall_thickness`` with a trap).
        dynamics: one of ``DYNAMICS`` (``qe.envs.point.dynamics``).
        accel: a unicycle's change of speed: the relaxation rate towards the throttle's speed (``unicycle``:
            0.01 is a 10-step time constant), or the most a step (the clamped and reversing ones); above 0.
        turn_rate: a unicycle's turn, in radians a step at full steer, above 0 (0.05: a quarter turn takes
            32 steps).
        directional: whether each episode draws one of the 8 directions to go in.
        trap: the trap's shape, in units of the reach (``PAPER_TRAP``: the paper's); None: no trap.
        wall_thickness: the walls' thickness, in metres (0.2: above the top speed, so no robot tunnels
            through a wall).
        compliance: the share of a move stopped by a wall that is reported inside it.
        diagnostics: whether the world reports ``distance``, ``outside`` and the ``SATURATION`` shares (they
            cost step time).

    Raises:
        ValueError: a setting that is not allowed.
    """

    def __init__(
        self,
        max_steps: int = 350,
        speed: float = 0.1,
        dynamics: str = "soft_reversing_unicycle",
        accel: float = 0.01,
        turn_rate: float = 0.05,
        directional: bool = False,
        trap: TrapShape | None = None,
        wall_thickness: float = 0.2,
        compliance: float = 0.5,
        diagnostics: bool = False,
    ) -> None:
        if dynamics not in DYNAMICS:
            raise ValueError(f"dynamics={dynamics!r}; choose one of {list(DYNAMICS)}")
        if max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        if not speed > 0 or not accel > 0 or not turn_rate > 0:
            raise ValueError(f"speed, accel and turn_rate must be > 0, got {speed}, {accel}, {turn_rate}")
        if trap is not None and speed >= wall_thickness:
            raise ValueError(f"speed {speed} must be below the wall thickness {wall_thickness}")
        self.max_steps = int(max_steps)
        self.speed = float(speed)
        self.dynamics = dynamics
        self.accel = float(accel)
        self.turn_rate = float(turn_rate)
        self.directional = directional
        self.trap = trap.in_metres(self.reach, wall_thickness) if trap is not None else None
        self.compliance = float(compliance)
        if not isinstance(diagnostics, bool):
            raise ValueError(f"diagnostics must be true or false, got {diagnostics!r}")
        self.diagnostics = diagnostics
        self.counters = len(SATURATION) if diagnostics and dynamics in UNICYCLES else 0
        self.walls = self.trap.boxes() if self.trap is not None else torch.zeros(0, 4)
        self.geometry = {"boxes": self.walls.tolist()} if self.trap is not None else None
        self._walls = np.ascontiguousarray(self.walls.numpy())
        settings = (self.speed, self.accel, self.turn_rate, self.compliance, self.trap)
        self._constants = kernel_constants(dynamics, *settings)  # the kernel's float32 settings
        self._code = DYNAMICS.index(dynamics)
        self._bound = None  # (state views, results, the kernel's arguments for them): made when they change
        self.obs_dim = (5 if dynamics in UNICYCLES else 3) + (2 if directional else 0)
        self.act_dim = 2

    @property
    def reach(self) -> float:
        """The farthest an episode can go: ``max_steps`` steps at top speed."""
        return self.max_steps * self.speed

    def directions(self, seeds: Tensor) -> Tensor:
        """Each episode's direction, drawn from its seed (+x for all if not directional).

        Args:
            seeds: the episodes' seeds, (K,).

        Returns:
            A float32 tensor (K, 2) of unit vectors.
        """
        if not self.directional:
            return DIRECTIONS[0].expand(seeds.shape[0], 2).clone()
        return DIRECTIONS[[episode_direction(s) for s in seeds.tolist()]]

    def advance(self, s: PointState, action: Tensor) -> None:
        """One step of every robot of ``s``, in place (robots past ``max_steps`` stay as they are).

        Args:
            s: the robots' state.
            action: the actions, (K, 2).
        """
        self._run(s, action, None)

    def report(self, s: PointState, out: dict[str, np.ndarray]) -> None:
        """Write what every step reports (``result_keys``) into the arrays ``out``.

        Args:
            s: the robots' state.
            out: {key: array (K, ...)} of the keys asked for, written in place.
        """
        self._run(s, None, out)

    def step(self, s: PointState, action: Tensor, out: dict[str, np.ndarray]) -> None:
        """``advance`` then ``report``, in one pass over the robots.

        Args:
            s: the robots' state.
            action: the actions, (K, 2).
            out: {key: array (K, ...)} of the keys asked for, written in place.
        """
        self._run(s, action, out)

    def results(self, s: PointState) -> dict[str, Tensor]:
        """What every step reports (``result_keys``), as new tensors.

        Args:
            s: the robots' state.

        Returns:
            {key: tensor (K, ...)}.
        """
        n = len(s.t)
        out = {key: np.zeros((n, *shape), dtype) for key, (shape, dtype) in self.result_keys().items()}
        self.report(s, out)
        return {key: torch.from_numpy(value) for key, value in out.items()}

    def result_keys(self, every: bool = False) -> dict[str, tuple[tuple[int, ...], type]]:
        """What every step reports, each key's per-robot shape and dtype: observation, fitness, BC (and
        ``escaped`` with a trap), and with ``diagnostics`` the distance from the start, ``outside`` with a
        trap and a unicycle's ``SATURATION`` shares so far (they cost step time, so are off unless asked).
        ``every``: all the keys any world reports, in ``step_robots``'s order.

        Args:
            every: whether to list every key any world reports rather than this world's.

        Returns:
            {key: (per-robot shape, dtype)}.
        """
        trap, diagnosed = every or self.trap is not None, every or self.diagnostics
        keys = {"observation": ((self.obs_dim,), F32), "fitness": ((), F32), "bc": ((2,), F32)}
        if trap:
            keys["escaped"] = ((), np.bool_)
        if diagnosed:
            keys["distance"] = ((), F32)
            if trap:
                keys["outside"] = ((), np.bool_)
            keys.update({key: ((), F32) for key in SATURATION[: len(SATURATION) if every else self.counters]})
        return keys

    def _run(self, s: PointState, action: Tensor | None, out: dict[str, np.ndarray] | None) -> None:
        views, out = s.arrays, _NOTHING if out is None else out
        if self._bound is None or self._bound[0] is not views or self._bound[1] is not out:
            self._bound = (views, out, self._arguments(views, out))  # the arrays of this state and this out
        act = _NONE_2 if action is None else action.detach().numpy()
        if act.dtype != F32 or not act.flags.c_contiguous:
            act = np.ascontiguousarray(act, F32)
        state, rest = self._bound[2]
        step_robots(*state, act, *rest)

    def _arguments(self, v: SimpleNamespace, out: dict[str, np.ndarray]) -> tuple[tuple, tuple]:
        """``step_robots``'s arguments before the actions and after them; an empty array for each
        result ``out`` does not ask for."""
        state = (v.pos, v.blocked, v.heading, v.speed, v.moved, v.t, v.direction, v.flat)
        results = [
            out.get(key, _NO if dtype is np.bool_ else np.zeros((0, *shape), F32))
            for key, (shape, dtype) in self.result_keys(every=True).items()
        ]
        return state, (self._walls, self._constants, self._code, self.max_steps, self.directional, *results)

    def collide(self, pos: np.ndarray, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Axis by axis: move, and stop at the first face of any wall entered (so robots slide along walls).
        Returns the new positions and the part of the move the walls stopped (zero without contact).

        Args:
            pos: the positions, (K, 2) float32.
            delta: the moves, (K, 2) float32.

        Returns:
            (new positions (K, 2), stopped parts (K, 2)).
        """
        new, blocked = np.empty_like(pos), np.empty_like(pos)
        for r in range(len(pos)):
            new[r] = collide(pos[r, 0], pos[r, 1], delta[r, 0], delta[r, 1], self._walls)
        np.subtract(pos + delta, new, out=blocked)
        return new, blocked

    def outside(self, reported: np.ndarray) -> np.ndarray:
        """Away from the trap: not within the U's outline (walls included, so neither inside it nor
        pinned at one of its walls from within) and farther from the start than the trap's mouth (so a
        robot that never got going is not counted).

        Args:
            reported: the reported positions, (K, 2).

        Returns:
            A bool array (K,).
        """
        return outside_of(self._constants, reported)
