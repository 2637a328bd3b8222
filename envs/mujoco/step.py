"""One MuJoCo world's step with the task's outcome: ``InPlaceStep`` (gymnasium's ``Ant-v5`` / ``Humanoid-v5``
``step`` on buffers made once), the task's (x, y) and its fitness (``outcome``, one definition for
``MujocoTask`` and ``MujocoBatch``).
"""

from __future__ import annotations

import gymnasium as gym
import numba
import numpy as np

from .gymnasium_settings import GymnasiumSettings
from .model import MAZE_GOAL

PLAIN, DIRECTIONAL, MAZE = 0, 1, 2  # the fitness (``outcome``): final x, along the direction, to the goal


def flat(array: np.ndarray) -> np.ndarray:
    """``array`` as a 1-D view of the same memory (refused where that would need a copy).

    Args:
        array: any array whose memory is contiguous enough for a 1-D view.

    Returns:
        The view.

    Raises:
        AttributeError: a view of that shape would need a copy (numpy's refusal).
    """
    view = array.view()
    view.shape = (-1,)
    return view


class InPlaceStep:
    """gymnasium's ``Ant-v5`` / ``Humanoid-v5`` ``step`` on buffers made once: the same physics calls and
    the same floating-point operations on the same arrays (so the same observation, reward and
    termination, bit for bit), without its per-step Python (named-body lookups, properties recomputed,
    dicts, concatenations).

    ``__call__(action)`` writes the clipped ``action`` to ``ctrl``, steps, and fills ``obs`` (the env's
    observation, followed by the ``extra`` entries the caller writes); it returns (reward, terminated,
    x_velocity, y_velocity, the reward's terms). The env's settings (frame skip, weights, ranges,
    observation switches) are read once, when this is made (``GymnasiumSettings``).

    Args:
        env: gymnasium's unwrapped ``AntEnv`` or ``HumanoidEnv``.
        robot: ``ant`` or ``humanoid``.
        extra: the entries appended to ``obs`` for the caller (2: a direction).
    """

    def __init__(self, env: gym.Env, robot: str, extra: int = 0) -> None:
        import mujoco

        self.mj_step, self.mj_rne = mujoco.mj_step, mujoco.mj_rnePostConstraint
        self.model, self.data, self.humanoid = env.model, env.data, robot == "humanoid"
        data, settings = self.data, GymnasiumSettings.of(env, robot)  # its private settings
        self.frame_skip, self.dt = env.frame_skip, env.dt
        self.weights = (
            settings.forward_reward_weight,
            settings.healthy_reward,
            settings.ctrl_cost_weight,
            settings.contact_cost_weight,
        )
        self.healthy_z, self.terminate_when_unhealthy = (
            settings.healthy_z_range,
            settings.terminate_when_unhealthy,
        )
        space = env.action_space
        self.low, self.high = space.low.astype(np.float64), space.high.astype(np.float64)
        self.action, self.squares = np.zeros(space.shape), np.zeros(space.shape)
        self.qpos, self.qvel, self.ctrl, self.cfrc = data.qpos, data.qvel, data.ctrl, data.cfrc_ext
        self.forces = np.zeros_like(self.cfrc)  # the squared (Humanoid) or clipped (Ant) contact forces
        positions = self.qpos[2:] if settings.exclude_current_positions_from_observation else self.qpos
        #: the observation's parts: (source, whether it is the contact forces clipped into their range)
        self.parts = [(positions, False), (self.qvel, False)]
        if self.humanoid:
            self.masses, self.mass, self.xipos = self.model.body_mass, self.model.body_mass.sum(), data.xipos
            self.contact_cost_range = settings.contact_cost_range
            switches = (
                (settings.include_cinert_in_observation, data.cinert[1:]),
                (settings.include_cvel_in_observation, data.cvel[1:]),
                (settings.include_qfrc_actuator_in_observation, data.qfrc_actuator[6:]),
                (settings.include_cfrc_ext_in_observation, data.cfrc_ext[1:]),
            )
            self.parts += [(flat(part), False) for on, part in switches if on]
        else:
            self.contact_force_range = settings.contact_force_range
            self.body = int(self.model.body(settings.main_body).id)
            self.body_xy = data.xpos[self.body, :2]
            if settings.include_cfrc_ext_in_observation:
                self.parts.append((flat(self.cfrc[1:]), True))
        self.obs = np.zeros(sum(source.size for source, _ in self.parts) + extra)
        self.copies, start = [], 0  # (target in obs, what is copied there: the clipped forces once clipped)
        for source, clipped in self.parts:
            copied = flat(self.forces[1:]) if clipped else source
            self.copies.append((self.obs[start : start + source.size], copied))
            start += source.size

    def position(self) -> tuple[float, float]:
        """The (x, y) gymnasium's forward reward differences: the Ant's main body, the Humanoid's centre of
        mass (gymnasium's ``mass_center``).

        Returns:
            (x, y) as floats.
        """
        if self.humanoid:
            x, y = (np.einsum("b,bj->j", self.masses, self.xipos) / self.mass)[0:2]
        else:
            x, y = self.body_xy
        return x, y

    def robot_xy(self) -> np.ndarray:
        """The task's (x, y), a new float32 array: the Ant's torso (``qpos[0:2]``, gymnasium's
        ``x_position``, ``y_position``), the Humanoid's centre of mass (``centre_of_mass``, as
        ``MujocoBatch`` computes it).

        Returns:
            A float32 array (2,).
        """
        if self.humanoid:
            return np.array(centre_of_mass(self.masses, flat(self.xipos), self.mass), np.float32)
        return self.qpos[:2].astype(np.float32)

    def __call__(self, action: np.ndarray) -> tuple:
        a = self.action
        np.minimum(np.maximum(action, self.low, out=a), self.high, out=a)
        x0, y0 = self.position()
        self.ctrl[:] = a
        self.mj_step(self.model, self.data, nstep=self.frame_skip)
        self.mj_rne(self.model, self.data)
        x1, y1 = self.position()
        x_velocity, y_velocity = (x1 - x0) / self.dt, (y1 - y0) / self.dt
        forward_weight, healthy_weight, ctrl_weight, contact_weight = self.weights
        (min_z, max_z), z = self.healthy_z, self.qpos[2]
        if self.humanoid:
            healthy = min_z < z < max_z
            ctrl_cost = ctrl_weight * np.sum(np.square(self.ctrl, out=self.squares))
            contact_cost = contact_weight * np.sum(np.square(self.cfrc, out=self.forces))
            low, high = self.contact_cost_range
            contact_cost = min(max(contact_cost, low), high)
        else:
            low, high = self.contact_force_range
            np.minimum(np.maximum(self.cfrc, low, out=self.forces), high, out=self.forces)
            finite = np.isfinite(self.qpos).all() and np.isfinite(self.qvel).all()
            healthy = finite and min_z <= z <= max_z
            ctrl_cost = ctrl_weight * np.sum(np.square(a, out=self.squares))
            contact_cost = contact_weight * np.sum(np.square(self.forces))
        for target, source in self.copies:
            target[:] = source
        forward_reward = x_velocity * forward_weight
        healthy_reward = healthy * healthy_weight
        reward = (forward_reward + healthy_reward) - (ctrl_cost + contact_cost)
        terms = {
            "reward_forward": forward_reward,
            "reward_ctrl": -ctrl_cost,
            "reward_contact": -contact_cost,
            "reward_survive": healthy_reward,
        }
        return reward, (not healthy) and self.terminate_when_unhealthy, x_velocity, y_velocity, terms


