"""The novelty benchmark's output (not its speed)."""

import json


def test_novelty_benchmark_checks_agreement_and_prints_both_timings(capsys):
    from qe.bench.novelty import main as bench_novelty

    results = bench_novelty(["--population", "500", "--archives", "50,2000", "--rounds", "1", "--dim", "3"])
    for n in (50, 2000):
        assert results[f"kdtree_s_{n}"] > 0 and results[f"torch_s_{n}"] > 0 and results[f"speedup_{n}"] > 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert json.loads(last) == results
