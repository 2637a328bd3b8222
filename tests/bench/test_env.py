"""The env benchmark's output (not its speed)."""

import json

from qe.bench.env import main as bench_env
from tests.bench.rates import assert_ratio_of_rounded_rates


def test_env_benchmark_prints_a_table_and_a_json_line(capsys):
    results = bench_env(["--steps", "50", "--rounds", "1", "--resets", "5", "--envs", "qe/Ant-v0"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert json.loads(lines[-1]) == results
    r = results["qe/Ant-v0"]
    for key in (
        "bare_steps_per_s",
        "env_steps_per_s",
        "torchrl_steps_per_s",
        "ratio_env",
        "ratio_torchrl",
        "reset_ms",
    ):
        assert r[key] > 0
    assert_ratio_of_rounded_rates(r["ratio_env"], r["env_steps_per_s"], r["bare_steps_per_s"])
