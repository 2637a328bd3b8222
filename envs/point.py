"""A point robot in the plane: the robots' task semantics at a fraction of the cost.

The robot starts at rest at the origin, facing +x, and drives for ``max_steps`` steps. Its reach (the
farthest an episode can go) is ``max_steps × speed``. Fitness is the final x (directional variant: the
final position projected on the episode's direction); the behaviour characterization (BC) is the final
(x, y). The deceptive variant puts a U-shaped trap, open towards the start, in the way of straight
progress: going straight ends at the trap's front wall, and escaping needs a detour sideways first.

Four dynamics (``dynamics``):

- ``unicycle``: heading and speed are state. An action is (throttle, steer), each passed
  through tanh, as a motor's torque limit saturates smoothly: the speed relaxes towards ``speed`` ×
  throttle, forwards or backwards, by ``accel`` × (throttle − speed / ``speed``) a step (10 steps' time
  constant: momentum), and the heading turns by ``turn_rate`` × steer. No action leaves the robot where
  it is under every small change of the policy, as no action does the paper's robots (a robot pushed
  backwards walks or falls backwards). Like those robots, which first learn to walk facing +x and for
  which turning is itself learnt and costs progress, straying sideways must be learnt. The policy sees
  what the robots see in miniature: sin and cos of the angle to a far target on the +x axis minus the
  heading, its last move in its own frame (forward, sideways) and its speed; no absolute position and no
  clock, so it cannot learn "turn when you reach the wall".
- ``clamped_unicycle`` (the earlier studies'): the same robot with hard limits:
  each action clipped to [−1, 1], the speed moved by at most ``accel`` a step within [0, ``speed``] (no
  reverse). A robot at rest whose throttle is at or below zero sees the same observation at every step and
  never moves, under every perturbation small enough: a flat region with no gradient, which the paper's
  robots lack.
- ``reversing_unicycle`` (the configs'): the clamped robot with a speed within [−``speed``, ``speed``]:
  a throttle below zero drives it backwards, so no robot stays at rest under it; its actions are still
  clipped (a throttle and a steering both beyond ±1 on every step give every offspring one path).
- ``velocity``: the earliest robot. The action is a velocity (projected onto the unit disc, top speed
  ``speed``), and the policy sees (x, y, t/T): turning is free and position is known.

Walls are slightly compliant: a robot pressing into a wall is reported ``compliance`` × (the part of its
last move the wall stopped) inside it. Without this, every robot pinned at a wall reports exactly the
same fitness, the fitness gradient inside the trap vanishes, and Adam's coupled weight decay then
random-walks the policy out of the trap; a physical robot pressed against a wall keeps a graded
fitness (pushing harder gets further), which is what keeps ES trapped in the paper.

``PointWorld`` is the batched dynamics (numpy, in place) over a ``PointState``; ``PointEnv`` is a TorchRL
``EnvBase`` over a batch of robots (one per offspring); ``PointGymEnv`` is the same robot as a single
gymnasium env.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torch import Tensor
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

DIRECTIONS = torch.tensor(
    [[math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)] for k in range(8)], dtype=torch.float32
)
DYNAMICS = ("unicycle", "clamped_unicycle", "reversing_unicycle", "velocity")
UNICYCLES = ("unicycle", "clamped_unicycle", "reversing_unicycle")
#: The unicycles' per-episode shares of steps on which a control had (almost) no effect at the margin: the
#: throttle saturated (hard limits: beyond ±1 or pushing the speed past a limit it is at; tanh: past
#: ``FLAT``), the steering saturated (likewise), and the robot at rest (hard limits: at zero speed; tanh:
#: below 1% of the top speed).
SATURATION = ("throttle_saturated", "steer_saturated", "at_rest")
F32 = np.float32  # the state's and the results' dtype
FLAT = 0.99  # |tanh| beyond this: a change of the policy's output moves the action less than 2% as much


@dataclass(frozen=True)
class TrapShape:
    """A U-shaped trap in units of the robot's reach (``max_steps × speed``): the side walls start
    ``opening`` from the start, run ``depth`` to the front wall, and stand ``width`` apart
    (``conf/env/deceptive_point.yaml`` gives the paper's proportions)."""

    opening: float
    depth: float
    width: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"trap {f.name} must be a positive fraction of the reach, got {value!r}")

    def in_metres(self, reach: float, thickness: float) -> Trap:
        return Trap(self.opening * reach, self.depth * reach, self.width * reach / 2, thickness)


