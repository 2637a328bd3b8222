"""The framework's MuJoCo tasks on MuJoCo Warp: ``WarpEnv``, a TorchRL env of K slots that are K worlds of
one ``mujoco_warp.Data`` (``WarpWorlds``), stepped together; ``make_warp_env`` makes it from a config.

The task is ``qe.envs.mujoco.MujocoTask``'s (the same gymnasium id and keyword arguments): its model (walls
included), reset (gymnasium's, drawn on the CPU by one ``MujocoTask`` from each slot's episode seed, with
the episode's direction, then written into the slot's world), observation, reward, healthy z range and
termination, time limit, ``fitness``, ``bc`` (the Ant's final torso (x, y), the Humanoid's final centre of
mass) and ``escaped``. Each step computes them in torch from warp's arrays, on warp's device, for every
world at once; the slots whose episode ended wait, their worlds held in their final state and their outputs
unchanged, until the slot is reset.

Two ways to step it: TorchRL's ``step`` (what ``EnvTask``'s CPU policies use: the actions are copied to the
device and the outputs to the host once a step, K rows each), and ``start`` / ``advance`` on the device
alone (``DeviceEnvTask``'s policies, run on the same device: ``device_outputs`` holds the outputs there,
and nothing is copied per step).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

import qe.envs  # noqa: F401  (registers the qe/* gymnasium ids)
from qe.envs.mujoco import ESCAPE_X, MAZE_GOAL, GymnasiumSettings, MujocoTask
from qe.envs.mujoco.gymnasium_settings import max_episode_steps, time_limit
from qe.envs.mujoco.step import DIRECTIONAL, MAZE
from qe.evaluation.records import SlotError

from .worlds import WarpWorlds, warp_solver

#: the per-episode keys a ``WarpEnv`` reports (``MujocoBatch.KEYS``)
KEYS = frozenset({"fitness", "bc", "escaped", "direction"})


def task_of(env: gym.Env) -> tuple:
    """The ``MujocoTask`` inside ``env`` and the tightest time limit around or inside it.

    Args:
        env: what ``gymnasium.make`` returned for one of ``qe.envs.MUJOCO_IDS``.

    Returns:
        (tuple[MujocoTask, int]): The task and its time limit (0: none).

    Raises:
        ValueError: ``env`` holds no ``MujocoTask``.
    """
    limits, layer = [], env
    while not isinstance(layer, MujocoTask):
        if isinstance(layer, gym.wrappers.TimeLimit):
            limits.append(max_episode_steps(layer))
        if not isinstance(layer, gym.Wrapper):
            raise ValueError(f"{env} is not a qe.envs.mujoco.MujocoTask: MuJoCo Warp runs only those tasks")
        layer = layer.env
    inner = time_limit(layer.env)
    limits += [] if inner is None else [inner]
    return layer, min(limits, default=0)


class WarpEnv(EnvBase):
    """K slots of one MuJoCo task, the K worlds of one ``mujoco_warp.Data`` (module docstring), with the
    interface of the framework's ``BatchedGymEnv``: ``_reset`` resets the slots of ``_reset`` (all where
    absent) with their ``episode_seed``; ``step`` steps the running slots and leaves the ended ones as they
    ended; with ``reuse_outputs`` set, ``_step`` returns one TensorDict made once, its entries overwritten
    by every step.

    Args:
        num_envs: the slots K, the worlds.
        env_id: the gymnasium id, one of ``qe.envs.MUJOCO_IDS``.
        info_keys: the per-episode keys reported, among ``KEYS`` (``fitness`` and ``bc`` at least).
        device: the warp device the worlds run on (``cpu``, ``cuda:0``; ``cuda:local_rank`` is
            ``cuda:<LOCAL_RANK>``, one GPU per torchrun rank).
        nconmax: the contacts allocated per world.
        njmax: the constraint rows allocated per world.
        **gym_kwargs: ``gymnasium.make``'s keyword arguments for the task (``MujocoTask``'s).

    Raises:
        ValueError: a slot count below 1, a key not among ``KEYS``, or an id that is not a MuJoCo task.
    """

    reuse_outputs: bool = False

    def __init__(
        self,
        num_envs: int,
        env_id: str,
        info_keys: Sequence[str],
        device: str = "cpu",
        nconmax: int = 64,
        njmax: int = 256,
        **gym_kwargs: Any,
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs={num_envs} is not allowed; it must be at least 1")
        if not {"fitness", "bc"} <= set(info_keys) <= KEYS:
            allowed = f"fitness, bc and any of {sorted(KEYS)}"
            raise ValueError(f"info_keys={list(info_keys)} is not allowed: {allowed}")
        super().__init__(batch_size=torch.Size([num_envs]))
        self.gym_env = gym.make(env_id, **{**gym_kwargs, "disable_env_checker": True})
        self.task, self.limit = task_of(self.gym_env)
        task, physics, n = self.task, self.task.physics, num_envs
        self.solver_changed = warp_solver(physics.model)  # Humanoid-v5's PGS: Newton (module warp_solver)
        self.task.reset(seed=0)
        self.worlds = WarpWorlds(physics.model, physics.data, n, physics.frame_skip, resolve(device),
                                 nconmax, njmax)  # fmt: skip
        self.info_keys, self.geometry = tuple(info_keys), task.geometry
        self._read_settings(physics, task)
        self._make_specs(n, task)
        self._make_outputs(n)

    # ---- settings and specs, once ------------------------------------------------------------------------

    def _read_settings(self, physics, task) -> None:  # noqa: ANN001
        dev = self.worlds.torch_device
        self.humanoid, self.kind, self.directional = physics.humanoid, task.kind, task.directional
        self.dt, self.weights = physics.dt, physics.weights
        self.healthy_z, self.terminate = physics.healthy_z, physics.terminate_when_unhealthy
        self.low = torch.as_tensor(physics.low, dtype=torch.float32, device=dev)
        self.high = torch.as_tensor(physics.high, dtype=torch.float32, device=dev)
        self.masses = torch.as_tensor(physics.model.body_mass, dtype=torch.float64, device=dev)
        self.body = None if self.humanoid else physics.body
        self.force_range = None if self.humanoid else physics.contact_force_range
        self.cost_range = physics.contact_cost_range if self.humanoid else None
        self.settings = GymnasiumSettings.of(task.unwrapped, "humanoid" if self.humanoid else "ant")
        self.escape_x, self.goal = np.float32(ESCAPE_X), MAZE_GOAL

    def _make_specs(self, n: int, task) -> None:  # noqa: ANN001
        obs_dim, act = task.observation_space.shape[0], task.action_space
        spec = Composite(observation=Unbounded(shape=(n, obs_dim)), shape=(n,))
        for key in self.info_keys:
            if key == "escaped":
                spec[key] = Categorical(2, shape=(n,), dtype=torch.bool)
            else:
                spec[key] = Unbounded(shape=(n,) if key == "fitness" else (n, 2), dtype=torch.float32)
        self.observation_spec = spec
        low, high = (torch.as_tensor(bound).expand(n, *act.shape) for bound in (act.low, act.high))
        self.action_spec = Bounded(low=low, high=high)
        self.reward_spec = Unbounded(shape=(n, 1))
        flag = Categorical(2, shape=(n, 1), dtype=torch.bool)
        self.done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(), shape=(n,))
        self.obs_dim = obs_dim

    def _make_outputs(self, n: int) -> None:
        dev = self.worlds.torch_device
        self.steps = torch.zeros(n, dtype=torch.int64, device=dev)
        self.before = torch.zeros(n, 2, dtype=torch.float64, device=dev)  # the (x, y) before the step
        self.directions = torch.zeros(n, 2, dtype=torch.float32, device=dev)
        self.running = torch.zeros(n, dtype=torch.bool, device=dev)
        #: the outputs, on the host (what the policies read): views of them are the reused TensorDict
        self.out = {
            "observation": torch.zeros(n, self.obs_dim),
            "reward": torch.zeros(n, 1),
            "done": torch.ones(n, 1, dtype=torch.bool),
            "terminated": torch.zeros(n, 1, dtype=torch.bool),
            "truncated": torch.ones(n, 1, dtype=torch.bool),  # idle until reset
            "fitness": torch.zeros(n),
            "bc": torch.zeros(n, 2),
            "escaped": torch.zeros(n, dtype=torch.bool),
            "direction": torch.zeros(n, 2),
        }
        #: the same outputs on the device, what ``advance`` updates (``out`` is their host copy)
        self.device_outputs = {key: value.to(dev, copy=True) for key, value in self.out.items()}
        keys = ("observation", "reward", "done", "terminated", "truncated", *self.info_keys)
        self._outputs = TensorDict._new_unsafe({k: self.out[k] for k in keys}, batch_size=self.batch_size)

    # ---- the task's quantities, in torch on the device ------------------------------------------------

    def position(self) -> torch.Tensor:
        """The (x, y) the forward reward differences, float64 (N, 2): the Ant's main body (``xpos``), the
        Humanoid's centre of mass (gymnasium's ``mass_center``, of ``xipos``).

        Returns:
            The positions.
        """
        w = self.worlds
        if self.humanoid:
            return (self.masses[None, :, None] * w.xipos.double()).sum(1)[:, :2] / self.masses.sum()
        return w.xpos[:, self.body, :2].double()

    def observation(self) -> torch.Tensor:
        """Every world's observation, float32 (N, obs_dim): gymnasium's (``InPlaceStep``'s parts, the Ant's
        contact forces clipped), then the episode's direction where the task is directional.

        Returns:
            The observations.
        """
        w, s, n = self.worlds, self.settings, self.worlds.nworld
        parts = [w.qpos[:, 2:] if s.exclude_current_positions_from_observation else w.qpos, w.qvel]
        if self.humanoid:
            switches = (
                (s.include_cinert_in_observation, w.cinert[:, 1:]),
                (s.include_cvel_in_observation, w.cvel[:, 1:]),
                (s.include_qfrc_actuator_in_observation, w.qfrc_actuator[:, 6:]),
                (s.include_cfrc_ext_in_observation, w.cfrc_ext[:, 1:]),
            )
            parts += [part.reshape(n, -1) for on, part in switches if on]
        elif s.include_cfrc_ext_in_observation:
            parts.append(w.cfrc_ext[:, 1:].reshape(n, -1).clamp(*self.force_range))
        if self.directional:
            parts.append(self.directions)
        return torch.cat(parts, dim=1)

    def reward(self, moved: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """gymnasium's reward and whether the robot is healthy, for every world (float64 sums).

        Args:
            moved: the x the forward reward differences, float64 (N,).

        Returns:
            (reward float64 (N,), healthy bool (N,)).
        """
        w = self.worlds
        forward_weight, healthy_weight, ctrl_weight, contact_weight = self.weights
        (low, high), z = self.healthy_z, w.qpos[:, 2].double()
        ctrl_cost = ctrl_weight * w.ctrl.double().square().sum(1)
        cfrc = w.cfrc_ext.double().reshape(w.nworld, -1)
        if self.humanoid:
            healthy = (low < z) & (z < high)
            contact_cost = (contact_weight * cfrc.square().sum(1)).clamp(*self.cost_range)
        else:
            finite = torch.isfinite(w.qpos).all(1) & torch.isfinite(w.qvel).all(1)
            healthy = finite & (low <= z) & (z <= high)
            contact_cost = contact_weight * cfrc.clamp(*self.force_range).square().sum(1)
        forward = moved / self.dt * forward_weight
        return (forward + healthy.double() * healthy_weight) - (ctrl_cost + contact_cost), healthy

    def bc(self) -> torch.Tensor:
        """The task's (x, y), float32 (N, 2): the Ant's torso (``qpos[0:2]``), the Humanoid's centre of mass.

        Returns:
            The BCs.
        """
        return self.position().float() if self.humanoid else self.worlds.qpos[:, :2].clone()

    def fitness(self, bc: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The task's fitness of the final (x, y) and whether it is past the trap, in float32
        (``qe.envs.mujoco.outcome``).

        Args:
            bc: the (x, y), float32 (N, 2).

        Returns:
            (fitness float32 (N,), escaped bool (N,)).
        """
        x, y = bc[:, 0], bc[:, 1]
        if self.kind == MAZE:
            fitness = -torch.hypot(x - np.float32(self.goal[0]), y - np.float32(self.goal[1]))
        elif self.kind == DIRECTIONAL:
            fitness = x * self.directions[:, 0] + y * self.directions[:, 1]
        else:
            fitness = x.clone()
        return fitness, x > self.escape_x

    # ---- TorchRL's reset and step ----------------------------------------------------------------------

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        n = self.batch_size[0]
        mask = torch.ones(n, dtype=torch.bool)
        seeds: list = [None] * n
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict["_reset"].reshape(n).cpu()
        if tensordict is not None and "episode_seed" in tensordict.keys():
            seeds = tensordict["episode_seed"].reshape(n).tolist()
        rows = torch.nonzero(mask).reshape(-1)
        self.start(rows, [seeds[i] for i in rows.tolist()])
        return self._state(reward=False)

    def start(self, rows: torch.Tensor, seeds: Sequence[int | None]) -> None:
        """Start an episode in each of the slots ``rows``, seeded with ``seeds``: gymnasium's reset on the
        CPU, written into the slots' worlds and outputs (on the host and on the device); the other slots
        are left as they are.

        Args:
            rows: the slots, an int64 tensor (r,) on the CPU.
            seeds: each slot's episode seed (None: unseeded), r of them.

        Raises:
            SlotError: a slot's reset raised.
        """
        task, physics, out = self.task, self.task.physics, self.out
        qpos, qvel, before = [], [], []
        for i, seed in zip(rows.tolist(), seeds, strict=True):  # gymnasium's reset, then into the world
            try:
                obs, info = task.reset(seed=seed)
            except Exception as err:
                raise SlotError(i, err) from err
            qpos.append(torch.from_numpy(physics.qpos.copy()))
            qvel.append(torch.from_numpy(physics.qvel.copy()))
            before.append(torch.tensor(physics.position(), dtype=torch.float64))
            out["observation"][i] = torch.from_numpy(obs)
            out["direction"][i] = torch.as_tensor(np.array(task.direction))
            for key in self.info_keys:
                out[key][i] = torch.as_tensor(info[key])
        if not len(rows):
            return
        dev = self.worlds.torch_device
        self.worlds.set_state(rows, torch.stack(qpos), torch.stack(qvel))
        on = rows.to(dev)
        self.before[on] = torch.stack(before).to(dev)
        self.directions[on] = out["direction"][rows].to(dev)
        self.steps[on], self.running[on] = 0, True
        out["reward"][rows] = 0.0
        for key in ("done", "terminated", "truncated"):
            out[key][rows] = False
        for key, value in self.device_outputs.items():
            value[on] = out[key][rows].to(dev)

    def idle(self) -> None:
        """Every slot waits (its world held, its outputs kept) until ``start`` starts an episode in it."""
        self.running.zero_()

    def _state(self, reward: bool) -> TensorDict:
        keys = ("observation", "done", "terminated", "truncated", *self.info_keys)
        keys += ("reward",) if reward else ()
        return TensorDict._new_unsafe({k: self.out[k].clone() for k in keys}, batch_size=self.batch_size)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        self.advance(tensordict.get("action"))
        for key, value in self.device_outputs.items():
            self.out[key].copy_(value)  # to the host: one copy a key
        return self._outputs if self.reuse_outputs else self._state(reward=True)

    def advance(self, action: torch.Tensor) -> dict[str, torch.Tensor]:
        """One step of every running slot with ``action``, on the device: the slots whose episode ended
        before it wait, their worlds held and their outputs unchanged.

        Args:
            action: the slots' actions (K, act_dim), on any device (clipped to the action space).

        Returns:
            ``device_outputs``, updated in place: observation, reward, done, terminated, truncated and the
                per-episode keys, K rows each.
        """
        w, running = self.worlds, self.running
        action = action.to(w.torch_device, torch.float32).reshape(w.nworld, -1)
        held = [view.clone() for view in (w.qpos, w.qvel, w.qacc_warmstart, w.time)]  # ended worlds' state
        w.ctrl.copy_(torch.minimum(torch.maximum(action, self.low), self.high))
        w.step()
        stopped = ~running
        for view, state in zip((w.qpos, w.qvel, w.qacc_warmstart, w.time), held, strict=True):
            view[stopped] = state[stopped]  # an ended episode's world waits in its final state
        after = self.position()
        reward, healthy = self.reward(after[:, 0] - self.before[:, 0])
        self.before.copy_(torch.where(running[:, None], after, self.before))
        self.steps += running.long()
        terminated = running & (~healthy if self.terminate else torch.zeros_like(healthy))
        truncated = running & (self.steps >= self.limit) if self.limit > 0 else torch.zeros_like(running)
        bc = self.bc()
        fitness, escaped = self.fitness(bc)
        new = {
            "observation": self.observation(),
            "reward": reward.float()[:, None],
            "terminated": terminated[:, None],
            "truncated": truncated[:, None],
            "done": (terminated | truncated)[:, None],
            "fitness": fitness,
            "bc": bc,
            "escaped": escaped,
        }
        for key, value in new.items():
            target = self.device_outputs[key]
            rows = running.reshape(-1, *([1] * (value.dim() - 1)))
            target.copy_(torch.where(rows, value, target))
        self.running &= ~(terminated | truncated)
        return self.device_outputs

    def _set_seed(self, seed: int | None) -> None:
        self.task.reset(seed=seed)

    def close(self, *, raise_if_closed: bool = True) -> None:
        """Closes the CPU task, then the TorchRL env (the worlds are freed with this object).

        Args:
            raise_if_closed: passed to TorchRL's ``EnvBase.close``.
        """
        self.gym_env.close()
        super().close(raise_if_closed=raise_if_closed)


