"""Small real runs: every method on every point variant, reproducibility, outputs, the CLI."""

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

from qe.run.cli import hydra_quoted
from qe.run.launch import train
from qe.run.outputs import read_checkpoint
from qe.run.trainer import TIMING_KEYS
from qe.seeding import INIT_STREAM, generator
from tests.conftest import FAST, OTHER_METHODS, POINT_ENVS, POINT_FAST, ROOT, refuse_in_process, run_cli
from tests.run.loggers.test_wandb import fill

REQUIRED = {
    "generation",
    "fitness_mean",
    "fitness_max",
    "evolvability",
    "bc_mean",
    "center_fitness",
    "env_steps",
    "wall_s",
    "steps_per_s",
}


def strip_timing(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in rows]


@pytest.mark.parametrize("env", POINT_ENVS)
@pytest.mark.parametrize("objective", OTHER_METHODS)
def test_each_method_runs_on_each_point_variant(compose_cfg, tmp_path, objective, env):
    cfg = compose_cfg(f"objective={objective}", f"env={env}", *POINT_FAST, "output.histogram=false")
    trainer = train(cfg, str(tmp_path))
    rows = trainer.outputs.read_metrics()
    assert [r["generation"] for r in rows] == [0, 1, 2]
    for r in rows:
        assert REQUIRED <= set(r)
        assert all(math.isfinite(v) for v in r.values() if isinstance(v, float))
    assert ("escaped_frac" in rows[-1]) == (env == "deceptive_point")
    assert rows[-1]["env_steps"] == 3 * (64 + 2) * trainer.task.max_steps
    theta0 = trainer.task.init_params(generator(0, 0, INIT_STREAM))  # the run's actual θ0 (seed 0)
    assert not torch.equal(trainer.strategy.center, theta0)


def test_same_seed_same_metrics_other_seed_other_metrics(compose_cfg, tmp_path):
    def once(name, seed):
        cfg = compose_cfg(
            "objective=quality_evolvability", *POINT_FAST, f"seed={seed}", "output.histogram=false"
        )
        t = train(cfg, str(tmp_path / name))
        return strip_timing(t.outputs.read_metrics()), t.strategy.center.clone()

    (m1, c1), (m2, c2), (m3, c3) = once("a", 0), once("b", 0), once("c", 1)
    assert m1 == m2 and torch.equal(c1, c2)
    assert m1 != m3 and not torch.equal(c1, c3)


def test_resume_continues_exactly(compose_cfg, tmp_path):
    full = train(
        compose_cfg("objective=es", *FAST, "generations=4", "output.histogram=false"), str(tmp_path / "full")
    )
    part_dir = str(tmp_path / "part")
    train(compose_cfg("objective=es", *FAST, "generations=2", "output.histogram=false"), part_dir)
    resumed = train(
        compose_cfg("objective=es", *FAST, "generations=4", "resume=true", "output.histogram=false"), part_dir
    )
    assert strip_timing(resumed.outputs.read_metrics()) == strip_timing(full.outputs.read_metrics())
    assert torch.equal(resumed.strategy.center, full.strategy.center)


