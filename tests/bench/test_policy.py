"""The policy benchmark's output (not its speed)."""

import json
import math


def test_policy_benchmark_times_every_form_alone_and_beside_the_physics(capsys):
    from qe.bench.policy import main as bench_policy

    results = bench_policy(["--slots", "2", "--steps", "20", "--rounds", "1"])
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == results
    for robot in ("ant", "humanoid"):
        assert results[f"{robot}_physics_us"] > 0
        for form in ("bound", "matmul", "torch", "out_in"):
            assert results[f"{robot}_{form}_us"] > 0
            assert math.isfinite(results[f"{robot}_{form}_beside_us"])  # a difference: noise may make it < 0
