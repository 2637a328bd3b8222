"""The point robot's five dynamics (``DYNAMICS``) and the compiled step of K robots (numba, float32).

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
- ``reversing_unicycle``: the clamped robot with a speed within [−``speed``, ``speed``]:
  a throttle below zero drives it backwards, so no robot stays at rest under it; its actions are still
  clipped (a throttle and a steering both beyond ±1 on every step give every offspring one path).
- ``soft_reversing_unicycle`` (the configs'): the reversing robot with each control passed through softsign,
  a / (1 + |a|), in place of the clip: a motor's torque saturating smoothly, with no flat tail (the action
  keeps moving with the policy's output at any size it reaches, where float32 tanh is exactly ±1 past
  |a| ≈ 9); the speed's hard limits and the reverse gear stay.
- ``velocity``: the earliest robot. The action is a velocity (projected onto the unit disc, top speed
  ``speed``), and the policy sees (x, y, t/T): turning is free and position is known.

Walls are slightly compliant: a robot pressing into a wall is reported ``compliance`` × (the part of its
last move the wall stopped) inside it. Without this, every robot pinned at a wall reports exactly the
same fitness, the fitness gradient inside the trap vanishes, and Adam's coupled weight decay then
random-walks the policy out of the trap; a physical robot pressed against a wall keeps a graded
fitness (pushing harder gets further), which is what keeps ES trapped in the paper.

The kernels are here together (the walls' too: a move against them is part of the step), as numba's cache
sees a change to its own file only. ``step_robots`` reads the robots' settings as one float32 array
(``kernel_constants``), in the order the indices below give.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..kernels import clip
from .trap import Trap

DYNAMICS = ("unicycle", "clamped_unicycle", "reversing_unicycle", "soft_reversing_unicycle", "velocity")
UNICYCLES = DYNAMICS[:-1]
UNBOUNDED = ("unicycle", "soft_reversing_unicycle")  # controls that saturate themselves: any action is one
#: The unicycles' per-episode shares of steps on which a control had (almost) no effect at the margin: the
#: throttle saturated (hard limits: beyond ±1 or pushing the speed past a limit it is at; tanh: past
#: ``FLAT``; softsign: past ``FLAT`` or at the speed's limit), the steering saturated (likewise), and the
#: robot at rest (hard limits: at zero speed; tanh: below 1% of the top speed).
SATURATION = ("throttle_saturated", "steer_saturated", "at_rest")
F32 = np.float32  # the state's and the results' dtype
FLAT = 0.99  # |tanh| beyond this: a change of the policy's output moves the action less than 2% as much

# The robots' constants, in float32 as the state, in the order ``step_robots`` reads them.
_SPEED, _ACCEL, _TURN, _LOW, _COMPLIANCE, _ESCAPE_X, _OPEN_X, _FRONT_FAR, _HALF_FAR, _FLAT, _REST = range(11)
_VELOCITY = DYNAMICS.index("velocity")
_UNICYCLE = DYNAMICS.index("unicycle")
_SOFT = DYNAMICS.index("soft_reversing_unicycle")


def kernel_constants(
    dynamics: str, speed: float, accel: float, turn_rate: float, compliance: float, trap: Trap | None
) -> np.ndarray:
    """The robots' settings as ``step_robots`` reads them: one float32 array, each value rounded once.

    Args:
        dynamics: one of ``DYNAMICS``.
        speed: the top speed, in metres a step.
        accel: a unicycle's change of speed (``PointWorld``).
        turn_rate: a unicycle's turn at full steer, in radians a step.
        compliance: the share of a move stopped by a wall that is reported inside it.
        trap: the trap in metres; None: no trap.

    Returns:
        A float32 array (11,).
    """
    half = trap.thickness / 2 if trap is not None else 0.0
    low = 0.0 if dynamics == "clamped_unicycle" else -speed
    at_trap = (
        (trap.escape_x, trap.opening_x, trap.front_x + half, trap.half_width + half) if trap else (0,) * 4
    )
    constants = (speed, accel, turn_rate, low, compliance, *at_trap, FLAT, 0.01 * speed)
    return np.array(constants, np.float64).astype(F32)  # each rounded once, as F32(x) would


def outside_of(constants: np.ndarray, reported: np.ndarray) -> np.ndarray:
    """Which reported positions are away from the trap whose outline ``constants`` holds (``is_outside``).

    Args:
        constants: ``kernel_constants``' array.
        reported: the reported positions, (K, 2).

    Returns:
        A bool array (K,).
    """
    c = constants
    return outside_all(np.ascontiguousarray(reported, F32), c[_OPEN_X], c[_FRONT_FAR], c[_HALF_FAR])


@numba.njit(cache=True, nogil=True, boundscheck=False)
def collide(px: float, py: float, dx: float, dy: float, walls: np.ndarray) -> tuple[float, float]:
    """The position after the move (dx, dy) from (px, py): first along x, stopped at the first face of a
    wall [x_lo, x_hi, y_lo, y_hi] entered, then along y from there, likewise (so robots slide along walls).

    Args:
        px: the x before the move, float32.
        py: the y before the move, float32.
        dx: the move along x, float32.
        dy: the move along y, float32.
        walls: the walls' boxes, (n_walls, 4) float32.

    Returns:
        The new (x, y).
    """
    nx, ny = px + dx, py + dy
    for axis in range(2):
        m, o = (nx, py) if axis == 0 else (ny, nx)
        forward, backward, entered = np.float32(np.inf), np.float32(-np.inf), False
        for w in range(walls.shape[0]):
            lo, hi, o_lo, o_hi = (
                walls[w, 2 * axis],
                walls[w, 2 * axis + 1],
                walls[w, 2 - 2 * axis],
                walls[w, 3 - 2 * axis],
            )
            if m > lo and m < hi and o > o_lo and o < o_hi:
                entered = True
                forward, backward = min(forward, lo), max(backward, hi)
        if entered:
            face = forward if (dx if axis == 0 else dy) > 0 else backward
            if axis == 0:
                nx = face
            else:
                ny = face
    return nx, ny


@numba.njit(cache=True, nogil=True, boundscheck=False)
def is_outside(x: float, y: float, open_x: float, front_far: float, half_far: float) -> bool:
    """Whether the reported position (x, y) is away from the trap: not within the U's outline (walls
    included) and farther from the start than the trap's mouth (``PointWorld.outside``).

    Args:
        x: the reported x, float32.
        y: the reported y, float32.
        open_x: the x of the trap's mouth.
        front_far: the x of the front wall's far face.
        half_far: the side walls' outer faces' distance from the x axis.

    Returns:
        Whether (x, y) is outside.
    """
    within = x >= open_x and x <= front_far and abs(y) <= half_far
    return (not within) and np.float32(math.sqrt(x * x + y * y)) > open_x


@numba.njit(cache=True, nogil=True, boundscheck=False)
def outside_all(reported: np.ndarray, open_x: float, front_far: float, half_far: float) -> np.ndarray:
    """``is_outside`` of every row (x, y) of ``reported``.

    Args:
        reported: the reported positions, (K, 2) float32.
        open_x: the x of the trap's mouth.
        front_far: the x of the front wall's far face.
        half_far: the side walls' outer faces' distance from the x axis.

    Returns:
        A bool array (K,).
    """
    out = np.empty(reported.shape[0], np.bool_)
    for r in range(reported.shape[0]):
        out[r] = is_outside(reported[r, 0], reported[r, 1], open_x, front_far, half_far)
    return out


@numba.njit(cache=True, nogil=True, boundscheck=False, inline="always")
def _velocity(top, ax, ay):
    """The velocity robot's move: the action (ax, ay) projected onto the unit disc, times ``top``."""
    one = np.float32(1.0)
    norm = np.float32(math.sqrt(ax * ax + ay * ay))
    scale = norm if norm > one or norm != norm else one
    return top * ax / scale, top * ay / scale