def test_cli_writes_every_output(tmp_path):
    run_dir = tmp_path / "run"
    out = run_cli(*FAST, "generations=3", f"hydra.run.dir={run_dir}")
    assert out.returncode == 0, out.stderr
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    assert len(rows) == 3 and "escaped_frac" in rows[0]
    assert (run_dir / "checkpoint.pt").exists() and (run_dir / ".hydra" / "config.yaml").exists()
    assert sorted(p.name for p in (run_dir / "population").iterdir()) == ["gen_00000.npz", "gen_00002.npz"]
    last = np.load(run_dir / "population" / "gen_00002.npz")
    assert last["fitness"].shape == (64,) and last["bc"].shape == (64, 2) and last["escaped"].shape == (64,)
    assert np.allclose(last["fitness"].mean(), rows[-1]["fitness_mean"])
    png = (run_dir / "final_positions.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    state = read_checkpoint(run_dir / "checkpoint.pt")
    assert (
        state["generation"] == 3
        and "exp_avg" in str(state["strategy"]["optimizer"])
        and "obs_norm" in state["task"]
    )


def test_function_task_from_the_command_line_improves_fitness(tmp_path):
    run_dir = tmp_path / "fn"
    out = run_cli(
        "objective=es",
        "env=function",
        "env.fn=qe.envs.functions:sphere",
        "env.dim=5",
        "env.init_std=2",
        "population=200",
        "generations=60",
        "sigma=0.1",
        "optimizer.lr=0.05",
        "progress=false",
        "noise.size=100000",
        f"hydra.run.dir={run_dir}",
    )
    assert out.returncode == 0, out.stderr
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    assert rows[-1]["center_fitness"] > 0.2 * rows[0]["center_fitness"]  # −‖θ − 1‖² shrinks towards 0
    assert rows[-1]["center_fitness"] > rows[0]["center_fitness"]


@pytest.mark.parametrize(
    "override, message",
    [
        ("population=7", "population=7 is not allowed with mirrored sampling; it must be even"),
        ("sigma=0", "sigma=0 is not allowed; it must be a finite number > 0"),
        ("optimizer.lr=-1", "optimizer: Invalid learning rate: -1"),
        ("env.fn=nowhere.module:fn", "cannot import module 'nowhere.module'"),
        ("env.task.extra_keys=[escaped,distance]", "it must be among the env's reports: ['escaped']"),
        ("env.fn=tests.faults:wrong_fitness_shape", "returned fitness of shape (2, 1), expected (2,)"),
        ("env.fn=tests.faults:no_bc", "must return a dict with 'fitness' and 'bc'"),
        ("objective=quality", "unknown objective 'quality'; choose one of ['entropy_evolvability', 'es',"),
        ("objective=es,nope", "unknown objective 'nope'"),
        ("env=walker", "unknown env 'walker'; choose one of ['ant', 'deceptive_ant',"),
        ("logger=tensorboard", "unknown logger 'tensorboard'; choose one of ['local', 'wandb']"),
        (
            "objective.ranker._target_=qe.algorithm.rankers.Borda",
            "objective.ranker._target_='qe.algorithm.rankers.Borda' cannot",
        ),
        (
            "objective.ranker._target_=qe.algorithm.rankers.Borda",
            "classes here: ['qe.algorithm.rankers.AdaptiveWeightedRanker', 'qe.algorithm.rankers.NSGA2Ra",
        ),
        ("~objective.objectives.evolvability", "NSGA2Ranker ranks at least 2 objectives, got 1"),
        ("workers=65", "workers=65 is more than the population of 64"),
        (
            "env=ant env.task.batch_size=abc",
            "env.task.batch_size='abc' is not allowed; it must be an integer",
        ),
    ],
)
def test_bad_config_is_one_line_and_exit_2(tmp_path, override, message):
    args = ["env=function", *FAST] if override.startswith("env.fn") else list(FAST)
    args += ["env.dim=4"] if override.startswith("env.fn") else []
    code, _, err = refuse_in_process(*args, *override.split(), f"hydra.run.dir={tmp_path / 'bad'}")
    assert code == 2, err
    assert message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "bad" / "metrics.jsonl").exists()


def test_a_bad_value_from_a_fresh_process_is_one_line_and_exit_2(tmp_path):
    out = run_cli(*FAST, "sigma=0", f"hydra.run.dir={tmp_path / 'bad'}")  # nothing else printed on the way
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip() == "error: sigma=0 is not allowed; it must be a finite number > 0"
    assert not (tmp_path / "bad" / "metrics.jsonl").exists()


