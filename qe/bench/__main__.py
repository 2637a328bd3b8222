"""``python -m qe.bench <name>``: run one benchmark (``env``, ``gpu``, ``novelty``, ``peers``,
``policy``, ``point``, ``portable`` or ``throughput``)."""

from __future__ import annotations

import argparse
import sys

from . import env as env_bench
from . import gpu, novelty, peers, point, policy, portable, throughput

BENCHES = {
    "env": env_bench.main,
    "gpu": gpu.main,
    "novelty": novelty.main,
    "peers": peers.main,
    "point": point.main,
    "policy": policy.main,
    "portable": portable.main,
    "throughput": throughput.main,
}


def main(argv: list[str] | None = None) -> None:
    """The benchmark named first, given the rest of the arguments (its own ``--help`` included)."""
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="python -m qe.bench", description=__doc__, add_help=False)
    parser.add_argument("name", nargs="?", choices=sorted(BENCHES))
    if argv[:1] in (["-h"], ["--help"]):
        parser.print_help()
        raise SystemExit(0)
    args, _ = parser.parse_known_args(argv[:1])
    if args.name is None:
        parser.error(f"name a benchmark: one of {', '.join(sorted(BENCHES))}")
    BENCHES[args.name](argv[1:])


if __name__ == "__main__":
    main()