@dataclass(frozen=True)
class Trap:
    """A U of three walls, in metres: side walls from x = opening_x to the front wall, at y = ±half_width."""

    opening_x: float = 2.5
    depth: float = 3.0
    half_width: float = 1.5
    thickness: float = 0.2

    @property
    def front_x(self) -> float:
        return self.opening_x + self.depth

    @property
    def escape_x(self) -> float:
        """A robot whose final x is past the front wall's far face has escaped."""
        return self.front_x + self.thickness / 2

    def boxes(self) -> Tensor:
        """Walls as (n, 4) boxes [x_lo, x_hi, y_lo, y_hi]."""
        t, w, x0, x1 = self.thickness / 2, self.half_width, self.opening_x, self.front_x
        return torch.tensor(
            [
                [x1 - t, x1 + t, -w - t, w + t],
                [x0, x1, w - t, w + t],
                [x0, x1, -w - t, -w + t],
            ],
            dtype=torch.float32,
        )


def episode_direction(seed: int) -> int:
    """Direction index (0..7, k·45°) drawn from an episode's seeded RNG, as gymnasium's np_random does."""
    return int(np.random.default_rng(int(seed)).integers(8))


@dataclass
class PointState:
    """K robots: position, the part of the last move walls stopped, heading, speed, last move, steps, the
    episode's direction (a unit vector), and, where the world keeps them, how many steps so far had a
    saturated control (``flat``: the ``SATURATION`` counts; no columns otherwise). CPU tensors, which
    ``PointWorld.advance`` steps in place through their numpy views."""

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
        """Put the robots ``rows`` back at the start, at rest facing +x, their episodes' ``direction``."""
        for f in fields(self):
            view = getattr(self.arrays, f.name)
            view[rows] = direction.numpy() if f.name == "direction" else 0


