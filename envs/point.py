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

``PointWorld`` is the batched torch dynamics over a ``PointState``; ``PointEnv`` is a TorchRL ``EnvBase``
over a batch of robots (one per offspring); ``PointGymEnv`` is the same robot as a single gymnasium env.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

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
    saturated control (``flat``: the ``SATURATION`` counts; no columns otherwise)."""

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
        zero = torch.zeros(n)
        return cls(
            torch.zeros(n, 2), torch.zeros(n, 2), zero, zero, torch.zeros(n, 2), zero.long(), direction,
            torch.zeros(n, counters),
        )  # fmt: skip

    def where(self, mask: Tensor, other: PointState) -> PointState:
        """``other`` where ``mask`` (K,), this state elsewhere."""
        pick = {}
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            pick[f.name] = torch.where(mask.reshape(-1, *[1] * (a.dim() - 1)), b, a)
        return PointState(**pick)


class PointWorld:
    """Batched kinematics of K point robots: drive, collide with walls, observe, score."""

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

    def step(self, s: PointState, action: Tensor) -> PointState:
        """One step of every robot (robots past ``max_steps`` stay as they are)."""
        flat = s.flat
        if self.dynamics == "unicycle":
            a = torch.tanh(action)
            speed = s.speed + self.accel * (a[:, 0] - s.speed / self.speed)
            heading = s.heading + self.turn_rate * a[:, 1]
            delta = speed[:, None] * torch.stack([torch.cos(heading), torch.sin(heading)], dim=1)
            if self.counters:
                saturated = a.abs() > FLAT
                at_rest = speed.abs() < 0.01 * self.speed
                flat = flat + torch.stack([saturated[:, 0], saturated[:, 1], at_rest], dim=1)
        elif self.dynamics in UNICYCLES:  # clamped (no reverse) or reversing: hard limits
            a = action.clamp(-1.0, 1.0)
            free = s.speed + self.accel * a[:, 0]
            speed = free.clamp(-self.speed if self.dynamics == "reversing_unicycle" else 0.0, self.speed)
            heading = s.heading + self.turn_rate * a[:, 1]
            delta = speed[:, None] * torch.stack([torch.cos(heading), torch.sin(heading)], dim=1)
            if self.counters:
                saturated = action.abs() >= 1.0
                throttle = saturated[:, 0] | (free != speed)
                flat = flat + torch.stack([throttle, saturated[:, 1], speed == 0], dim=1)
        else:
            speed, heading = s.speed, s.heading
            norm = torch.linalg.vector_norm(action, dim=1, keepdim=True)
            delta = self.speed * action / torch.clamp(norm, min=1.0)
        pos, blocked = self.collide(s.pos, delta)
        new = PointState(pos, blocked, heading, speed, pos - s.pos, s.t + 1, s.direction, flat)
        return s.where(s.t < self.max_steps, new)

    def collide(self, pos: Tensor, delta: Tensor) -> tuple[Tensor, Tensor]:
        """Axis by axis: move, and stop at the first face of any wall entered (so robots slide along walls).

        Returns the new positions and the part of the move the walls stopped (zero without contact).
        """
        if not len(self.walls):
            return pos + delta, torch.zeros_like(pos)
        new = pos.clone()
        for axis in (0, 1):
            lo, hi = self.walls[:, 2 * axis], self.walls[:, 2 * axis + 1]
            o_lo, o_hi = self.walls[:, 2 - 2 * axis], self.walls[:, 3 - 2 * axis]
            moved, other = new[:, axis, None] + delta[:, axis, None], new[:, 1 - axis, None]
            inside = (moved > lo) & (moved < hi) & (other > o_lo) & (other < o_hi)
            forward_face = torch.where(inside, lo, math.inf).amin(dim=1)
            backward_face = torch.where(inside, hi, -math.inf).amax(dim=1)
            face = torch.where(delta[:, axis] > 0, forward_face, backward_face)
            new[:, axis] = torch.where(inside.any(dim=1), face, moved[:, 0])
        return new, pos + delta - new

    def reported(self, s: PointState) -> Tensor:
        """The position the robot reports: pressed ``compliance`` × ``blocked`` into a wall it pushes."""
        return s.pos + self.compliance * s.blocked

    def observation(self, s: PointState) -> Tensor:
        """What the policy sees: the unicycle's heading, motion and speed, or the reported position and time;
        and the target direction on a directional task."""
        if self.dynamics in UNICYCLES:
            cos, sin = torch.cos(s.heading), torch.sin(s.heading)
            forward = (s.moved[:, 0] * cos + s.moved[:, 1] * sin) / self.speed
            sideways = (s.moved[:, 1] * cos - s.moved[:, 0] * sin) / self.speed
            parts = [torch.stack([-sin, cos, forward, sideways, s.speed / self.speed], dim=1)]
        else:
            parts = [self.reported(s), (s.t.float() / self.max_steps)[:, None]]
        if self.directional:
            parts.append(s.direction)
        return torch.cat(parts, dim=1)

    def fitness(self, s: PointState) -> Tensor:
        return (self.reported(s) * s.direction).sum(dim=1)

    def escaped(self, s: PointState) -> Tensor:
        return self.reported(s)[:, 0] > self.trap.escape_x

    def outside(self, s: PointState) -> Tensor:
        """Away from the trap: not within the U's outline (walls included, so neither inside it nor
        pinned at one of its walls from within) and farther from the start than the trap's mouth (so a
        robot that never got going is not counted)."""
        pos, trap = self.reported(s), self.trap
        t = trap.thickness / 2
        x, y = pos[:, 0], pos[:, 1].abs()
        within = (x >= trap.opening_x) & (x <= trap.front_x + t) & (y <= trap.half_width + t)
        return ~within & (torch.linalg.vector_norm(pos, dim=1) > trap.opening_x)

    def diagnostic_keys(self) -> tuple[str, ...]:
        """What ``results`` adds with ``diagnostics``: the distance from the start, ``outside`` with a
        trap, and a unicycle's ``SATURATION`` shares so far."""
        if not self.diagnostics:
            return ()
        return ("distance", *(("outside",) if self.trap is not None else ()), *SATURATION[: self.counters])

    def results(self, s: PointState) -> dict[str, Tensor]:
        """What every step reports: observation, fitness, BC (and ``escaped`` with a trap), and with
        ``diagnostics`` the ``diagnostic_keys``, which cost the step time and so are off unless asked."""
        bc = self.reported(s)
        out = {"observation": self.observation(s), "fitness": self.fitness(s), "bc": bc}
        if self.trap is not None:
            out["escaped"] = self.escaped(s)
        if self.diagnostics:
            out["distance"] = torch.linalg.vector_norm(bc, dim=1)
            if self.trap is not None:
                out["outside"] = self.outside(s)
            shares = s.flat / s.t.clamp(min=1)[:, None]
            out.update({key: shares[:, i] for i, key in enumerate(SATURATION[: self.counters])})
        return out