def resolve(device: str) -> str:
    """The warp device ``device`` names: ``cuda:local_rank`` is ``cuda:<LOCAL_RANK>`` (torchrun's variable,
    0 where unset); any other name is warp's own.

    Args:
        device: ``cpu``, ``cuda``, ``cuda:<i>`` or ``cuda:local_rank``.

    Returns:
        The warp device's name.
    """
    import os

    if device == "cuda:local_rank":
        return f"cuda:{int(os.environ.get('LOCAL_RANK', '0'))}"
    return device


def make_warp_env(
    num_envs: int,
    env_id: str,
    info_keys: Sequence[str],
    gym_kwargs: dict | None = None,
    device: str = "cpu",
    nconmax: int = 64,
    njmax: int = 256,
) -> WarpEnv:
    """``num_envs`` worlds of a MuJoCo task on MuJoCo Warp behind one TorchRL env (``WarpEnv``), the
    ``make_env`` of the ``warp_*`` configs (``make_gym_env``'s arguments, and the device).

    Args:
        num_envs: the slots K, the worlds.
        env_id: the gymnasium id, one of ``qe.envs.MUJOCO_IDS``.
        info_keys: the per-episode keys reported, among ``KEYS``.
        gym_kwargs: ``gymnasium.make``'s keyword arguments for the task.
        device: the warp device (``cpu``, ``cuda:0``, ``cuda:local_rank``).
        nconmax: the contacts allocated per world.
        njmax: the constraint rows allocated per world.

    Returns:
        The env.
    """
    return WarpEnv(num_envs, env_id, info_keys, device, nconmax, njmax, **dict(gym_kwargs or {}))
