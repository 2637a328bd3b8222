"""MuJoCo Warp rates: training's env steps/s (the task's episodes through the framework: ``EnvTask``'s
policies, observation normalisation and ``EpisodeStream`` over a ``qe.envs.warp.WarpEnv``) against bare
``mujoco_warp.step`` on the same worlds and the same device (``WarpWorlds.step``: ``frame_skip`` steps and
the contact forces, the controls set once), as a ratio, for each robot and world count N.

Falls do not end the episodes here, so both loops do the same physics. On the CPU device use small N
(``--worlds 8 32``); on a GPU the issue's sizes are 1,024, 4,096 and 10,000 (``--device cuda:0``). Prints
one JSON line.
"""

from __future__ import annotations

import argparse
import json
import time
from functools import partial

import torch

from qe.evaluation.records import Jobs
from qe.evaluation.rollout import EpisodeStream
from qe.evaluation.tasks import EnvTask
from qe.evaluation.work import LocalWork

ROBOTS = {"ant": "qe/MujocoAnt-v0", "humanoid": "qe/MujocoHumanoid-v0"}
NEVER_ENDING = {"terminate_when_unhealthy": False, "max_episode_steps": 10**9}


def bare_rate(task: EnvTask, steps: int) -> float:
    """Env steps/s of the task's worlds stepped bare (random controls, set once), after one warm-up step.

    Args:
        task: the task, whose env's worlds are stepped.
        steps: the env steps timed.

    Returns:
        N × steps / seconds.
    """
    worlds = task.env.worlds
    worlds.ctrl.copy_(torch.rand(worlds.ctrl.shape, generator=torch.Generator().manual_seed(0)) * 0.8 - 0.4)
    worlds.step()
    start = time.perf_counter()
    for _ in range(steps):
        worlds.step()
    return worlds.nworld * steps / (time.perf_counter() - start)


def training_rate(task: EnvTask, steps: int) -> float:
    """Env steps/s of N episodes of ``steps`` steps through the framework (policies near the task's initial
    one, offsets of 0.02), as ``EnvTask.evaluate`` runs them.

    Args:
        task: the task of N slots.
        steps: each episode's steps (``task.max_steps``).

    Returns:
        The episodes' env steps / seconds.
    """
    n = task.batch_size
    theta = task.init_params(torch.Generator().manual_seed(0))
    offspring = theta + 0.02 * torch.randn(n, theta.numel(), generator=torch.Generator().manual_seed(1))
    jobs = Jobs(n, offspring.__getitem__, torch.arange(n), torch.zeros(n, dtype=torch.bool))
    mean, std = task.obs_norm.frozen()
    start = time.perf_counter()
    ev = EpisodeStream(task.env, task.policy, jobs, LocalWork(n), mean, std, task.obs_norm.clip, steps).run()
    return ev.steps / (time.perf_counter() - start)


def measure(robot: str, worlds: int, steps: int, rounds: int, device: str) -> dict:
    """One robot at N worlds: the best of ``rounds`` interleaved rounds of each loop.

    Args:
        robot: ``ant`` or ``humanoid``.
        worlds: N.
        steps: env steps per timing (each episode's length).
        rounds: the interleaved rounds; the best counts.
        device: the warp device.

    Returns:
        {figure: value}, rounded: both rates and their ratio.
    """
    from qe.envs.warp import make_warp_env

    make = partial(make_warp_env, env_id=ROBOTS[robot], info_keys=("fitness", "bc"), gym_kwargs=NEVER_ENDING,
                   device=device)  # fmt: skip
    task = EnvTask(make, max_steps=steps, batch_size=worlds)
    bare = training = 0.0
    for _ in range(rounds):
        training = max(training, training_rate(task, steps))
        bare = max(bare, bare_rate(task, steps))
    task.env.close()
    return {
        "bare_steps_per_s": round(bare, 1),
        "training_steps_per_s": round(training, 1),
        "ratio": round(training / bare, 3),
    }


def main(argv: list[str] | None = None) -> dict:
    """The benchmark: each robot of ``--robots`` at each N of ``--worlds``.

    Args:
        argv: the command line's arguments; None: ``sys.argv[1:]``.

    Returns:
        {robot: {N: figures}, "device": the device}.
    """
    parser = argparse.ArgumentParser(prog="python -m qe.bench gpu")
    parser.add_argument("--worlds", type=int, nargs="+", default=[8, 32], help="N (GPU: 1024 4096 10000)")
    parser.add_argument("--robots", nargs="+", default=sorted(ROBOTS), choices=sorted(ROBOTS))
    parser.add_argument("--steps", type=int, default=20, help="env steps per timing")
    parser.add_argument("--rounds", type=int, default=2, help="interleaved rounds; the best counts")
    parser.add_argument("--device", default="cpu", help="the warp device (cpu, cuda:0)")
    args = parser.parse_args(argv)
    import warp

    warp.config.quiet = True  # warp's module-load lines would go to stdout, before the JSON line
    torch.set_num_threads(1)
    results: dict = {"device": args.device}
    for robot in args.robots:
        results[robot] = {
            str(n): measure(robot, n, args.steps, args.rounds, args.device) for n in args.worlds
        }
    print(json.dumps(results))
    return results
