"""The render command on a real run, and the env benchmark's output format (not its speed)."""

import json
import math
import subprocess
import sys

import pytest
import torch
from PIL import Image

from qe.bench.env import main as bench_env
from tests.analysis.test_trust import plant
from tests.conftest import FAST, ROOT, run_cli


def assert_ratio_of_rounded_rates(ratio: float, num: float, den: float) -> None:
    """The benchmarks print rates rounded to 0.1 and ratios, rounded to 1e-3, of the unrounded rates.

    So `ratio` equals num/den up to the ratio's own rounding plus what rounding each rate by at most 0.05
    moves num/den (relatively 0.05/num + 0.05/den to first order; 1% more covers the higher orders). That is
    large when a rate is small: CI once timed EvoTorch at a few steps per second on the tiny problem below.
    """
    rounding = 1.01 * (num / den) * (0.05 / num + 0.05 / den)
    assert ratio == pytest.approx(num / den, abs=5e-4 + rounding)


def test_render_writes_a_gif_of_the_centre_policy(tmp_path):
    run_dir = tmp_path / "ant"
    out = run_cli(
        "env=deceptive_ant",
        *FAST,
        "population=4",
        "generations=1",
        "center_episodes=1",
        f"hydra.run.dir={run_dir}",
    )
    assert out.returncode == 0, out.stderr
    marker = tmp_path / "MARKER"  # a shared run's config is data: render reads plain values from it
    plant(run_dir, "env.task.make_env.extra", marker)
    plant(run_dir, "env.task.policy.extra", marker)
    res = render(run_dir, "--max-steps", "40", "--frame-every", "10")
    assert res.returncode == 0, res.stderr
    assert not marker.exists()
    gif = Image.open(run_dir / "policy.gif")
    assert gif.n_frames >= 3 and gif.size == (480, 360)
    frame = Image.open(run_dir / "policy.png").convert("L")
    lo, hi = frame.getextrema()
    assert hi - lo > 50  # a real picture, not a blank frame


def render(*args):
    cmd = [sys.executable, "-m", "qe.analysis.render", *map(str, args)]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_render_makes_no_env_whose_id_is_not_registered(tmp_path):
    out = run_cli("env=gym", *FAST, "generations=1", f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr
    config = tmp_path / ".hydra" / "config.yaml"
    config.write_text(config.read_text().replace("id: qe/DeceptivePoint-v0", "id: antigravity:Fly-v0"))
    res = render(tmp_path)
    assert res.returncode == 2
    assert res.stderr.strip() == (
        "error: env.id='antigravity:Fly-v0' is not a gymnasium id registered here, so it is not made from a "
        "run directory (an id naming a module imports it); if you trust it, pass --trust antigravity:Fly-v0"
    )


def test_render_refuses_a_run_without_a_checkpoint(tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "qe.analysis.render", str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode != 0 and "no checkpoint" in res.stderr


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


def test_throughput_benchmark_reports_every_figure(capsys):
    from qe.bench.throughput import main as bench_throughput

    args = ["--robots", "ant", "--episodes", "4", "--steps", "100", "--generations", "2", "--rounds", "1"]
    args += ["--sweep", "2"]
    results = bench_throughput(args)
    lines = capsys.readouterr().out.strip().splitlines()
    assert json.loads(lines[-1]) == results
    required = ("ratio_1w", "scaling_2w", "update_s_paper", "peak_rss_mib", "bytes_per_gen_p10000")
    per_robot = ("ant_ratio_1w_batch_2", "ant_bytes_per_gen", "ant_bare_1core_k_worlds_steps_per_s")
    for key in (*required, *per_robot):
        assert results[key] > 0
    assert results["ant_batch"] in (1, 2, 4, 8)  # batch_size auto chose one of walker.yaml's auto_sizes
    assert results["ratio_1w"] == results["ant_ratio_1w"]
    assert results["scaling_2w"] == results["ant_scaling_2w"]
    assert 0 < results["ant_eval_balance_2w"] <= 1
    train = results["ant_train_1w_steps_per_s"]
    assert_ratio_of_rounded_rates(results["ant_ratio_1w"], train, results["ant_bare_1core_steps_per_s"])
    bare_worlds = results["ant_bare_1core_k_worlds_steps_per_s"]
    assert_ratio_of_rounded_rates(results["ant_ratio_1w_vs_k_worlds"], train, bare_worlds)


def test_throughput_benchmark_refuses_a_single_generation(capsys):
    from qe.bench.throughput import main as bench_throughput

    with pytest.raises(SystemExit) as exit_:
        bench_throughput(["--generations", "1"])
    assert exit_.value.code == 2 and "--generations 1: at least 2" in capsys.readouterr().err


def test_novelty_benchmark_checks_agreement_and_prints_both_timings(capsys):
    from qe.bench.novelty import main as bench_novelty

    results = bench_novelty(["--population", "500", "--archives", "50,2000", "--rounds", "1", "--dim", "3"])
    for n in (50, 2000):
        assert results[f"kdtree_s_{n}"] > 0 and results[f"torch_s_{n}"] > 0 and results[f"speedup_{n}"] > 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert json.loads(last) == results


def test_peers_benchmark_times_both_frameworks_on_one_problem(capsys):
    pytest.importorskip("evotorch", reason="the peers benchmark's extra: pip install -e '.[bench]'")
    from qe.bench.peers import main as bench_peers

    args = ["--population", "8", "--steps", "40", "--generations", "2", "--rounds", "1"]
    results = bench_peers(args)
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == results
    for key in ("ours_steps_per_s", "evotorch_steps_per_s", "bare_steps_per_s"):
        assert results[key] > 0
    ours, theirs = results["ours_steps_per_s"], results["evotorch_steps_per_s"]
    assert_ratio_of_rounded_rates(results["ratio_vs_evotorch"], ours, theirs)


def test_policy_benchmark_times_every_form_alone_and_beside_the_physics(capsys):
    from qe.bench.policy import main as bench_policy

    results = bench_policy(["--slots", "2", "--steps", "20", "--rounds", "1"])
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == results
    for robot in ("ant", "humanoid"):
        assert results[f"{robot}_physics_us"] > 0
        for form in ("numpy", "torch", "out_in"):
            assert results[f"{robot}_{form}_us"] > 0
            assert math.isfinite(results[f"{robot}_{form}_beside_us"])  # a difference: noise may make it < 0


def test_torch_layout_is_torch_linears_parameter_order():
    from qe.bench.peers import torch_layout
    from qe.evaluation.policy import MLPPolicy

    pol = MLPPolicy(5, 3, hidden=(4,), activation="tanh", output_init_scale=1.0)
    theta = pol.init_params(torch.Generator().manual_seed(0))
    net = torch.nn.Sequential(torch.nn.Linear(5, 4), torch.nn.Tanh(), torch.nn.Linear(4, 3))
    torch.nn.utils.vector_to_parameters(torch_layout(pol, theta), net.parameters())
    obs = torch.randn(2, 5)
    assert torch.allclose(net(obs), pol(theta.expand(2, -1), obs), atol=1e-6)
