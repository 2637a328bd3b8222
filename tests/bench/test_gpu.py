"""The MuJoCo Warp benchmark's output (not its speed; skipped where mujoco_warp is absent)."""

import json

import pytest

pytest.importorskip("mujoco_warp")

from qe.bench.gpu import main as bench_gpu  # noqa: E402
from qe.bench.gpu import policy_forms  # noqa: E402
from qe.evaluation.policy import MLPPolicy  # noqa: E402


def test_gpu_benchmark_prints_rates_their_ratio_and_the_policy_forms_as_json(capsys):
    results = bench_gpu(["--worlds", "2", "--robots", "ant", "--steps", "3", "--rounds", "1"])
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == results
    assert results["device"] == "cpu" and set(results) == {"device", "ant"}
    figures = results["ant"]["2"]
    assert set(figures) == {"bare_steps_per_s", "training_steps_per_s", "ratio", "policy_forms"}
    assert all(isinstance(figures[k], float) and figures[k] > 0 for k in set(figures) - {"policy_forms"})
    forms = figures["policy_forms"]
    assert forms["materialised_us"] > 0 and forms["paired_us"] > 0 and forms["paired_vs_materialised"] > 0


def test_the_two_policy_forms_compute_the_same_actions():
    forms = policy_forms(MLPPolicy(7, 3, hidden=(16, 16)), 6, "cpu", rounds=1)
    assert forms["max_abs_difference"] < 1e-5  # the same networks; float32 sums in another order


def test_a_generation_reports_its_time_and_no_peak_memory_on_the_cpu(capsys):
    small = ["--worlds", "2", "--robots", "ant", "--steps", "2", "--rounds", "1"]
    generation = ["--generation", "--population", "3", "--generation-worlds", "2", "--generation-steps", "2"]
    results = bench_gpu([*small, *generation])
    assert results["generation"]["population"] == 3 and results["generation"]["seconds"] > 0
    assert results["generation"]["peak_memory_bytes"] is None
    assert results["generation"]["cpu_path_seconds_one_core"] > 0  # the same work on C MuJoCo, for scale