@numba.njit(cache=True, nogil=True, boundscheck=False, inline="always")
def _controls(dynamics, c, ax, ay, v):
    """A unicycle's steering and new speed from the action (ax, ay) at speed ``v``, and whether its
    throttle and steering were saturated and it is at rest (the ``SATURATION`` counts)."""
    one, zero, top = np.float32(1.0), np.float32(0.0), c[_SPEED]
    if dynamics == _UNICYCLE:
        a0, a1 = np.float32(math.tanh(ax)), np.float32(math.tanh(ay))
        sp = v + c[_ACCEL] * (a0 - v / top)
        return a1, sp, abs(a0) > c[_FLAT], abs(a1) > c[_FLAT], abs(sp) < c[_REST]
    if dynamics == _SOFT:  # softsign controls, the speed's hard limits
        a0, a1 = ax / (one + abs(ax)), ay / (one + abs(ay))
        free = v + c[_ACCEL] * a0
        sp = clip(free, c[_LOW], top)
        return a1, sp, abs(a0) > c[_FLAT] or free != sp, abs(a1) > c[_FLAT], sp == zero
    a0, a1 = clip(ax, -one, one), clip(ay, -one, one)  # clamped (no reverse) or reversing: hard limits
    free = v + c[_ACCEL] * a0
    sp = clip(free, c[_LOW], top)
    return a1, sp, abs(ax) >= one or free != sp, abs(ay) >= one, sp == zero


