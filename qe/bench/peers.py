"""This project against EvoTorch on one problem: ``python -m qe.bench peers`` (``pip install -e '.[bench]'``).

The problem, the same for both: the Ant (``qe/Ant-v0`` with falls not ending episodes, so the work is
fixed), ``--steps``-step episodes, the paper's 2 × 256 tanh policy started from the same θ0 with
σ = 0.02 and mirrored sampling, observation normalisation on, ``--population`` offspring per
generation, ``--workers`` processes on as many cores. This project trains ES with ``workers`` ranks;
EvoTorch trains PGPE on ``GymNE`` with that many Ray actors. Rates are env steps per second over the
generations after the first (start-up, Ray's included, left out), in ``--rounds`` interleaved rounds;
the bare rate is ``workers`` processes each stepping the env with uniform random actions. Prints a
table, then one JSON line.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

import numpy as np
import torch
from hydra import compose, initialize_config_module

from qe.bench.throughput import bare_rate
from qe.evaluation.policy import MLPPolicy
from qe.run.launch import train

ENV_ID = "qe/Ant-v0"


def make_ant(**kwargs):
    """The Ant as both frameworks step it (importing ``envs`` registers the id in Ray's actors too).

    Args:
        **kwargs (Any): further ``gymnasium.make`` keyword arguments (``render_mode``).

    Returns:
        (gym.Env): The env.
    """
    import gymnasium as gym

    import qe.envs  # noqa: F401

    return gym.make(ENV_ID, terminate_on_fall=False, **kwargs)


def initial_policy() -> tuple[MLPPolicy, torch.Tensor]:
    """The paper's 2 × 256 tanh policy for the Ant and its θ0 drawn with seed 0, as both frameworks start from
    it.

    Returns:
        (the policy's shape, θ0 (D,)).
    """
    probe = make_ant()
    obs_dim, act_dim = probe.observation_space.shape[0], probe.action_space.shape[0]
    probe.close()
    policy = MLPPolicy(obs_dim, act_dim, hidden=(256, 256), activation="tanh", output_init_scale=1.0)
    return policy, policy.init_params(torch.Generator().manual_seed(0))


def torch_layout(policy: MLPPolicy, theta: torch.Tensor) -> torch.Tensor:
    """θ in ``torch.nn.Linear``'s order (each layer's out × in weight, then its bias), as EvoTorch's
    network flattens its parameters; this project stores each W in × out.

    Args:
        policy: the policy's shape.
        theta: θ in this project's layout, (D,).

    Returns:
        θ in ``torch.nn.Linear``'s layout, (D,).
    """
    parts = []
    for w_off, n_in, n_out, b_off in policy.layers:
        parts += [theta[w_off:b_off].reshape(n_in, n_out).T.reshape(-1), theta[b_off : b_off + n_out]]
    return torch.cat(parts)


def ours_rate(args) -> float:
    """This project's ES: env steps/s over the generations after the first.

    Args:
        args (argparse.Namespace): the parsed command line (``--workers``, ``--population``,
            ``--generations``, ``--steps``).

    Returns:
        The rate.
    """
    torch.set_num_threads(1)
    overrides = [
        "objective=es", "env=ant", f"workers={args.workers}", f"population={args.population}",
        f"generations={args.generations}", "center_episodes=1", "progress=false", "output.histogram=false",
        "logger=local", "sigma=0.02", f"env.task.max_steps={args.steps}",
        "+env.task.make_env.terminate_on_fall=false",
    ]  # fmt: skip
    with initialize_config_module("qe.conf", version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    with tempfile.TemporaryDirectory() as run_dir:
        rows = train(cfg, run_dir).outputs.read_metrics()
    return (rows[-1]["env_steps"] - rows[0]["env_steps"]) / (rows[-1]["wall_s"] - rows[0]["wall_s"])


def evotorch_rate(args) -> float:
    """EvoTorch's PGPE on ``GymNE`` with ``workers`` Ray actors: env steps/s after the first generation.

    Args:
        args (argparse.Namespace): the parsed command line (``--workers``, ``--population``,
            ``--generations``, ``--steps``).

    Returns:
        The rate.
    """
    import ray
    from evotorch.algorithms import PGPE
    from evotorch.neuroevolution import GymNE

    torch.set_num_threads(1)
    policy, theta = initial_policy()
    problem = GymNE(
        env=make_ant,
        network="Linear(obs_length, 256) >> Tanh() >> Linear(256, 256) >> Tanh() >> Linear(256, act_length)",
        observation_normalization=True,
        episode_length=args.steps,
        num_actors=args.workers,
    )
    searcher = PGPE(
        problem,
        popsize=args.population,
        center_learning_rate=0.01,
        stdev_learning_rate=0.0,
        stdev_init=0.02,
        optimizer="adam",
        ranking_method="centered",
        center_init=torch_layout(policy, theta),
        symmetric=True,
    )
    try:
        searcher.step()
        start, t0 = searcher.status["total_interaction_count"], time.perf_counter()
        for _ in range(args.generations - 1):
            searcher.step()
        rate = (searcher.status["total_interaction_count"] - start) / (time.perf_counter() - t0)
    finally:
        problem.kill_actors()
        ray.shutdown()
    return rate


def main(argv: list[str] | None = None) -> dict:
    """The benchmark: ``--rounds`` interleaved rounds of both trainings, and the bare rate.

    Args:
        argv: the command line's arguments; None: ``sys.argv[1:]``.

    Returns:
        The JSON line's figures: each best rate, their ratios and every round's rates.

    Raises:
        SystemExit: EvoTorch is not installed.
    """
    parser = argparse.ArgumentParser(prog="python -m qe.bench peers")
    parser.add_argument("--population", type=int, default=64)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--steps", type=int, default=1000, help="env steps per episode")
    parser.add_argument("--generations", type=int, default=3, help="per round; the first is not timed")
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args(argv)
    try:
        import evotorch  # noqa: F401
    except ImportError:
        raise SystemExit("error: the peers benchmark needs EvoTorch: pip install -e '.[bench]'") from None
    rates: dict[str, list[float]] = {"ours": [], "evotorch": []}
    for _ in range(args.rounds):
        rates["ours"].append(ours_rate(args))
        rates["evotorch"].append(evotorch_rate(args))
    rng = np.random.default_rng(0)
    episodes = [(seed, rng.uniform(-1, 1, (args.steps, 8))) for seed in range(4)]
    bare = bare_rate("ant", args.workers, episodes)
    best = {name: max(values) for name, values in rates.items()}
    result = {
        "ours_steps_per_s": round(best["ours"], 1),
        "evotorch_steps_per_s": round(best["evotorch"], 1),
        "bare_steps_per_s": round(bare, 1),
        "ratio_vs_evotorch": round(best["ours"] / best["evotorch"], 3),
        "ours_vs_bare": round(best["ours"] / bare, 3),
        "evotorch_vs_bare": round(best["evotorch"] / bare, 3),
        "rounds_ours": [round(r, 1) for r in rates["ours"]],
        "rounds_evotorch": [round(r, 1) for r in rates["evotorch"]],
        "population": args.population,
        "workers": args.workers,
        "episode_steps": args.steps,
    }
    for key, value in result.items():
        print(f"{key:24s} {value}")
    print(json.dumps(result))
    return result
