"""K ``MujocoTask`` worlds stepped as one: ``MujocoBatch``, two compiled passes (numba) around the K worlds'
physics, writing every slot's observation, task keys, reward and ends into the caller's buffers.

The passes call ``step.centre_of_mass`` and ``step.outcome`` (one definition for both steps) and
``qe.envs.kernels.clip``; numba's cache checks only this file's own date, so an edit there is seen here
once the cache is cleared (``envs/mujoco/__pycache__``) or this file is touched.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np
from numba import types
from numba.experimental import structref

from ..kernels import clip
from .model import ESCAPE_X
from .step import centre_of_mass, flat, outcome

if TYPE_CHECKING:
    from .task import MujocoTask


@numba.njit(cache=True, nogil=True, boundscheck=False)
def _position(humanoid, xpos, body, masses, mass):  # noqa: ANN001, ANN202
    """The (x, y) the forward reward differences (``InPlaceStep.position``; the Humanoid's summed in body
    order)."""
    if humanoid:
        return centre_of_mass(masses, xpos, mass)
    return xpos[3 * body], xpos[3 * body + 1]


@numba.njit(cache=True, nogil=True, boundscheck=False)
def _before_step(w, slots, actions):  # noqa: ANN001, ANN202
    """Each stepped slot's action clipped into its ``ctrl``, and its position before the step."""
    for k in slots:
        ctrl, action = w.ctrl[k], actions[k]
        for j in range(ctrl.shape[0]):
            ctrl[j] = clip(np.float64(action[j]), w.low[j], w.high[j])
        w.before[k, 0], w.before[k, 1] = _position(w.humanoid, w.xpos[k], w.body, w.masses, w.mass)


@numba.njit(cache=True, nogil=True, boundscheck=False)
def _observation_row(row, sources, first, clipped, low, high, direction, tail):  # noqa: ANN001, ANN202
    """One slot's observation, float32: its parts ``sources[first:first + len(clipped)]`` in turn (those
    ``clipped`` marks, the contact forces, clipped into [low, high]), then ``tail`` entries of its
    direction."""
    j = 0
    for p in range(clipped.shape[0]):
        source = sources[first + p]
        for i in range(source.shape[0]):
            row[j] = clip(source[i], low, high) if clipped[p] else source[i]
            j += 1
    for i in range(tail):
        row[j + i] = direction[i]


@numba.njit(cache=True, nogil=True, boundscheck=False)
def _health_and_reward(humanoid, q, v, force, ctrl, moved, settings):  # noqa: ANN001, ANN202
    """Whether the robot is healthy after the step, and gymnasium's reward (``moved``: the x the forward
    reward differences; its sums in index order, not NumPy's pairwise one)."""
    dt, w_forward, w_healthy, w_ctrl, w_contact = settings[0:5]
    z_low, z_high, f_low, f_high, c_low, c_high = settings[5:11]
    ctrl_cost = contact = 0.0
    for i in range(ctrl.shape[0]):
        ctrl_cost += ctrl[i] * ctrl[i]
    if humanoid:
        for i in range(force.shape[0]):
            contact += force[i] * force[i]
        contact_cost = clip(w_contact * contact, c_low, c_high)
        healthy = z_low < q[2] < z_high
    else:
        for i in range(force.shape[0]):
            f = clip(force[i], f_low, f_high)
            contact += f * f
        contact_cost = w_contact * contact
        healthy = np.isfinite(q).all() and np.isfinite(v).all() and z_low <= q[2] <= z_high
    forward = moved / dt * w_forward
    return healthy, (forward + healthy * w_healthy) - (w_ctrl * ctrl_cost + contact_cost)


