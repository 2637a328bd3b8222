"""``python -m qe.bench <name>``: run one benchmark (``env``, ``novelty``, ``peers``, ``policy``,
``portable`` or ``throughput``)."""

from __future__ import annotations

import argparse

from . import env as env_bench
from . import novelty, peers, policy, portable, throughput

BENCHES = {
    "env": env_bench.main,
    "novelty": novelty.main,
    "peers": peers.main,
    "policy": policy.main,
    "portable": portable.main,
    "throughput": throughput.main,
}


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m qe.bench", description=__doc__)
    parser.add_argument("name", choices=sorted(BENCHES))
    args, rest = parser.parse_known_args()
    BENCHES[args.name](rest)


if __name__ == "__main__":
    main()