@numba.njit(cache=True, nogil=True, boundscheck=False)
def centre_of_mass(masses: np.ndarray, xipos: np.ndarray, mass: float) -> tuple[float, float]:
    """(x, y) of the bodies' centre of mass: Σ_b m_b · xipos_b / M, ``xipos`` flat (bodies × 3).

    Args:
        masses: the bodies' masses, (bodies,).
        xipos: the bodies' centres of mass, flat (bodies × 3,).
        mass: their total mass M.

    Returns:
        (x, y).
    """
    x = y = 0.0
    for b in range(masses.shape[0]):
        x += masses[b] * xipos[3 * b]
        y += masses[b] * xipos[3 * b + 1]
    return x / mass, y / mass


@numba.njit(cache=True, nogil=True, boundscheck=False)
def outcome(x: float, y: float, dx: float, dy: float, kind: int, escape_x: float) -> tuple[np.float32, bool]:
    """The task's fitness of the final float32 (x, y) (``kind``: ``PLAIN``, ``DIRECTIONAL``, ``MAZE``) and
    whether it is past the trap: one definition for ``MujocoTask`` and ``MujocoBatch``, in float32.

    Args:
        x: the final x.
        y: the final y.
        dx: the episode's direction's x.
        dy: the episode's direction's y.
        kind: ``PLAIN``, ``DIRECTIONAL`` or ``MAZE``.
        escape_x: the x past which the robot escaped the trap.

    Returns:
        The fitness, and whether x is past ``escape_x``.
    """
    x, y = np.float32(x), np.float32(y)
    if kind == MAZE:
        fitness = -np.float32(np.hypot(x - np.float32(MAZE_GOAL[0]), y - np.float32(MAZE_GOAL[1])))
    elif kind == DIRECTIONAL:
        fitness = x * np.float32(dx) + y * np.float32(dy)
    else:
        fitness = x
    return fitness, x > np.float32(escape_x)