class PointWorld:
    """Batched kinematics of K point robots: drive, collide with walls, observe, score.

    The math is numpy on the state's own memory (a few dozen ufuncs on K robots a step cost less than
    torch's per-op dispatch), in float32 as the state is, each operation as torch computed it; the
    transcendentals (tanh, cos, sin, norms) stay torch's kernels, so a step gives the bits it always gave.
    """

    def __init__(
        self,
        max_steps: int,
        speed: float,
        dynamics: str,
        accel: float,
        turn_rate: float,
        directional: bool,
        trap: TrapShape | None,
        wall_thickness: float,
        compliance: float,
        diagnostics: bool,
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
        walls = self.walls.numpy()
        # per axis: the walls' faces along it (lo, hi) and across it (lo, hi), as (n_walls, 1) columns
        self._faces = [
            tuple(walls[:, j, None] for j in (2 * a, 2 * a + 1, 2 - 2 * a, 3 - 2 * a)) for a in (0, 1)
        ]
        # per axis: the (lo, hi) of the walls' bounding box: a robot outside it is inside no wall
        self._box = [
            (walls[:, 2 * a].min(initial=np.inf), walls[:, 2 * a + 1].max(initial=-np.inf)) for a in (0, 1)
        ]
        self.obs_dim = (5 if dynamics in UNICYCLES else 3) + (2 if directional else 0)
        self.act_dim = 2

    @property
    def reach(self) -> float:
        """The farthest an episode can go: ``max_steps`` steps at top speed."""
        return self.max_steps * self.speed

    def directions(self, seeds: Tensor) -> Tensor:
        if not self.directional:
            return DIRECTIONS[0].expand(seeds.shape[0], 2).clone()
        return DIRECTIONS[[episode_direction(s) for s in seeds.tolist()]]

    def advance(self, s: PointState, action: Tensor) -> None:
        """One step of every robot of ``s``, in place (robots past ``max_steps`` stay as they are)."""
        v = s.arrays
        act = action.detach().numpy().astype(F32, copy=False)
        alive = v.t < self.max_steps
        every = bool(alive.all())
        robots = True if every else alive  # where to write: everywhere, or where the episode goes on
        rows = True if every else alive[:, None]
        delta = np.empty_like(v.pos)
        if self.dynamics == "velocity":
            norm = torch.linalg.vector_norm(torch.from_numpy(act), dim=1, keepdim=True).numpy()
            np.divide(F32(self.speed) * act, np.maximum(norm, F32(1.0)), out=delta)
        else:
            if self.dynamics == "unicycle":
                a = torch.tanh(torch.from_numpy(act)).numpy()
                speed = v.speed + F32(self.accel) * (a[:, 0] - v.speed / F32(self.speed))
            else:  # clamped (no reverse) or reversing: hard limits
                a = np.minimum(np.maximum(act, F32(-1.0)), F32(1.0))
                free = v.speed + F32(self.accel) * a[:, 0]
                low = -self.speed if self.dynamics == "reversing_unicycle" else 0.0
                speed = np.minimum(np.maximum(free, F32(low)), F32(self.speed))
            heading = v.heading + F32(self.turn_rate) * a[:, 1]
            cos, sin = (f(torch.from_numpy(heading)).numpy() for f in (torch.cos, torch.sin))
            np.multiply(speed, cos, out=delta[:, 0])
            np.multiply(speed, sin, out=delta[:, 1])
            if self.counters:
                if self.dynamics == "unicycle":
                    saturated = np.abs(a) > F32(FLAT)
                    counts = (saturated[:, 0], saturated[:, 1], np.abs(speed) < F32(0.01 * self.speed))
                else:
                    saturated = np.abs(act) >= F32(1.0)
                    counts = (saturated[:, 0] | (free != speed), saturated[:, 1], speed == 0)
                np.add(v.flat, np.stack(counts, axis=1), out=v.flat, where=rows)
            np.copyto(v.heading, heading, where=robots)
            np.copyto(v.speed, speed, where=robots)
        pos, blocked = self.collide(v.pos, delta)
        np.subtract(pos, v.pos, out=v.moved, where=rows)
        np.copyto(v.pos, pos, where=rows)
        np.copyto(v.blocked, blocked, where=rows)
        np.add(v.t, alive, out=v.t)

    def collide(self, pos: np.ndarray, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Axis by axis: move, and stop at the first face of any wall entered (so robots slide along walls).

        Returns the new positions and the part of the move the walls stopped (zero without contact).
        Only the robots whose move ends within the walls' bounding box are tested wall by wall.
        """
        new = pos + delta
        if not len(self.walls):
            return new, np.zeros_like(pos)
        new[:, 1] = pos[:, 1]  # the y move is made after the x move
        for axis, (lo, hi, o_lo, o_hi) in enumerate(self._faces):  # (n_walls, m) tests: reduced over walls
            moved = new[:, 1] + delta[:, 1] if axis else new[:, 0]
            other = new[:, 1 - axis]
            (b_lo, b_hi), (c_lo, c_hi) = self._box[axis], self._box[1 - axis]
            near = np.flatnonzero((moved > b_lo) & (moved < b_hi) & (other > c_lo) & (other < c_hi))
            if axis:
                new[:, 1] = moved
            if not len(near):
                continue
            m, o = moved[near], other[near]
            inside = (m > lo) & (m < hi) & (o > o_lo) & (o < o_hi)
            forward_face = np.where(inside, lo, F32(np.inf)).min(axis=0)
            backward_face = np.where(inside, hi, F32(-np.inf)).max(axis=0)
            face = np.where(delta[near, axis] > 0, forward_face, backward_face)
            new[near, axis] = np.where(inside.any(axis=0), face, m)
        return new, pos + delta - new

    def reported(self, s: PointState) -> np.ndarray:
        """The position the robot reports: pressed ``compliance`` × ``blocked`` into a wall it pushes."""
        return s.arrays.pos + F32(self.compliance) * s.arrays.blocked

    def observation(self, s: PointState, out: np.ndarray | None = None) -> np.ndarray:
        """What the policy sees (written into ``out`` if given): the unicycle's heading, motion and speed,
        or the reported position and time; and the target direction on a directional task."""
        out = np.empty((len(s.t), self.obs_dim), F32) if out is None else out
        if self.dynamics in UNICYCLES:
            cos, sin = (f(s.heading).numpy() for f in (torch.cos, torch.sin))
            v, top = s.arrays, F32(self.speed)
            m0, m1 = v.moved[:, 0], v.moved[:, 1]
            np.negative(sin, out=out[:, 0])
            out[:, 1] = cos
            np.divide(m0 * cos + m1 * sin, top, out=out[:, 2])
            np.divide(m1 * cos - m0 * sin, top, out=out[:, 3])
            np.divide(v.speed, top, out=out[:, 4])
            used = 5
        else:
            out[:, :2] = self.reported(s)
            np.divide(s.arrays.t.astype(F32), F32(self.max_steps), out=out[:, 2])
            used = 3
        if self.directional:
            out[:, used:] = s.arrays.direction
        return out

    def fitness(self, s: PointState, reported: np.ndarray | None = None) -> np.ndarray:
        """The reported position along the episode's direction (``reported``: that position, if known)."""
        r, d = self.reported(s) if reported is None else reported, s.arrays.direction
        return r[:, 0] * d[:, 0] + r[:, 1] * d[:, 1]

    def escaped(self, reported: np.ndarray) -> np.ndarray:
        """Past the front wall's far face."""
        return reported[:, 0] > F32(self.trap.escape_x)

    def outside(self, reported: np.ndarray) -> np.ndarray:
        """Away from the trap: not within the U's outline (walls included, so neither inside it nor
        pinned at one of its walls from within) and farther from the start than the trap's mouth (so a
        robot that never got going is not counted)."""
        trap, t = self.trap, self.trap.thickness / 2
        x, y = reported[:, 0], np.abs(reported[:, 1])
        within = (x >= F32(trap.opening_x)) & (x <= F32(trap.front_x + t)) & (y <= F32(trap.half_width + t))
        return ~within & (distance(reported) > F32(trap.opening_x))

    def result_keys(self) -> dict[str, tuple[tuple[int, ...], type]]:
        """What every step reports, each key's per-robot shape and dtype: observation, fitness, BC (and
        ``escaped`` with a trap), and with ``diagnostics`` the distance from the start, ``outside`` with a
        trap and a unicycle's ``SATURATION`` shares so far (they cost step time, so are off unless asked)."""
        keys = {"observation": ((self.obs_dim,), F32), "fitness": ((), F32), "bc": ((2,), F32)}
        if self.trap is not None:
            keys["escaped"] = ((), np.bool_)
        if self.diagnostics:
            keys["distance"] = ((), F32)
            if self.trap is not None:
                keys["outside"] = ((), np.bool_)
            keys.update({key: ((), F32) for key in SATURATION[: self.counters]})
        return keys

    def report(self, s: PointState, out: dict[str, np.ndarray]) -> None:
        """Write what every step reports (``result_keys``) into the arrays ``out``."""
        bc = out["bc"]
        np.copyto(bc, self.reported(s))
        self.observation(s, out["observation"])
        out["fitness"][:] = self.fitness(s, bc)
        if self.trap is not None:
            out["escaped"][:] = self.escaped(bc)
        if self.diagnostics:
            out["distance"][:] = distance(bc)
            if self.trap is not None:
                out["outside"][:] = self.outside(bc)
            shares = s.arrays.flat / np.maximum(s.arrays.t, 1).astype(F32)[:, None]
            for i, key in enumerate(SATURATION[: self.counters]):
                out[key][:] = shares[:, i]

    def results(self, s: PointState) -> dict[str, Tensor]:
        """What every step reports (``result_keys``), as new tensors."""
        n = len(s.t)
        out = {key: np.zeros((n, *shape), dtype) for key, (shape, dtype) in self.result_keys().items()}
        self.report(s, out)
        return {key: torch.from_numpy(value) for key, value in out.items()}


def distance(position: np.ndarray) -> np.ndarray:
    """The distance from the start (torch's norm kernel, as the state's numbers always had it)."""
    return torch.linalg.vector_norm(torch.from_numpy(position), dim=1).numpy()


class PointEnv(EnvBase):
    """A TorchRL env of ``num_envs`` point robots stepped together; finished robots stay frozen.

    ``reset`` reads an optional ``episode_seed`` (num_envs,) entry: each robot's episode is a pure
    function of its seed. Every step's output carries what ``PointWorld.results`` reports. With
    ``reuse_outputs`` set (the rollout loop sets it while it runs), ``_step`` returns one TensorDict made
    once whose entries are views of the env's own numpy buffers, overwritten by the next step; off (the
    default), every step returns new tensors, as TorchRL callers expect.
    """

    reuse_outputs: bool = False

    def __init__(self, num_envs: int = 1, world: PointWorld | None = None, **world_kwargs) -> None:
        super().__init__(batch_size=torch.Size([num_envs]))
        self.world = world if world is not None else PointWorld(**world_kwargs)
        n, w = num_envs, self.world
        keys = w.result_keys()
        obs = Composite(shape=(n,))
        for key, (shape, dtype) in keys.items():
            flag = dtype is np.bool_
            obs[key] = Categorical(2, shape=(n,), dtype=torch.bool) if flag else Unbounded(shape=(n, *shape))
        self.observation_spec = obs
        smooth = w.dynamics == "unicycle"  # its controls saturate through tanh: any real action is one
        self.action_spec = Unbounded(shape=(n, w.act_dim)) if smooth else Bounded(-1.0, 1.0, (n, w.act_dim))
        self.reward_spec = Unbounded(shape=(n, 1))
        flag = Categorical(2, shape=(n, 1), dtype=torch.bool)
        self.done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(), shape=(n,))
        self._seeds = torch.zeros(n, dtype=torch.int64)
        self._state = PointState.initial(w.directions(self._seeds), w.counters)
        self._results = {key: np.zeros((n, *shape), dtype) for key, (shape, dtype) in keys.items()}
        self._reward = np.zeros((n, 1), F32)
        self._done = np.zeros((n, 1), bool)
        views = {**self._results, "reward": self._reward, "done": self._done, "truncated": self._done}
        views["terminated"] = np.zeros((n, 1), bool)
        self._outputs = TensorDict._new_unsafe(
            {key: torch.from_numpy(value) for key, value in views.items()}, batch_size=self.batch_size
        )

    @property
    def geometry(self) -> dict | None:
        """What the trap's walls look like from above, for plots (``Task.geometry``)."""
        return self.world.geometry

    def _report(self) -> None:
        self.world.report(self._state, self._results)
        np.greater_equal(self._state.arrays.t[:, None], self.world.max_steps, out=self._done)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        """Reset every robot, or those in ``_reset``; ``episode_seed`` seeds each reset episode."""
        n = self.batch_size[0]
        mask = torch.ones(n, dtype=torch.bool)
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict["_reset"].reshape(n)
        if tensordict is not None and "episode_seed" in tensordict.keys():
            seeds = tensordict["episode_seed"].reshape(n).to(torch.int64)
            self._seeds = torch.where(mask, seeds, self._seeds)
        rows = mask.numpy()
        self._state.restart(rows, self.world.directions(self._seeds[mask]))
        self._report()
        return self._outputs.exclude("reward").clone()

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        before = self._results["fitness"].copy()
        self.world.advance(self._state, tensordict["action"])
        self._report()
        np.subtract(self._results["fitness"], before, out=self._reward[:, 0])
        return self._outputs if self.reuse_outputs else self._outputs.clone()

    def _set_seed(self, seed: int | None) -> None:
        base = 0 if seed is None else int(seed)
        self._seeds = base + torch.arange(self.batch_size[0], dtype=torch.int64)


class PointGymEnv(gym.Env):
    """One point robot as a gymnasium env; ``info`` carries what ``PointWorld.results`` reports."""

    metadata = {"render_modes": []}

    def __init__(self, **world_kwargs) -> None:
        self.world = PointWorld(**world_kwargs)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.world.obs_dim,), np.float32)
        bound = np.inf if self.world.dynamics == "unicycle" else 1.0  # the smooth unicycle saturates itself
        self.action_space = gym.spaces.Box(-bound, bound, (self.world.act_dim,), np.float32)

    @property
    def geometry(self) -> dict | None:
        """What the trap's walls look like from above, for plots (``Task.geometry``)."""
        return self.world.geometry

    def _observe(self) -> tuple[np.ndarray, dict]:
        res = {k: v[0].numpy()[()] for k, v in self.world.results(self._state).items()}  # scalars as numpy's
        return res.pop("observation"), res

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        k = int(self.np_random.integers(8)) if self.world.directional else 0
        self._state = PointState.initial(DIRECTIONS[k][None], self.world.counters)
        return self._observe()

    def step(self, action):
        before = float(self.world.fitness(self._state)[0])
        self.world.advance(self._state, torch.as_tensor(np.asarray(action, dtype=np.float32)).reshape(1, -1))
        obs, info = self._observe()
        truncated = bool(self._state.t[0] >= self.world.max_steps)
        return obs, float(info["fitness"]) - before, False, truncated, info