@numba.njit(cache=True, nogil=True, boundscheck=False)
def step_robots(pos, blocked, heading, speed, moved, t, direction, flat, act, walls, c, dynamics, max_steps,
                directional, obs, fitness, bc, escaped, distance, outside, throttle_saturated,
                steer_saturated, at_rest):  # fmt: skip
    """``PointWorld``'s step, robot by robot, in float32: with actions ``act`` (none: report only) each
    robot whose episode goes on drives, collides and counts its saturated controls; then, where asked
    (non-empty arrays), what it reports. The unicycles compute the heading's cos and sin once a step.
    Every array is written in place; the state's are ``PointState``'s fields, the results (K, ...) or
    empty where not asked for.

    Args:
        pos (np.ndarray): the positions, (K, 2).
        blocked (np.ndarray): the part of each last move the walls stopped, (K, 2).
        heading (np.ndarray): the headings, (K,).
        speed (np.ndarray): the speeds, (K,).
        moved (np.ndarray): the last moves, (K, 2).
        t (np.ndarray): the steps taken, int64 (K,).
        direction (np.ndarray): the episodes' directions, (K, 2).
        flat (np.ndarray): the ``SATURATION`` counts, (K, counters).
        act (np.ndarray): the actions, (K, 2); (0, 2): report only.
        walls (np.ndarray): the walls' boxes, (n_walls, 4).
        c (np.ndarray): the robots' settings, ``kernel_constants``' array.
        dynamics (int): the dynamics' index in ``DYNAMICS``.
        max_steps (int): the steps of an episode.
        directional (bool): whether the observation ends with the direction.
        obs (np.ndarray): the observations, (K, obs_dim).
        fitness (np.ndarray): the fitnesses, (K,).
        bc (np.ndarray): the BCs, (K, 2).
        escaped (np.ndarray): whether each robot escaped the trap, bool (K,).
        distance (np.ndarray): the distances from the start, (K,).
        outside (np.ndarray): whether each robot is away from the trap, bool (K,).
        throttle_saturated (np.ndarray): the shares of steps with the throttle saturated, (K,).
        steer_saturated (np.ndarray): the shares of steps with the steering saturated, (K,).
        at_rest (np.ndarray): the shares of steps at rest, (K,).
    """
    one, zero, top = np.float32(1.0), np.float32(0.0), c[_SPEED]
    for r in range(pos.shape[0]):
        cos_h, sin_h, known = zero, zero, False  # the heading's cos and sin, once this step computed them
        if act.shape[0] and t[r] < max_steps:
            ax, ay = act[r, 0], act[r, 1]
            px, py = pos[r, 0], pos[r, 1]
            if dynamics == _VELOCITY:
                dx, dy = _velocity(top, ax, ay)
            else:
                a1, sp, sat0, sat1, rest = _controls(dynamics, c, ax, ay, speed[r])
                h = heading[r] + c[_TURN] * a1
                cos_h, sin_h, known = np.float32(math.cos(h)), np.float32(math.sin(h)), True
                dx, dy = sp * cos_h, sp * sin_h
                if flat.shape[1]:
                    flat[r, 0] += one if sat0 else zero
                    flat[r, 1] += one if sat1 else zero
                    flat[r, 2] += one if rest else zero
                heading[r], speed[r] = h, sp
            nx, ny = collide(px, py, dx, dy, walls)
            moved[r, 0], moved[r, 1] = nx - px, ny - py
            blocked[r, 0], blocked[r, 1] = px + dx - nx, py + dy - ny
            pos[r, 0], pos[r, 1] = nx, ny
            t[r] += 1
        if not obs.shape[0]:
            continue
        rx, ry = pos[r, 0] + c[_COMPLIANCE] * blocked[r, 0], pos[r, 1] + c[_COMPLIANCE] * blocked[r, 1]
        bc[r, 0], bc[r, 1] = rx, ry
        if dynamics == _VELOCITY:
            obs[r, 0], obs[r, 1], obs[r, 2] = rx, ry, np.float32(t[r]) / np.float32(max_steps)
            used = 3
        else:
            if not known:
                cos_h, sin_h = np.float32(math.cos(heading[r])), np.float32(math.sin(heading[r]))
            m0, m1 = moved[r, 0], moved[r, 1]
            obs[r, 0], obs[r, 1] = -sin_h, cos_h
            obs[r, 2], obs[r, 3] = (m0 * cos_h + m1 * sin_h) / top, (m1 * cos_h - m0 * sin_h) / top
            obs[r, 4] = speed[r] / top
            used = 5
        if directional:
            obs[r, used], obs[r, used + 1] = direction[r, 0], direction[r, 1]
        fitness[r] = rx * direction[r, 0] + ry * direction[r, 1]
        if escaped.shape[0]:
            escaped[r] = rx > c[_ESCAPE_X]
        if distance.shape[0]:
            distance[r] = np.float32(math.sqrt(rx * rx + ry * ry))
        if outside.shape[0]:
            outside[r] = is_outside(rx, ry, c[_OPEN_X], c[_FRONT_FAR], c[_HALF_FAR])
        if throttle_saturated.shape[0]:
            steps = np.float32(max(t[r], 1))
            throttle_saturated[r] = flat[r, 0] / steps
            steer_saturated[r] = flat[r, 1] / steps
            at_rest[r] = flat[r, 2] / steps