@numba.njit(cache=True, nogil=True, boundscheck=False)
def _after_step(w, slots):  # noqa: ANN001, ANN202
    """After the physics: each stepped slot's observation row (float32), BC, fitness, escape, reward and
    ends, as ``InPlaceStep`` and ``MujocoTask`` compute them (the reward to rounding)."""
    settings = w.settings
    terminate, parts, ended = settings[11] != 0.0, w.clipped.shape[0], False
    f_low, f_high = settings[7], settings[8]
    for k in slots:
        q, direction = w.qpos[k], w.directions[k]
        _observation_row(w.obs[k], w.sources, k * parts, w.clipped, f_low, f_high, direction, w.tail)
        x1, y1 = _position(w.humanoid, w.xpos[k], w.body, w.masses, w.mass)
        bc = w.bc[k]
        if w.humanoid:
            bc[0], bc[1] = np.float32(x1), np.float32(y1)
        else:
            bc[0], bc[1] = np.float32(q[0]), np.float32(q[1])
        w.fitness[k], w.escaped[k] = outcome(bc[0], bc[1], direction[0], direction[1], w.kind, ESCAPE_X)
        healthy, w.reward[k] = _health_and_reward(
            w.humanoid, q, w.qvel[k], w.cfrc[k], w.ctrl[k], x1 - w.before[k, 0], settings
        )
        w.steps[k] += 1
        w.terminated[k] = terminate and not healthy
        w.truncated[k] = w.limit > 0 and w.steps[k] >= w.limit
        ended |= w.terminated[k] or w.truncated[k]
    return ended


@structref.register
class WorldsType(types.StructRef):
    """The numba type of ``Worlds``."""

    def preprocess_fields(self, fields):  # noqa: ANN001, ANN201 - numba's hook
        """numba's hook for a struct's field types: each made non-literal, so every ``Worlds`` is of one type.

        Args:
            fields (Sequence[tuple[str, types.Type]]): (name, numba type) pairs.

        Returns:
            (tuple[tuple[str, types.Type], ...]): The pairs with each type ``types.unliteral``-ed.
        """
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class Worlds(structref.StructRefProxy):
    """What ``MujocoBatch``'s two compiled passes read and write, as one object (``WORLD_FIELDS``): the K
    worlds' arrays (views of their own memory, in typed lists), the task's settings and the caller's
    buffers. A call takes it as one argument: the typed lists passed one by one cost a microsecond each
    to unbox, on every step."""


WORLD_FIELDS = (
    "humanoid", "kind", "body", "mass", "tail", "limit", "low", "high", "masses", "settings", "clipped",
    "sources", "qpos", "qvel", "cfrc", "ctrl", "xpos", "directions", "steps", "before",
    "obs", "bc", "fitness", "escaped", "reward", "terminated", "truncated",
)  # fmt: skip
structref.define_proxy(Worlds, WorldsType, WORLD_FIELDS)


@numba.njit(cache=True)
def _worlds(*fields):  # noqa: ANN002, ANN202
    """``Worlds(*fields)``, compiled once and cached (the proxy's own constructor is compiled anew in every
    process)."""
    return Worlds(*fields)