def test_an_unknown_top_level_key_is_refused_before_the_runs_modules_load(tmp_path):
    code = (
        "import sys\n"
        "from qe.run import cli\n"
        f"sys.argv = ['train.py', '+foo=1', 'hydra.run.dir={tmp_path / 'bad'}']\n"
        "try:\n"
        "    cli.main()\n"
        "except SystemExit as stop:\n"
        "    print(stop.code, sorted(m for m in ('torch', 'torchrl', 'ribs') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.stdout.split("\n")[-2] == "2 []", (out.stdout, out.stderr)
    (line,) = out.stderr.strip().splitlines()
    assert line.startswith("error: unknown config key 'foo'; the keys here: ['center_episodes',")


def help_of(*args: str, cwd: Path = ROOT, columns: int = 100) -> subprocess.CompletedProcess:
    """``python train.py *args`` in a terminal ``columns`` wide."""
    env = {**os.environ, "COLUMNS": str(columns)}
    return subprocess.run([sys.executable, str(ROOT / "train.py"), *args], cwd=cwd, capture_output=True,
                          text=True, timeout=120, env=env)  # fmt: skip


def test_help_is_short_and_describes_every_group_and_key_from_the_configs_comments():
    from importlib.metadata import distribution

    from qe.run import usage

    out = help_of("--help")
    assert out.returncode == 0 and not out.stderr, out.stderr
    text, flat = out.stdout, " ".join(out.stdout.split())
    assert len(text.splitlines()) <= 60, text
    config = (ROOT / "conf" / "config.yaml").read_text()
    folders = {str(d.parent.relative_to(ROOT / "conf")) for d in (ROOT / "conf").rglob("*.yaml")} - {"."}
    groups = usage.config_groups()
    assert {g.name for g in groups} == folders - {"base", "objective/part"}  # what a command line chooses
    for group in groups:
        assert group.text and group.text in config and f"{group.text}: " in flat, group  # its comment
        left = f"{group.override}=NAME" if group.at or group.plus else group.name
        assert re.search(rf"^  {re.escape(left)}( |$)", text, flags=re.M), left
    assert not re.search(r"^\s+base\b", text, flags=re.M)  # the robots' shared settings: no choice
    keys = usage.top_level_keys()
    assert {k.name for k in keys} == set(OmegaConf.create(config)) - {"defaults", "hydra"}
    for key in keys:
        assert key.text and key.text in flat and re.search(rf"^  {key.name}[.=]", text, flags=re.M), key
    scripts = {e.name for e in distribution("qe-es").entry_points if e.group == "console_scripts"}
    assert scripts == {"qe-train", "qe-report", "qe-render"} and all(s in text for s in scripts)
    assert "--cfg job" in text and "--info" in text and "--help GROUP" in text


def test_help_shows_this_commands_choices_and_values_and_loads_none_of_the_runs_modules():
    out = help_of("objective=novelty", "scale=paper", "seed=7", "--help")
    assert out.returncode == 0, out.stderr
    chosen = ["[novelty]", "[meta_population]", "[paper]", "[centered_ranks]", "population=10000", "seed=7"]
    assert all(shown in out.stdout for shown in chosen), out.stdout
    code = (
        "import sys\n"
        "from qe.run import cli\n"
        "sys.argv = ['train.py', '--help']\n"
        "try:\n"
        "    cli.main()\n"
        "except SystemExit as stop:\n"
        "    assert not stop.code, stop.code\n"
        "print(sorted(m for m in ('torch', 'torchrl', 'ribs', 'pybullet') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.splitlines()[-1] == "[]", (out.stdout, out.stderr)


def test_help_of_a_group_describes_each_option_and_refuses_an_unknown_group():
    from qe.run.config import group_options

    out = help_of("--help", "env")
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("env=NAME: the task")
    for option in group_options("env"):
        assert re.search(rf"^  {option} +\S", out.stdout, flags=re.M), option  # its file's first sentence
    assert "  ant " in out.stdout and "Ant (pybullet MJCF, envs/bullet/): fitness = final" in out.stdout
    out = help_of("--help", "walker")
    assert out.returncode == 2 and out.stderr.startswith("error: --help walker: no such config group; choose")
    assert len(out.stderr.splitlines()) == 1


def test_a_search_path_that_is_no_folder_is_refused_naming_where_a_relative_one_is_read(tmp_path):
    out = help_of("hydra.searchpath=[file://docs/examples/conf]", "objective=quality_spread", cwd=tmp_path)
    assert out.returncode == 2 and not out.stdout
    (line,) = out.stderr.splitlines()
    assert line == (
        f"error: hydra.searchpath: file://docs/examples/conf is not a folder ({tmp_path}/docs/examples/conf "
        f"does not exist, relative to the working directory {tmp_path}); give the folder that holds your "
        "config groups, as an absolute path or from here"
    )


@pytest.mark.parametrize(
    "value",
    [
        "/tmp/plain-dir_1.0/s+2@host:%x",  # as it is
        "/tmp/ü/日本",  # not ASCII: Hydra's grammar reads it only quoted
        " /tmp/a  b ",  # spaces, at either end too
        '/tmp/it\'s "q"',
        "/tmp/a\\'b\\",  # backslashes before a quote and at the end
        "/tmp/x,y=z[0]{1}(2)~*?|#!&;<>$HOME",
        "/tmp/${x} \\${y}",  # OmegaConf's interpolation, as text
        "/tmp/a\nb\tc",
        "true",
        "123",
    ],
)
def test_hydra_quoted_is_read_back_exactly_by_hydra(value):
    with initialize_config_module("qe.conf", version_base="1.3"):
        cfg = compose("config", overrides=[f"hydra.run.dir={hydra_quoted(value)}"], return_hydra_config=True)
    assert cfg.hydra.run.dir == value
    assert (hydra_quoted(value) == value) == (
        value == "/tmp/plain-dir_1.0/s+2@host:%x"
    )  # quoted only if need be


def test_the_printed_continue_command_works_pasted_into_bash(tmp_path):
    run_dir = tmp_path / 'run ü, it\'s "q" $HOME `id` \\ ;\nline 2 '  # what a shell or Hydra would misread
    args = [
        *FAST,
        "env=function",
        "env.dim=4",
        "generations=100",
        f"hydra.run.dir={hydra_quoted(str(run_dir))}",
    ]
    proc = subprocess.Popen(
        [sys.executable, str(ROOT / "train.py"), *args], cwd=ROOT, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 120
    while not (run_dir / "checkpoint.pt").exists():  # generation 0's checkpoint: the loop has begun
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM and err.startswith("stopped by SIGTERM"), err
    command = err.split("continue with: ", 1)[1].rstrip("\n")
    assert command.startswith("python train.py ") and command.endswith(" resume=true")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    pasted = subprocess.run(["bash"], input=command + "\n", cwd=ROOT, capture_output=True, text=True, env=env)
    assert pasted.returncode == 0, pasted.stderr
    assert "resuming from" in pasted.stderr + pasted.stdout
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    assert [r["generation"] for r in rows] == list(range(100))
    assert [p.name for p in tmp_path.iterdir()] == [run_dir.name]  # no other directory made of a misread one


def test_a_run_directory_on_a_full_disk_is_one_error_line_and_no_logging_errors(tmp_path, mounted_tmpfs):
    disk = mounted_tmpfs("size=1m")
    fill(disk, 128 * 1024)  # the run starts, then fills it
    run = [o for o in POINT_FAST if o != "logger=local"]  # W&B too, in the run's directory: its warning
    out = run_cli(*run, "logger=wandb", f"hydra.run.dir={disk / 'run'}")
    assert out.returncode == 1
    said = out.stdout + out.stderr
    assert "Logging error" not in said and "Traceback" not in said, said  # Hydra's cli.log there drops them
    (line,) = out.stderr.strip().splitlines()
    assert line.startswith(f"error: cannot write {disk / 'run'}/") and "the disk holding it is full (" in line


def test_a_disk_full_before_the_run_starts_is_one_line_with_nothing_to_continue(mounted_tmpfs):
    disk = mounted_tmpfs("size=1m")
    fill(disk, 0)
    out = run_cli(*POINT_FAST, f"hydra.run.dir={disk / 'run'}")
    assert out.returncode == 1 and "Traceback" not in out.stderr, out.stderr
    (line,) = out.stderr.strip().splitlines()
    assert line == (
        f"error: cannot write {disk / 'run' / 'run.lock'}: the disk holding it is full (0 bytes free); "
        f"{disk / 'run'} holds no checkpoint, so there is nothing to continue: start the run again"
    )
