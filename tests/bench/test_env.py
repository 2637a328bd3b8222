"""The env benchmark's output (not its speed)."""

import importlib.util
import json

import pytest

from qe.bench.env import main as bench_env
from qe.envs.bullet.walker import TIMESTEP
from tests.bench.rates import assert_ratio_of_rounded_rates


@pytest.mark.parametrize(
    "env_id, dt",
    [
        ("qe/Ant-v0", TIMESTEP),
        pytest.param(
            "qe/MujocoAnt-v0", 0.05,
            marks=pytest.mark.skipif(importlib.util.find_spec("mujoco") is None, reason="no [mujoco] extra"),
        ),
    ],
)  # fmt: skip
def test_env_benchmark_prints_a_table_and_a_json_line(capsys, env_id, dt):
    results = bench_env(["--steps", "50", "--rounds", "1", "--resets", "5", "--envs", env_id])
    lines = capsys.readouterr().out.strip().splitlines()
    assert json.loads(lines[-1]) == results
    r = results[env_id]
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
    assert abs(r["sim_s_per_s"] - r["env_steps_per_s"] * dt) <= 0.06  # both rounded
