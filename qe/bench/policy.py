"""Batched policy cost: ``python -m qe.bench policy``.

Times ``MLPPolicy.forward`` (weights stored in × out, row-vector × matrix per offspring) against the same
networks with weights stored out × in (matrix × column vector, the layout of ``torch.nn.Linear``), for K
offspring on the paper's 2 × 256 Ant and Humanoid policies, in one run. Between calls a 16 MiB buffer
is touched, as the physics does in a rollout, so weights come from memory rather than cache.
"""

from __future__ import annotations

import argparse
import json
import time

import torch

from qe.policy import MLPPolicy


def out_in_forward(policy: MLPPolicy, params: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
    """The same MLP with each W read as out × in (matrix × column vector)."""
    h = obs.unsqueeze(-1)
    last = len(policy.layers) - 1
    for i, (w_off, n_in, n_out, b_off) in enumerate(policy.layers):
        w = params[:, w_off:b_off].reshape(-1, n_out, n_in)
        h = torch.baddbmm(params[:, b_off : b_off + n_out].unsqueeze(-1), w, h)
        if i < last:
            h = torch.tanh(h)
    return h.squeeze(-1)


def us_per_env_step(fn, params: torch.Tensor, obs: torch.Tensor, calls: int, rounds: int = 5) -> float:
    flush = torch.zeros(4 * 1024 * 1024)
    best = float("inf")
    for _ in range(rounds):
        total = 0.0
        for _ in range(calls):
            flush.add_(1.0)
            t0 = time.perf_counter()
            fn(params, obs)
            total += time.perf_counter() - t0
        best = min(best, total / calls / params.shape[0] * 1e6)
    return best


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m qe.bench policy")
    parser.add_argument("--slots", type=int, default=16, help="offspring stepped together (K)")
    parser.add_argument("--calls", type=int, default=50)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    result = {}
    print(
        f"{'policy':10s} {'in×out µs':>10s} {'out×in µs':>10s} {'ratio':>7s}   (per env step, K={args.slots})"
    )
    for name, (obs_dim, act_dim) in {"ant": (28, 8), "humanoid": (44, 17)}.items():
        policy = MLPPolicy(obs_dim, act_dim)
        gen = torch.Generator().manual_seed(0)
        params = torch.stack([policy.init_params(gen) for _ in range(args.slots)])
        obs = torch.randn(args.slots, obs_dim)
        new = us_per_env_step(policy.forward, params, obs, args.calls)
        old = us_per_env_step(lambda p, o, pol=policy: out_in_forward(pol, p, o), params, obs, args.calls)
        print(f"{name:10s} {new:10.1f} {old:10.1f} {old / new:7.2f}")
        result[f"{name}_us"] = round(new, 2)
        result[f"{name}_out_in_us"] = round(old, 2)
        result[f"{name}_speedup"] = round(old / new, 3)
    print(json.dumps(result))
    return result
