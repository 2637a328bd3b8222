"""Env step rates on one core: the bare pybullet loop, this project's ``env.step``, the TorchRL step.

For each robot env, in the same process and interleaved over rounds (the best round counts): the bare
``stepSimulation`` loop of the same robot with random torques (the physics limit), ``WalkerEnv.step``
with random actions, and TorchRL's ``GymEnv.step`` around it; plus the cost of a reset. Falls do not end
the episodes here, so every loop does the same physics. Prints a table, then one JSON line.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import pybullet
import torch

import envs
from envs.bullet import WalkerEnv
from qe.evaluation.tasks import make_torchrl_gym_env


def _rate(loop, steps: int) -> float:
    t0 = time.perf_counter()
    loop(steps)
    return steps / (time.perf_counter() - t0)


def measure(env_id: str, steps: int, rounds: int, resets: int) -> dict:
    kwargs = dict(envs.registry_kwargs(env_id), terminate_on_fall=False, max_steps=10**9)
    bare_env = WalkerEnv(**kwargs)
    own = WalkerEnv(**kwargs)
    wrapped = make_torchrl_gym_env(
        1,
        env_id,
        ("fitness", "bc"),
        **{k: v for k, v in kwargs.items() if k not in envs.registry_kwargs(env_id)},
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

    def own_step(n):
        for a in actions[:n]:
            own.step(a)

    torch_actions = torch.as_tensor(actions, dtype=torch.float32)

    def torchrl_step(n):
        td = wrapped.reset(seed=0)
        for a in torch_actions[:n]:
            td["action"] = a
            td = wrapped.step(td)["next"]

    best = {"bare": 0.0, "env": 0.0, "torchrl": 0.0}
    for _ in range(rounds):
        bare_env.reset(seed=0)
        best["bare"] = max(best["bare"], _rate(bare, steps))
        own.reset(seed=0)
        best["env"] = max(best["env"], _rate(own_step, steps))
        best["torchrl"] = max(best["torchrl"], _rate(torchrl_step, steps))
    t0 = time.perf_counter()
    for s in range(resets):
        own.reset(seed=s)
    reset_ms = 1000 * (time.perf_counter() - t0) / resets
    for e in (bare_env, own, wrapped):
        e.close()
    return {
        "bare_steps_per_s": round(best["bare"], 1),
        "env_steps_per_s": round(best["env"], 1),
        "torchrl_steps_per_s": round(best["torchrl"], 1),
        "ratio_env": round(best["env"] / best["bare"], 3),
        "ratio_torchrl": round(best["torchrl"] / best["bare"], 3),
        "reset_ms": round(reset_ms, 3),
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m qe.bench env")
    parser.add_argument("--steps", type=int, default=2000, help="steps per measurement")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds; the best counts")
    parser.add_argument("--resets", type=int, default=200)
    parser.add_argument("--envs", nargs="*", default=envs.BULLET_IDS)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    results = {}
    columns = ["bare/s", "env/s", "torchrl/s", "env/bare", "trl/bare", "reset ms"]
    print(f"{'env':28s} " + " ".join(f"{c:>9s}" for c in columns))
    for env_id in args.envs:
        r = measure(env_id, args.steps, args.rounds, args.resets)
        results[env_id] = r
        rates = [r["bare_steps_per_s"], r["env_steps_per_s"], r["torchrl_steps_per_s"]]
        ratios = [r["ratio_env"], r["ratio_torchrl"], r["reset_ms"]]
        print(
            f"{env_id:28s} "
            + " ".join(f"{v:9.0f}" for v in rates)
            + " "
            + " ".join(f"{v:9.3f}" for v in ratios),
            flush=True,
        )
    print(json.dumps(results))
    return results
