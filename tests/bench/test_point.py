"""The point-robot benchmark's output (not its speed)."""

import json

import pytest

from tests.bench.rates import assert_ratio_of_rounded_rates


def test_point_benchmark_reports_every_figure(capsys):
    from qe.bench.point import main as bench_point

    results = bench_point(["--generations", "2", "--rounds", "1", "--steps", "20", "--population", "40"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert json.loads(lines[-1]) == results
    assert results["batch"] == 503  # the default job's robots per worker
    for key in ("train_1w_robot_steps_per_s", "train_2w_robot_steps_per_s", "world_robot_steps_per_s"):
        assert results[key] > 0
    for key in ("step_us_world", "step_us_policy", "forward_us_baddbmm", "forward_us_read_weights"):
        assert results[key] > 0
    assert results["help_s"] > 0 and results["workers_ready_s"] > 0
    parts = results["step_us_world"] + results["step_us_policy"] + results["step_us_rest"]
    assert parts == pytest.approx(results["step_us_train_1w"], abs=0.2)
    assert results["policy_vs_best_forward"] >= 1.0
    train, world = results["train_1w_robot_steps_per_s"], results["world_robot_steps_per_s"]
    assert_ratio_of_rounded_rates(results["train_1w_vs_world"], train, world)


def test_point_benchmark_refuses_a_single_generation(capsys):
    from qe.bench.point import main as bench_point

    with pytest.raises(SystemExit) as exit_:
        bench_point(["--generations", "1"])
    assert exit_.value.code == 2 and "--generations 1: at least 2" in capsys.readouterr().err
