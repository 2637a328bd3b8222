"""The point robot's training rate against its parts: ``python -m qe.bench point``.

In one run, on the default job's task (the deceptive point robot, QE-ES, P = 1,000 and 5 centre episodes,
``env.task.batch_size`` robots a worker): (1) real training generations with 1 and 2 workers, as
robot-steps/s and seconds per generation over the generations after the first (a process's warm-up);
(2) the bare world on the same batch: ``PointWorld.step`` (advance and report) on K robots driven by fixed
random actions, no policy and no loop; (3) the bare batched forward of K policies of the default shapes:
``BoundPolicy.step`` (what the loop runs, one compiled pass over the weights), torch's ``baddbmm`` on the
same weights, and, as the memory-bandwidth floor, one pass reading every weight (a column sum of the K
parameter vectors). Then what each part costs per step of K robots: the world, the policy, and the rest
(the loop, the TorchRL env around the world and the generation's update spread over its steps); and the
start-up, in fresh processes as a user starts them: ``python train.py --help``, and a 2-worker run's time
from starting its worker processes to all of them ready (imported, parts built, joined; from its log).
Each figure is the best of ``--rounds`` interleaved rounds (noise only slows a run).
Prints a table, then one JSON line.
"""

from __future__ import annotations

import argparse
import itertools
import json
import re
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_module
from hydra.utils import instantiate

from qe.evaluation.policy import MLPPolicy
from qe.run.launch import train


def default_task(overrides: list[str] = ()):
    """The default job's config (local logger), with ``overrides``.

    Args:
        overrides: further Hydra overrides.

    Returns:
        (DictConfig): The composed config.
    """
    with initialize_config_module("qe.conf", version_base="1.3"):
        return compose("config", overrides=["logger=local", "progress=false", *overrides])


def training_rate(workers: int, generations: int, extra: list[str] = ()) -> dict:
    """The default job for ``generations`` generations on ``workers`` workers: robot-steps/s and seconds
    per generation over the generations after the first.

    Args:
        workers: the run's workers.
        generations: its generations, at least 2.
        extra: further overrides (``population=...``).

    Returns:
        ``{"steps_per_s", "s_per_gen"}``.
    """
    torch.set_num_threads(1)
    cfg = default_task([f"workers={workers}", f"generations={generations}", "output.histogram=false", *extra])
    with tempfile.TemporaryDirectory() as run_dir:
        rows = train(cfg, run_dir).outputs.read_metrics()
    steps, wall = rows[-1]["env_steps"] - rows[0]["env_steps"], rows[-1]["wall_s"] - rows[0]["wall_s"]
    return {"steps_per_s": steps / wall, "s_per_gen": wall / (len(rows) - 1)}


def start_up(extra: list[str]) -> dict:
    """In fresh processes, as a user starts them: ``python train.py --help``'s seconds, and for a 2-worker
    run of one generation the seconds from starting its worker processes to all of them ready (imported,
    parts built, joined), as the run's log gives them.

    Args:
        extra: further overrides for the 2-worker run.

    Returns:
        ``{"help_s", "workers_ready_s"}``.
    """
    script = str(Path(__file__).resolve().parents[2] / "train.py")
    t0 = time.perf_counter()
    subprocess.run([sys.executable, script, "--help"], check=True, capture_output=True)
    help_s = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as run_dir:
        args = ["workers=2", "generations=1", "logger=local", "progress=false", f"hydra.run.dir={run_dir}"]
        subprocess.run([sys.executable, script, *args, *extra], check=True, capture_output=True, cwd=run_dir)
        log = (Path(run_dir) / "cli.log").read_text()
    ready = float(re.search(r"worker processes ready in ([0-9.]+) s", log).group(1))
    return {"help_s": help_s, "workers_ready_s": ready}


def best_us(fn: Callable[[], None], calls: int) -> float:
    """µs per call of ``fn`` over ``calls`` calls.

    Args:
        fn: what is timed, called without arguments.
        calls: how many calls.

    Returns:
        The mean µs per call.
    """
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    return 1e6 * (time.perf_counter() - t0) / calls


