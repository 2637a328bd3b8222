"""The throughput benchmark's output (not its speed)."""

import importlib.util
import json

import pytest

from tests.bench.rates import assert_ratio_of_rounded_rates


@pytest.mark.slow  # a whole benchmark run; measuring the figures runs it too
def test_throughput_benchmark_reports_every_figure(capsys):
    from qe.bench.throughput import main as bench_throughput

    robots = ["ant", "mujoco_ant"] if importlib.util.find_spec("mujoco") else ["ant"]
    args = ["--robots", ",".join(robots), "--episodes", "4", "--steps", "100", "--generations", "2"]
    args += ["--rounds", "1", "--sweep", "2"]
    results = bench_throughput(args)
    lines = capsys.readouterr().out.strip().splitlines()
    assert json.loads(lines[-1]) == results
    required = ("ratio_1w", "scaling_2w", "update_s_paper", "peak_rss_mib", "bytes_per_gen_p10000")
    per_robot = ("ant_ratio_1w_batch_2", "ant_bytes_per_gen", "ant_bare_1core_k_worlds_steps_per_s")
    for key in (*required, *per_robot):
        assert results[key] > 0
    assert results["ant_batch"] in (1, 2, 4, 8)  # batch_size auto chose one of walker.yaml's auto_sizes
    assert results["ratio_1w"] == min(results[f"{robot}_ratio_1w"] for robot in robots)
    assert results["scaling_2w"] == min(results[f"{robot}_scaling_2w"] for robot in robots)
    assert 0 < results["ant_eval_balance_2w"] <= 1
    train = results["ant_train_1w_steps_per_s"]
    assert_ratio_of_rounded_rates(results["ant_ratio_1w"], train, results["ant_bare_1core_steps_per_s"])
    bare_worlds = results["ant_bare_1core_k_worlds_steps_per_s"]
    assert_ratio_of_rounded_rates(results["ant_ratio_1w_vs_k_worlds"], train, bare_worlds)
    for robot in robots[1:]:  # the MuJoCo Ant against bare mj_step
        train, bare_1 = (results[f"{robot}_{key}_steps_per_s"] for key in ("train_1w", "bare_1core"))
        assert_ratio_of_rounded_rates(results[f"{robot}_ratio_1w"], train, bare_1)
        assert results[f"{robot}_train_1w_us_per_step"] == pytest.approx(1e6 / train, abs=0.1)
        assert results[f"{robot}_bare_1core_us_per_step"] == pytest.approx(1e6 / bare_1, abs=0.1)
        assert results[f"{robot}_null_physics_us_per_step"] > 0
    if len(robots) > 1:  # the no-op physics was the null-physics run's alone
        import mujoco

        assert mujoco.mj_step.__module__ == "mujoco._functions"


def test_throughput_benchmark_refuses_a_single_generation(capsys):
    from qe.bench.throughput import main as bench_throughput

    with pytest.raises(SystemExit) as exit_:
        bench_throughput(["--generations", "1"])
    assert exit_.value.code == 2 and "--generations 1: at least 2" in capsys.readouterr().err


def test_the_mujoco_robots_bare_loop_is_the_envs_physics():
    pytest.importorskip("mujoco")
    import numpy as np

    from qe.bench.throughput import BareMujoco
    from qe.envs.mujoco import MujocoTask

    actions = np.random.default_rng(0).uniform(-1.5, 1.5, (40, 8))  # beyond the range: both clamp
    env, bare = MujocoTask("ant", terminate_when_unhealthy=False), BareMujoco("mujoco_ant")
    env.reset(seed=5)
    bare.reset(seed=5)
    for a in actions:
        env.step(a)
        bare.step(a)
    assert np.array_equal(env.unwrapped.data.qpos, bare._data.qpos)