class PointEnv(EnvBase):
    """A TorchRL env of ``num_envs`` point robots stepped together; finished robots stay frozen.

    ``reset`` reads an optional ``episode_seed`` (num_envs,) entry: each robot's episode is a pure
    function of its seed. Every step's output carries what ``PointWorld.results`` reports.
    """

    def __init__(self, num_envs: int = 1, world: PointWorld | None = None, **world_kwargs) -> None:
        super().__init__(batch_size=torch.Size([num_envs]))
        self.world = world if world is not None else PointWorld(**world_kwargs)
        n, w = num_envs, self.world
        obs = Composite(
            observation=Unbounded(shape=(n, w.obs_dim)),
            fitness=Unbounded(shape=(n,)),
            bc=Unbounded(shape=(n, 2)),
            shape=(n,),
        )
        if w.trap is not None:
            obs["escaped"] = Categorical(2, shape=(n,), dtype=torch.bool)
        for key in w.diagnostic_keys():
            obs[key] = (
                Categorical(2, shape=(n,), dtype=torch.bool) if key == "outside" else Unbounded(shape=(n,))
            )
        self.observation_spec = obs
        smooth = w.dynamics == "unicycle"  # its controls saturate through tanh: any real action is one
        self.action_spec = Unbounded(shape=(n, w.act_dim)) if smooth else Bounded(-1.0, 1.0, (n, w.act_dim))
        self.reward_spec = Unbounded(shape=(n, 1))
        flag = Categorical(2, shape=(n, 1), dtype=torch.bool)
        self.done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(), shape=(n,))
        self._seeds = torch.zeros(n, dtype=torch.int64)
        self._state: PointState | None = None

    @property
    def geometry(self) -> dict | None:
        """What the trap's walls look like from above, for plots (``Task.geometry``)."""
        return self.world.geometry

    def _state_td(self, reward: Tensor | None = None) -> TensorDict:
        done = (self._state.t >= self.world.max_steps)[:, None]
        out = self.world.results(self._state)
        out.update(done=done, terminated=torch.zeros_like(done), truncated=done.clone())
        if reward is not None:
            out["reward"] = reward[:, None]
        return TensorDict(out, batch_size=self.batch_size)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        """Reset every robot, or those in ``_reset``; ``episode_seed`` seeds each reset episode."""
        n = self.batch_size[0]
        mask = torch.ones(n, dtype=torch.bool)
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict["_reset"].reshape(n)
        if tensordict is not None and "episode_seed" in tensordict.keys():
            seeds = tensordict["episode_seed"].reshape(n).to(torch.int64)
            self._seeds = torch.where(mask, seeds, self._seeds)
        fresh = PointState.initial(self.world.directions(self._seeds), self.world.counters)
        self._state = fresh if self._state is None or mask.all() else self._state.where(mask, fresh)
        return self._state_td()

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        before = self.world.fitness(self._state)
        self._state = self.world.step(self._state, tensordict["action"])
        return self._state_td(reward=self.world.fitness(self._state) - before)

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
        obs = res.pop("observation").astype(np.float32)
        return obs, {k: v.astype(np.float32) if v.dtype.kind == "f" else v for k, v in res.items()}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        k = int(self.np_random.integers(8)) if self.world.directional else 0
        self._state = PointState.initial(DIRECTIONS[k][None].clone(), self.world.counters)
        return self._observe()

    def step(self, action):
        before = float(self.world.fitness(self._state)[0])
        act = torch.as_tensor(np.asarray(action, dtype=np.float32)).reshape(1, -1)
        self._state = self.world.step(self._state, act)
        obs, info = self._observe()
        truncated = bool(self._state.t[0] >= self.world.max_steps)
        return obs, float(info["fitness"]) - before, False, truncated, info