def parts(k: int) -> tuple[Callable[[], None], dict[str, Callable[[], None]]]:
    """The bare world's step on ``k`` robots, and the batched forwards of ``k`` default policies.

    Args:
        k: the robots (and policies) K.

    Returns:
        (the world's step, {"bound_policy", "baddbmm", "read_weights": a forward}).
    """
    cfg = default_task()
    env = instantiate(cfg.env.task.make_env)(num_envs=k)
    world, state = env.world, env._state
    out = {key: np.zeros((k, *shape), dtype) for key, (shape, dtype) in world.result_keys().items()}
    rng = np.random.default_rng(0)
    actions = [torch.from_numpy(rng.uniform(-1.5, 1.5, (k, 2)).astype(np.float32)) for _ in range(64)]
    counter = itertools.count()

    def world_step() -> None:
        i = next(counter)
        if i % world.max_steps == 0:
            state.restart(np.ones(k, dtype=bool), world.directions(torch.zeros(k, dtype=torch.int64)))
        world.step(state, actions[i % len(actions)], out)

    p = cfg.env.task.policy
    policy = MLPPolicy(world.obs_dim, world.act_dim, list(p.hidden), p.activation, p.output_init_scale)
    params = torch.randn(k, policy.num_params, generator=torch.Generator().manual_seed(0)) * 0.3
    bound = policy.bind(k)
    bound.load(np.arange(k), params)
    bound.input[...] = rng.standard_normal((k, world.obs_dim)).astype(np.float32)
    layers = []
    for w_off, n_in, n_out, b_off in policy.layers:
        w, b = params[:, w_off:b_off].reshape(k, n_in, n_out), params[:, b_off : b_off + n_out]
        layers.append((w.contiguous(), b.reshape(k, 1, n_out).clone(), torch.empty(k, 1, n_out)))
    obs = torch.from_numpy(bound.input.copy()).reshape(k, 1, -1)

    def baddbmm() -> None:
        h = obs
        for i, (w, b, o) in enumerate(layers):
            torch.baddbmm(b, h, w, out=o)
            if i < len(layers) - 1:
                o.tanh_()
            h = o

    weights = params.numpy()
    column = np.empty(policy.num_params, np.float32)
    forwards = {
        "bound_policy": bound.step,
        "baddbmm": baddbmm,
        "read_weights": lambda: weights.sum(axis=0, out=column),
    }
    return world_step, forwards


def main(argv: list[str] | None = None) -> dict:
    """The benchmark: trainings with each of ``--workers``, the start-up, the bare world and the forwards, in
    ``--rounds`` interleaved rounds.

    Args:
        argv: the command line's arguments; None: ``sys.argv[1:]``.

    Returns:
        The JSON line's figures.
    """
    parser = argparse.ArgumentParser(prog="python -m qe.bench point")
    parser.add_argument("--generations", type=int, default=4, help="per training run; the first is not timed")
    parser.add_argument("--steps", type=int, default=2000, help="calls per timing of the world and forwards")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds; the best counts")
    parser.add_argument("--workers", type=lambda text: [int(w) for w in text.split(",")], default=[1, 2])
    parser.add_argument("--population", type=int, help="in place of the default job's (a quick check)")
    args = parser.parse_args(argv)
    if args.generations < 2:
        parser.error(f"--generations {args.generations}: at least 2 (the first is not timed)")
    torch.set_num_threads(1)
    extra = [] if args.population is None else [f"population={args.population}"]
    k = int(default_task().env.task.batch_size)
    world_step, forwards = parts(k)
    train_best = {w: {"steps_per_s": 0.0} for w in args.workers}
    start = {"help_s": float("inf"), "workers_ready_s": float("inf")}
    us = {"world": float("inf"), **{name: float("inf") for name in forwards}}
    for _ in range(args.rounds):
        for w in args.workers:
            run = training_rate(w, args.generations, extra)
            if run["steps_per_s"] > train_best[w]["steps_per_s"]:
                train_best[w] = run
        fresh = start_up(extra)
        start = {key: min(value, fresh[key]) for key, value in start.items()}
        us["world"] = min(us["world"], best_us(world_step, args.steps))
        for name, fn in forwards.items():
            us[name] = min(us[name], best_us(fn, args.steps))
    result = {"batch": k}
    for w, run in train_best.items():
        result[f"train_{w}w_robot_steps_per_s"] = round(run["steps_per_s"], 1)
        result[f"train_{w}w_s_per_gen"] = round(run["s_per_gen"], 3)
    one = min(args.workers)
    step_us = 1e6 * k / train_best[one]["steps_per_s"]  # one step of the K robots of one worker
    result.update(
        {
            "world_robot_steps_per_s": round(1e6 * k / us["world"], 1),
            f"step_us_train_{one}w": round(step_us, 1),
            "step_us_world": round(us["world"], 1),
            "step_us_policy": round(us["bound_policy"], 1),
            "step_us_rest": round(step_us - us["world"] - us["bound_policy"], 1),
            "forward_us_baddbmm": round(us["baddbmm"], 1),
            "forward_us_read_weights": round(us["read_weights"], 1),
            "policy_vs_best_forward": round(us["bound_policy"] / min(us["bound_policy"], us["baddbmm"]), 3),
            "policy_vs_read_weights": round(us["bound_policy"] / us["read_weights"], 3),
            f"train_{one}w_vs_world": round(train_best[one]["steps_per_s"] / (1e6 * k / us["world"]), 3),
            **{key: round(value, 3) for key, value in start.items()},
        }
    )
    for key, value in result.items():
        print(f"{key:34s} {value}")
    print(json.dumps(result))
    return result