class MujocoBatch:
    """K ``MujocoTask`` envs stepped as one, ``BatchedGymEnv``'s fast path for them: each slot's action
    clipped into its ``ctrl`` and its position read in one compiled pass, the K worlds' physics in turn
    (``mj_step`` ``frame_skip`` times, ``mj_rnePostConstraint``), then one compiled pass writing every
    slot's observation row, BC, fitness, escape, reward and ends into the caller's buffers (given once,
    ``bind``). Both passes take the worlds as one ``Worlds``.

    The observation, BC, fitness, escape and ends are ``MujocoTask.step``'s, bit for bit (the same copies,
    comparisons and ``outcome``); the reward is gymnasium's to rounding (its sums in index order, not
    NumPy's pairwise order). Made by ``MujocoTask.batched`` where every env is a ``MujocoTask`` stepped in
    place behind only gymnasium's ``TimeLimit``, ``OrderEnforcing`` or ``PassiveEnvChecker``, and the
    keys asked for are among ``KEYS``; the episode ends at the tightest of their time limits.

    Args:
        tasks: the K ``MujocoTask`` envs, all the same task.
        limits: the time limits found around each, None where there is none.
    """

    KEYS = frozenset({"fitness", "bc", "escaped", "direction"})

    def __init__(self, tasks: list[MujocoTask], limits: list[int | None]) -> None:
        import mujoco

        self.mj_step, self.mj_rne = mujoco.mj_step, mujoco.mj_rnePostConstraint
        first, steps = tasks[0].physics, [p.physics for p in tasks]
        self.models, self.datas = [p.model for p in steps], [p.data for p in steps]
        self.frame_skip, self.tasks, k = first.frame_skip, tasks, len(tasks)
        f_low, f_high = (-np.inf, np.inf) if first.humanoid else first.contact_force_range
        c_low, c_high = first.contact_cost_range if first.humanoid else (-np.inf, np.inf)
        ends = [*first.healthy_z, f_low, f_high, c_low, c_high, first.terminate_when_unhealthy]
        self.directions = np.zeros((k, 2), np.float32)
        self.steps = np.zeros(k, np.int64)
        self.worlds: Worlds | None = None  # made by ``bind``
        self._arrays = {
            "humanoid": first.humanoid,
            "kind": tasks[0].kind,
            "body": 0 if first.humanoid else first.body,
            "mass": float(first.model.body_mass.sum()),
            "tail": 2 if tasks[0].directional else 0,
            "limit": min((n for n in limits if n is not None), default=0),  # 0: no time limit
            "low": first.low,
            "high": first.high,
            "masses": first.model.body_mass,
            "settings": np.array([first.dt, *first.weights, *ends], np.float64),
            "clipped": np.array([clipped for _, clipped in first.parts], np.bool_),
            "sources": typed([source for p in steps for source, _ in p.parts]),
            "qpos": typed([p.qpos for p in steps]),  # views: the worlds' own memory
            "qvel": typed([p.qvel for p in steps]),
            "cfrc": typed([p.cfrc for p in steps]),
            "ctrl": typed([p.ctrl for p in steps]),
            "xpos": typed([(p.xipos if p.humanoid else p.data.xpos) for p in steps]),
            "directions": self.directions,
            "steps": self.steps,
            "before": np.zeros((k, 2)),
        }

    def bind(self, obs: np.ndarray, info: dict, reward: np.ndarray, terminated: np.ndarray,
             truncated: np.ndarray) -> None:  # fmt: skip
        """The caller's buffers every step writes: ``obs`` (K, obs_dim) float32, ``info``'s ``bc`` and
        ``fitness`` (and ``escaped`` where it keeps one), ``reward``, the ends.

        Args:
            obs: the observations, (K, obs_dim) float32.
            info: the info buffers, (K, ...) arrays by key: ``bc``, ``fitness`` and any ``escaped``.
            reward: the rewards, (K,).
            terminated: the terminated flags, (K,).
            truncated: the truncated flags, (K,).
        """
        k = len(self.steps)
        escaped = info.get("escaped", np.zeros(k, np.bool_))
        buffers = {"obs": obs, "bc": info["bc"], "fitness": info["fitness"], "escaped": escaped}
        buffers.update(reward=reward, terminated=terminated, truncated=truncated)
        fields = {**self._arrays, **buffers}
        self.worlds = _worlds(*(fields[name] for name in WORLD_FIELDS))

    def reset(self, slot: int) -> None:
        """After ``tasks[slot]`` was reset: its step count and direction.

        Args:
            slot: the slot's index.
        """
        self.steps[slot] = 0
        self.directions[slot] = self.tasks[slot].direction

    def step(self, actions: np.ndarray, slots: np.ndarray) -> bool:
        """Step ``slots`` with their rows of ``actions``, writing their rows of the bound buffers. Returns
        whether an episode ended.

        Args:
            actions: the actions, (K, act_dim).
            slots: the running slots, an int64 array.

        Returns:
            Whether any of ``slots`` ended its episode.
        """
        worlds = self.worlds
        _before_step(worlds, slots, actions)
        models, datas, skip = self.models, self.datas, self.frame_skip
        for k in slots.tolist():
            self.mj_step(models[k], datas[k], nstep=skip)
            self.mj_rne(models[k], datas[k])
        return _after_step(worlds, slots)


def typed(arrays: list[np.ndarray]):  # noqa: ANN201 - numba's typed List
    """``arrays`` flattened (views of the same memory) in a numba typed list.

    Args:
        arrays: the arrays.

    Returns:
        (numba.typed.List): A ``numba.typed.List`` of 1-D views.
    """
    from numba.typed import List

    out = List()
    for array in arrays:
        out.append(flat(array))
    return out
