"""The policy's cost per env step, beside the physics and alone: ``python -m qe.bench policy``.

For the paper's 2 × 256 tanh Ant and Humanoid policies and K slots, four forms of the same K networks:
``BoundPolicy.step`` (what the rollout loop runs: one compiled pass a layer over the K slots' weights
stored in × out, its tanh fused), numpy's stacked ``matmul`` of K row vectors by the same K matrices (one
BLAS product per slot, numpy's tanh; the loop's form before), torch's batched ``baddbmm`` on the same
in × out weights (the form before that), and ``baddbmm`` on weights stored out × in
(``torch.nn.Linear``'s layout, matrix × column vector).
Each is timed alone and between the steps of a real PyBullet world (one policy call, then K env steps of
uniform random actions, as the loop interleaves them), where what counts is the time it adds to the bare
physics: the policy and the physics evict each other's working sets from the core's caches. Best of
``--rounds`` interleaved rounds, µs per env step; a table, then one JSON line.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable

import numpy as np
import threadpoolctl
import torch

from qe.envs.bullet import WalkerEnv
from qe.evaluation.policy import MLPPolicy

ROBOTS = ("ant", "humanoid")


def other_forms(policy: MLPPolicy, params: torch.Tensor, obs: torch.Tensor) -> dict[str, Callable[[], None]]:
    """The forms to compare on preallocated buffers: numpy's stacked ``matmul`` (in × out, row vectors),
    and torch's batched ``baddbmm`` in × out (row vectors) and out × in (the transposed weights, made
    contiguous, on column vectors).

    Args:
        policy: the policies' shape.
        params: the K parameter vectors, (K, num_params).
        obs: the K observations, (K, obs_dim).

    Returns:
        {"matmul", "torch", "out_in": a call that computes the K networks once}.
    """
    k = params.shape[0]
    last = len(policy.layers) - 1
    in_out, out_in, stacked = [], [], []
    for w_off, n_in, n_out, b_off in policy.layers:
        w = params[:, w_off:b_off].reshape(k, n_in, n_out)
        b = params[:, b_off : b_off + n_out]
        in_out.append((w, b.reshape(k, 1, n_out), torch.empty(k, 1, n_out)))
        transposed = w.transpose(1, 2).contiguous()
        out_in.append((transposed, b.reshape(k, n_out, 1).clone(), torch.empty(k, n_out, 1)))
        stacked.append(
            (w.numpy().copy(), b.reshape(k, 1, n_out).numpy().copy(), np.zeros((k, 1, n_out), np.float32))
        )
    row = obs.reshape(k, 1, -1).numpy().copy()

    def matmul() -> None:
        h = row
        for i, (w, b, out) in enumerate(stacked):
            np.matmul(h, w, out=out)
            np.add(out, b, out=out)
            if i < last:
                np.tanh(out, out=out)
            h = out

    def run(layers: list, h: torch.Tensor, rows: bool) -> None:
        for i, (w, b, out) in enumerate(layers):
            if rows:
                torch.baddbmm(b, h, w, out=out)
            else:
                torch.baddbmm(b, w, h, out=out)
            if i < last:
                out.tanh_()
            h = out

    return {
        "matmul": matmul,
        "torch": lambda: run(in_out, obs.reshape(k, 1, -1), True),
        "out_in": lambda: run(out_in, obs.reshape(k, -1, 1), False),
    }


def per_step_us(world: WalkerEnv, forms: dict, k: int, steps: int, rounds: int) -> dict[str, float]:
    """Per form: µs per env step alone, and µs it adds to the bare physics of ``world``
    (``{form}_beside``).

    Args:
        world: the PyBullet world stepped between the calls.
        forms: {name: a call that computes the K networks once}.
        k: the slots K: one call per K env steps.
        steps: env steps per timing.
        rounds: the interleaved rounds, the best of which is kept.

    Returns:
        ``{"physics_us", "<form>_us", "<form>_beside_us"}``.
    """
    act_dim = world.action_space.shape[0]
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, act_dim)).astype(np.float32)
    calls = steps // k

    def timed(policy: Callable[[], None] | None, physics: bool) -> float:
        world.reset(seed=0)
        start = time.perf_counter()
        for call in range(calls):
            if policy is not None:
                policy()
            if physics:
                for a in actions[call * k : (call + 1) * k]:
                    world.step(a)
        return (time.perf_counter() - start) / (calls * k) * 1e6

    best: dict[str, float] = {}
    for _ in range(rounds):
        runs = {"physics": timed(None, True)}
        for name, form in forms.items():
            runs[name] = timed(form, False)
            runs[f"{name}_with_physics"] = timed(form, True)
        for name, value in runs.items():
            best[name] = min(best.get(name, float("inf")), value)
    result = {"physics_us": best["physics"]}
    for name in forms:
        result[f"{name}_us"] = best[name]
        result[f"{name}_beside_us"] = best[f"{name}_with_physics"] - best["physics"]
    return result


def main(argv: list[str] | None = None) -> dict:
    """The benchmark: the four forms for each robot, at ``--slots`` K.

    Args:
        argv: the command line's arguments; None: ``sys.argv[1:]``.

    Returns:
        The JSON line's figures, ``<robot>_<key>`` of ``per_step_us``.
    """
    parser = argparse.ArgumentParser(prog="python -m qe.bench policy")
    parser.add_argument("--slots", type=int, default=1, help="policies computed per call (K)")
    parser.add_argument("--steps", type=int, default=1000, help="env steps per timing")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    k = args.slots
    result: dict[str, float] = {}
    print(f"µs per env step, K={k}: alone / added beside the physics")
    heads = ("compiled (loop)", "numpy matmul", "torch in×out", "torch out×in")
    print(f"{'policy':10s} {'physics':>8s} " + " ".join(f"{h:>16s}" for h in heads))
    for robot in ROBOTS:
        world = WalkerEnv(robot, terminate_on_fall=False, max_steps=10**9)
        obs_dim, act_dim = world.observation_space.shape[0], world.action_space.shape[0]
        policy = MLPPolicy(obs_dim, act_dim, hidden=(256, 256), activation="tanh", output_init_scale=1.0)
        gen = torch.Generator().manual_seed(0)
        params = torch.stack([policy.init_params(gen) for _ in range(k)])
        obs = torch.randn(k, obs_dim, generator=gen)
        bound = policy.bind(k)
        bound.load(np.arange(k), params)
        bound.input[...] = obs.numpy()
        forms = {"bound": bound.step, **other_forms(policy, params, obs)}
        with threadpoolctl.threadpool_limits(1, user_api="blas"):  # one core per worker, as in training
            figures = per_step_us(world, forms, k, args.steps, args.rounds)
        world.close()
        cells = [f"{figures[f'{n}_us']:6.1f} / {figures[f'{n}_beside_us']:6.1f}" for n in forms]
        print(f"{robot:10s} {figures['physics_us']:8.1f} " + " ".join(f"{c:>16s}" for c in cells))
        result.update({f"{robot}_{key}": round(value, 2) for key, value in figures.items()})
    print(json.dumps(result))
    return result
