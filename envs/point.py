"""A point robot in the plane: the robots' task semantics at a fraction of the cost.

A point mass starts at the origin and moves by velocity actions a (projected onto the unit disc, so
the top speed is ``speed`` per step in every direction) for ``max_steps`` steps, sliding along walls.
Fitness is the final x (or, in the directional variant, the final position projected on the episode's
direction); the behaviour characterization (BC) is the final (x, y). The deceptive variant puts a
U-shaped trap, open towards the start, in the way of straight progress: going straight ends at the
trap's front wall, and escaping needs a detour sideways first.

Walls are slightly compliant: a robot pressing into a wall is reported ``compliance`` × (the part of its
last move the wall stopped) inside it. Without this, every robot pinned at a wall reports exactly the
same fitness, the fitness gradient inside the trap vanishes, and Adam's coupled weight decay then
random-walks the policy out of the trap; a physical robot pressed against a wall keeps a graded
fitness (pushing harder gets further), which is what keeps ES trapped in the paper.

``PointWorld`` is the batched torch dynamics; ``PointEnv`` is a TorchRL ``EnvBase`` over a batch of
robots (one per offspring); ``PointGymEnv`` is the same robot as a single gymnasium env.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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


@dataclass(frozen=True)
class Trap:
    """A U of three walls: side walls from x = opening_x to the front wall, at y = ±half_width."""

    opening_x: float = 1.0
    depth: float = 3.0
    half_width: float = 3.5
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


class PointWorld:
    """Batched kinematics of K point robots: move, collide with walls, observe, score."""

    def __init__(
        self,
        max_steps: int = 100,
        speed: float = 0.1,
        directional: bool = False,
        trap: Trap | None = None,
        compliance: float = 0.5,
    ) -> None:
        if max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        if trap is not None and speed >= trap.thickness:
            raise ValueError(f"speed {speed} must be below the wall thickness {trap.thickness}")
        self.max_steps = int(max_steps)
        self.speed = float(speed)
        self.directional = directional
        self.trap = trap
        self.compliance = float(compliance)
        self.walls = trap.boxes() if trap is not None else torch.zeros(0, 4)
        self.obs_dim = 3 + (2 if directional else 0)
        self.act_dim = 2

    def directions(self, seeds: Tensor) -> Tensor:
        if not self.directional:
            return DIRECTIONS[0].expand(seeds.shape[0], 2).clone()
        return DIRECTIONS[[episode_direction(s) for s in seeds.tolist()]]

    def move(self, pos: Tensor, action: Tensor) -> tuple[Tensor, Tensor]:
        """Axis by axis: move, and stop at the face of any wall entered (so robots slide along walls).

        Returns the new positions and the part of the move the walls stopped (zero without contact).
        """
        norm = torch.linalg.vector_norm(action, dim=1, keepdim=True)
        delta = self.speed * action / torch.clamp(norm, min=1.0)
        start = pos
        pos = pos.clone()
        for axis in (0, 1):
            new = pos[:, axis] + delta[:, axis]
            other = pos[:, 1 - axis]
            for lo_x, hi_x, lo_y, hi_y in self.walls.tolist():
                lo, hi = (lo_x, hi_x) if axis == 0 else (lo_y, hi_y)
                o_lo, o_hi = (lo_y, hi_y) if axis == 0 else (lo_x, hi_x)
                inside = (new > lo) & (new < hi) & (other > o_lo) & (other < o_hi)
                new = torch.where(inside & (delta[:, axis] > 0), torch.full_like(new, lo), new)
                new = torch.where(inside & (delta[:, axis] <= 0), torch.full_like(new, hi), new)
            pos[:, axis] = new
        return pos, start + delta - pos

    def reported(self, pos: Tensor, blocked: Tensor) -> Tensor:
        """The position the robot reports: pressed ``compliance`` × ``blocked`` into a wall it pushes."""
        return pos + self.compliance * blocked

    def observe(self, pos: Tensor, t: Tensor, direction: Tensor) -> Tensor:
        parts = [pos, (t.float() / self.max_steps)[:, None]]
        if self.directional:
            parts.append(direction)
        return torch.cat(parts, dim=1)

    def fitness(self, pos: Tensor, direction: Tensor) -> Tensor:
        return (pos * direction).sum(dim=1)

    def escaped(self, pos: Tensor) -> Tensor:
        return pos[:, 0] > self.trap.escape_x


class PointEnv(EnvBase):
    """A TorchRL env of ``num_envs`` point robots stepped together; finished robots stay frozen.

    ``reset`` reads an optional ``episode_seed`` (num_envs,) entry: each robot's episode is a pure
    function of its seed. Every step's output carries ``fitness``, ``bc`` (and ``escaped`` with a trap).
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
        self.observation_spec = obs
        self.action_spec = Bounded(low=-1.0, high=1.0, shape=(n, w.act_dim))
        self.reward_spec = Unbounded(shape=(n, 1))
        flag = Categorical(2, shape=(n, 1), dtype=torch.bool)
        self.done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(), shape=(n,))
        self._seeds = torch.zeros(n, dtype=torch.int64)

    @property
    def walls(self) -> Tensor:
        """The trap's walls as (n, 4) boxes [x_lo, x_hi, y_lo, y_hi] (empty without a trap)."""
        return self.world.walls

    def _state_td(self, reward: Tensor | None = None) -> TensorDict:
        w = self.world
        done = (self._t >= w.max_steps)[:, None]
        pos = w.reported(self._pos, self._blocked)
        out = {
            "observation": w.observe(pos, self._t, self._dir),
            "fitness": w.fitness(pos, self._dir),
            "bc": pos,
            "done": done,
            "terminated": torch.zeros_like(done),
            "truncated": done.clone(),
        }
        if w.trap is not None:
            out["escaped"] = w.escaped(pos)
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
        if not hasattr(self, "_pos") or mask.all():
            self._pos, self._blocked = torch.zeros(n, 2), torch.zeros(n, 2)
            self._t = torch.zeros(n, dtype=torch.int64)
            self._dir = self.world.directions(self._seeds)
        else:
            m = mask[:, None]
            self._pos = torch.where(m, 0.0, self._pos)
            self._blocked = torch.where(m, 0.0, self._blocked)
            self._t = torch.where(mask, 0, self._t)
            self._dir = torch.where(m, self.world.directions(self._seeds), self._dir)
        return self._state_td()

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        w = self.world
        alive = (self._t < w.max_steps)[:, None]
        before = w.fitness(w.reported(self._pos, self._blocked), self._dir)
        moved, blocked = w.move(self._pos, tensordict["action"])
        self._pos = torch.where(alive, moved, self._pos)
        self._blocked = torch.where(alive, blocked, self._blocked)
        self._t = self._t + alive[:, 0].long()
        after = w.fitness(w.reported(self._pos, self._blocked), self._dir)
        return self._state_td(reward=after - before)

    def _set_seed(self, seed: int | None) -> None:
        base = 0 if seed is None else int(seed)
        self._seeds = base + torch.arange(self.batch_size[0], dtype=torch.int64)


