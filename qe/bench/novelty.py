"""Novelty at paper scale: ``python -m qe.bench novelty``.

Times ``qe.objectives.Novelty`` (scipy's exact k-d tree) against plain torch (``torch.cdist`` in chunks of
2,048 queries, then ``topk``) on the same P BCs against archives of N entries, k = 10, one core, in one run;
checks that both give the same novelty. Prints a table, then one JSON line.
"""

from __future__ import annotations

import argparse
import json
import time

import torch

from qe.objectives import Novelty


def torch_novelty(bc: torch.Tensor, archive: torch.Tensor, k: int, chunk: int = 2048) -> torch.Tensor:
    """Mean distance to the k nearest archive entries, by brute force in torch.

    Args:
        bc: the BCs, (P, d).
        archive: the archive, (N, d).
        k: the nearest entries averaged (at most N are).
        chunk: queries per ``torch.cdist`` call.

    Returns:
        A float64 tensor (P,).
    """
    out = torch.empty(bc.shape[0], dtype=torch.float64)
    k = min(k, archive.shape[0])
    for i in range(0, bc.shape[0], chunk):
        dist = torch.cdist(bc[i : i + chunk], archive)
        out[i : i + chunk] = dist.topk(k, dim=1, largest=False).values.mean(dim=1)
    return out


def best_time(fn, rounds: int) -> float:
    """The fastest of ``rounds`` calls of ``fn``, in seconds.

    Args:
        fn (Callable[[], object]): what is timed, called without arguments.
        rounds: how many calls.

    Returns:
        The best time, in seconds.
    """
    best = float("inf")
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv: list[str] | None = None) -> dict:
    """The benchmark: ``--population`` BCs against archives of each of ``--archives`` sizes, checked and
    timed.

    Args:
        argv: the command line's arguments; None: ``sys.argv[1:]``.

    Returns:
        The JSON line's figures: per archive size, each method's seconds and the speed-up.

    Raises:
        SystemExit: the two novelties differ.
    """
    parser = argparse.ArgumentParser(prog="python -m qe.bench novelty")
    parser.add_argument("--population", type=int, default=10_000)
    parser.add_argument("--archives", type=str, default="10000,100000", help="archive sizes N")
    parser.add_argument("--dim", type=int, default=2, help="BC dimension d")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    gen = torch.Generator().manual_seed(0)
    bc = torch.randn(args.population, args.dim, generator=gen, dtype=torch.float64)
    result: dict = {"population": args.population, "dim": args.dim}
    print(
        f"{'archive N':>10s} {'k-d tree s':>11s} {'torch s':>9s} {'ratio':>7s}   (P={args.population}, k=10)"
    )
    for n in [int(x) for x in args.archives.split(",")]:
        archive = torch.randn(n, args.dim, generator=gen, dtype=torch.float64)
        novelty = Novelty(k=10, archive_add="none", distance="plain")
        novelty.add(archive)
        ours = novelty(fitness=bc[:, 0], bc=bc)
        ref = torch_novelty(bc, archive, 10)
        if not torch.allclose(ours, ref, atol=1e-9):
            raise SystemExit(f"novelty differs from the brute force by {float((ours - ref).abs().max())}")
        tree_s = best_time(lambda nov=novelty: nov(fitness=bc[:, 0], bc=bc), args.rounds)
        torch_s = best_time(lambda a=archive: torch_novelty(bc, a, 10), args.rounds)
        print(f"{n:10d} {tree_s:11.3f} {torch_s:9.3f} {torch_s / tree_s:7.1f}")
        result[f"kdtree_s_{n}"] = round(tree_s, 4)
        result[f"torch_s_{n}"] = round(torch_s, 4)
        result[f"speedup_{n}"] = round(torch_s / tree_s, 2)
    print(json.dumps(result))
    return result
