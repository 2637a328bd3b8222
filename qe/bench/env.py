"""Env step rates on one core: the bare physics loop, this project's ``env.step``, the TorchRL step.

For each robot env, in the same process and interleaved over rounds (the best round counts): the bare
physics loop of the same robot with random torques (the physics limit: pybullet's ``stepSimulation``, or
for the MuJoCo robots ``mujoco.mj_step`` at the env's frame skip), the env's ``step`` with random actions,
and the TorchRL step around it (TorchRL's ``GymEnv`` for the PyBullet robots, ``BatchedGymEnv`` of one
env for the MuJoCo ones); plus the cost of a reset, and the simulated seconds a wall second of the env's
step gives (a MuJoCo and a PyBullet robot of the same name advance time by different steps). Falls do not
end the episodes here, so every loop does the same physics. Prints a table, then one JSON line.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import time

import numpy as np
import torch

import qe.envs
from qe.envs.bullet import WalkerEnv, pybullet  # pybullet as qe.envs.bullet imports it: quietly
from qe.envs.bullet.walker import TIMESTEP
from qe.evaluation.tasks import make_gym_env, make_torchrl_gym_env

HAS_MUJOCO = importlib.util.find_spec("mujoco") is not None  # the [mujoco] extra: its robots measured too


def _rate(loop, steps: int) -> float:
    t0 = time.perf_counter()
    loop(steps)
    return steps / (time.perf_counter() - t0)


def best_rates(loops: dict, resets, steps: int, rounds: int) -> dict[str, float]:
    """Each loop's best rate over ``rounds`` interleaved rounds, ``resets[name]()`` before each.

    Args:
        loops: {name: ``loop(steps)``, which takes that many steps}.
        resets (dict[str, Callable[[], object]]): {name: a call that puts the loop's env back at its start}.
        steps: steps per timing.
        rounds: the interleaved rounds.

    Returns:
        {name: the best steps/s}.
    """
    best = {name: 0.0 for name in loops}
    for _ in range(rounds):
        for name, loop in loops.items():
            resets[name]()
            best[name] = max(best[name], _rate(loop, steps))
    return best


def reset_ms(env, resets: int) -> float:
    """Milliseconds a seeded reset of ``env`` takes, on average over ``resets``.

    Args:
        env (gym.Env): a gymnasium env.
        resets: how many resets, seeded 0, 1, ...

    Returns:
        The mean milliseconds.
    """
    t0 = time.perf_counter()
    for s in range(resets):
        env.reset(seed=s)
    return 1000 * (time.perf_counter() - t0) / resets


def figures(best: dict[str, float], reset_ms: float, dt: float) -> dict:
    """The JSON line's figures of one env: the three best rates, the env's and TorchRL's against the bare
    loop, the reset's cost and the simulated seconds per wall second.

    Args:
        best: the best steps/s of ``bare``, ``env`` and ``torchrl``.
        reset_ms: a reset's milliseconds.
        dt: the simulated seconds of one env step.

    Returns:
        {figure: value}, rounded.
    """
    return {
        "bare_steps_per_s": round(best["bare"], 1),
        "env_steps_per_s": round(best["env"], 1),
        "torchrl_steps_per_s": round(best["torchrl"], 1),
        "ratio_env": round(best["env"] / best["bare"], 3),
        "ratio_torchrl": round(best["torchrl"] / best["bare"], 3),
        "reset_ms": round(reset_ms, 3),
        "sim_s_per_s": round(best["env"] * dt, 1),
    }


def compare(bare, bare_env, own, wrapped, wrapped_reset, actions: tuple, sizes: tuple, dt: float) -> dict:
    """The bare loop ``bare`` beside ``own.step`` and the TorchRL env ``wrapped`` on the same ``actions``
    (numpy, and torch shaped for ``wrapped``), ``sizes`` = (steps, rounds, resets); closes the envs.

    Args:
        bare (Callable[[int], None]): ``bare(n)`` steps the bare physics n times.
        bare_env (gym.Env): the env whose physics ``bare`` steps.
        own (gym.Env): the env whose ``step`` is timed.
        wrapped (EnvBase): the TorchRL env around the same robot.
        wrapped_reset (Callable[[], TensorDict]): resets ``wrapped``, returning its first TensorDict.
        actions: (numpy actions (steps, act_dim), torch actions shaped for ``wrapped``).
        sizes: (steps, rounds, resets).
        dt: the simulated seconds of one env step.

    Returns:
        ``figures`` of the robot.
    """
    (steps, rounds, resets), (numpy_actions, torch_actions) = sizes, actions

    def own_step(n):
        for a in numpy_actions[:n]:
            own.step(a)

    def torchrl_step(n):
        td = wrapped_reset()
        for a in torch_actions[:n]:
            td["action"] = a
            td = wrapped.step(td)["next"]

    loops = {"bare": bare, "env": own_step, "torchrl": torchrl_step}
    starts = {
        "bare": lambda: bare_env.reset(seed=0),
        "env": lambda: own.reset(seed=0),
        "torchrl": lambda: None,
    }
    result = figures(best_rates(loops, starts, steps, rounds), reset_ms(own, resets), dt)
    for e in (bare_env, own, wrapped):
        e.close()
    return result


def measure_mujoco(env_id: str, steps: int, rounds: int, resets: int) -> dict:
    """The MuJoCo robot's bare ``mj_step`` loop (ctrl set, ``frame_skip`` steps), ``MujocoTask.step`` and
    a one-env ``BatchedGymEnv``'s step, with falls not ending episodes.

    Args:
        env_id: one of ``qe.envs.MUJOCO_IDS``.
        steps: steps per timing.
        rounds: the interleaved rounds.
        resets: resets timed.

    Returns:
        ``figures`` of the robot.
    """
    import mujoco

    from qe.envs.mujoco import MujocoTask

    kwargs = dict(qe.envs.registry_kwargs(env_id), terminate_when_unhealthy=False, max_episode_steps=10**9)
    bare_env, own = MujocoTask(**kwargs), MujocoTask(**kwargs)
    gym_kwargs = {"terminate_when_unhealthy": False, "max_episode_steps": 10**9}
    wrapped = make_gym_env(1, env_id, ("fitness", "bc"), gym_kwargs=gym_kwargs)
    model, data, skip = bare_env.unwrapped.model, bare_env.unwrapped.data, bare_env.unwrapped.frame_skip
    space = own.action_space
    actions = np.random.default_rng(0).uniform(space.low, space.high, (steps, space.shape[0]))

    def bare(n):
        for a in actions[:n]:
            data.ctrl[:] = a
            mujoco.mj_step(model, data, nstep=skip)

    torch_actions = torch.as_tensor(actions, dtype=torch.float32)[:, None]
    sizes = (steps, rounds, resets)
    return compare(
        bare, bare_env, own, wrapped, wrapped.reset, (actions, torch_actions), sizes, own.unwrapped.dt
    )


def measure(env_id: str, steps: int, rounds: int, resets: int) -> dict:
    """The PyBullet robot's bare ``stepSimulation`` loop with random torques, ``WalkerEnv.step`` and TorchRL's
    ``GymEnv`` step, with falls not ending episodes.

    Args:
        env_id: one of ``qe.envs.BULLET_IDS``.
        steps: steps per timing.
        rounds: the interleaved rounds.
        resets: resets timed.

    Returns:
        ``figures`` of the robot.
    """
    kwargs = dict(qe.envs.registry_kwargs(env_id), terminate_on_fall=False, max_steps=10**9)
    bare_env = WalkerEnv(**kwargs)
    own = WalkerEnv(**kwargs)
    wrapped = make_torchrl_gym_env(
        1,
        env_id,
        ("fitness", "bc"),
        **{k: v for k, v in kwargs.items() if k not in qe.envs.registry_kwargs(env_id)},
    )
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, own.action_space.shape[0]))

    def bare(n):
        cid, body, motors, power = bare_env._p._client, bare_env.robot, bare_env.motors, bare_env._power
        for a in actions[:n]:
            pybullet.setJointMotorControlArray(
                body, motors, pybullet.TORQUE_CONTROL, forces=(power * a).tolist(), physicsClientId=cid
            )
            pybullet.stepSimulation(physicsClientId=cid)

    torch_actions, sizes = torch.as_tensor(actions, dtype=torch.float32), (steps, rounds, resets)
    return compare(
        bare, bare_env, own, wrapped, lambda: wrapped.reset(seed=0), (actions, torch_actions), sizes, TIMESTEP
    )


def main(argv: list[str] | None = None) -> dict:
    """The benchmark: each env of ``--envs`` (the PyBullet robots, and the MuJoCo ones where ``mujoco`` is
    installed).

    Args:
        argv: the command line's arguments; None: ``sys.argv[1:]``.

    Returns:
        {env id: its ``figures``}.
    """
    parser = argparse.ArgumentParser(prog="python -m qe.bench env")
    parser.add_argument("--steps", type=int, default=2000, help="steps per measurement")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds; the best counts")
    parser.add_argument("--resets", type=int, default=200)
    parser.add_argument(
        "--envs", nargs="*", default=qe.envs.BULLET_IDS + (qe.envs.MUJOCO_IDS if HAS_MUJOCO else [])
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    results = {}
    columns = ["bare/s", "env/s", "torchrl/s", "env/bare", "trl/bare", "reset ms", "sim s/s"]
    print(f"{'env':28s} " + " ".join(f"{c:>9s}" for c in columns))
    for env_id in args.envs:
        mujoco_robot = env_id in qe.envs.MUJOCO_IDS
        r = (measure_mujoco if mujoco_robot else measure)(env_id, args.steps, args.rounds, args.resets)
        results[env_id] = r
        rates = [r["bare_steps_per_s"], r["env_steps_per_s"], r["torchrl_steps_per_s"]]
        ratios = [r["ratio_env"], r["ratio_torchrl"], r["reset_ms"], r["sim_s_per_s"]]
        print(
            f"{env_id:28s} "
            + " ".join(f"{v:9.0f}" for v in rates)
            + " "
            + " ".join(f"{v:9.3f}" for v in ratios),
            flush=True,
        )
    print(json.dumps(results))
    return results