class PointGymEnv(gym.Env):
    """One point robot as a gymnasium env; ``info`` carries ``fitness``, ``bc`` (and ``escaped``)."""

    metadata = {"render_modes": []}

    def __init__(self, **world_kwargs) -> None:
        self.world = PointWorld(**world_kwargs)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.world.obs_dim,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (self.world.act_dim,), np.float32)

    @property
    def walls_xy(self) -> np.ndarray | None:
        """The trap's walls as (n, 4) boxes [x_lo, x_hi, y_lo, y_hi] (None without a trap)."""
        return self.world.walls.numpy() if self.world.trap is not None else None

    def _reported(self) -> Tensor:
        return self.world.reported(self._pos, self._blocked)

    def _info(self) -> dict:
        pos = self._reported()
        info = {
            "fitness": np.float32(self.world.fitness(pos, self._dir)[0]),
            "bc": pos[0].numpy().astype(np.float32),
        }
        if self.world.trap is not None:
            info["escaped"] = np.bool_(self.world.escaped(pos)[0])
        return info

    def _obs(self) -> np.ndarray:
        return self.world.observe(self._reported(), self._t, self._dir)[0].numpy().astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        k = int(self.np_random.integers(8)) if self.world.directional else 0
        self._dir = DIRECTIONS[k][None].clone()
        self._pos = torch.zeros(1, 2)
        self._blocked = torch.zeros(1, 2)
        self._t = torch.zeros(1, dtype=torch.int64)
        return self._obs(), self._info()

    def step(self, action):
        before = self.world.fitness(self._reported(), self._dir)[0].item()
        act = torch.as_tensor(np.asarray(action, dtype=np.float32)).reshape(1, -1)
        self._pos, self._blocked = self.world.move(self._pos, act)
        self._t = self._t + 1
        info = self._info()
        truncated = bool(self._t[0] >= self.world.max_steps)
        return self._obs(), float(info["fitness"]) - before, False, truncated, info
