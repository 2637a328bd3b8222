"""The MuJoCo Warp benchmark's output (not its speed; skipped where mujoco_warp is absent)."""

import json

import pytest

pytest.importorskip("mujoco_warp")

from qe.bench.gpu import main as bench_gpu  # noqa: E402


def test_gpu_benchmark_prints_rates_and_their_ratio_as_json(capsys):
    results = bench_gpu(["--worlds", "2", "--robots", "ant", "--steps", "3", "--rounds", "1"])
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == results
    assert results["device"] == "cpu" and set(results) == {"device", "ant"}
    figures = results["ant"]["2"]
    assert set(figures) == {"bare_steps_per_s", "training_steps_per_s", "ratio"}
    assert all(isinstance(v, float) and v > 0 for v in figures.values())
