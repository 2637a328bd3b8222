"""Every command the README and the docs show runs here at a small size, or is named where it runs.

A training command runs in this process with its own overrides and a small size appended (one
generation of a few offspring; a sweep, its first job); a report, on a small sweep of its own; a command
that other tests run (render, the benchmarks, torchrun) names them; what CI runs (the installs, the test
suite, the site's build) is named so; what cannot run here (a SLURM cluster, a W&B server) says why. A
command no rule covers fails the test: a page cannot show a command that nothing runs.
"""

import importlib
import re
import shlex
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_module
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser

from qe.analysis.report import report
from qe.run.launch import train
from tests.conftest import POINT_FAST, ROOT, run_cli

PAGES = [ROOT / "README.md", *sorted(p for p in (ROOT / "docs").rglob("*.md") if "examples" not in p.parts)]
SMALL = ["workers=1", "logger=local", "generations=1", "population=8", "center_episodes=1", "progress=false",
         "noise.size=200000", "output.histogram=false"]  # fmt: skip
ROBOT = ["population=4", "env.task.max_steps=20", "env.task.batch_size=2"]
DROPPED = ("hydra.run.dir=", "hydra.sweep.dir=", "hydra/launcher=", "hydra.launcher.", "workers=")
#: command prefix → the test that runs it (module, function)
ELSEWHERE = {
    "python -m qe.analysis.render": (
        "tests.analysis.test_render",
        "test_render_writes_a_gif_of_the_centre_policy",
    ),
    "torchrun --nnodes": ("tests.run.test_distributed", "test_torchrun_nodes_started_with_different_configs"),
    "torchrun": ("tests.run.test_distributed", "test_torchrun_launch_matches_a_single_process"),
    "python docs/examples/read_metrics.py": (
        "tests.docs.test_examples",
        "test_the_tutorial_reads_a_real_runs_metrics",
    ),
    "python -m docs.methods.generate": (
        "tests.docs.test_methods",
        "test_the_method_pages_are_in_step_with_the_configs",
    ),
    "python -m docs.studies.fall_back": (
        "tests.docs.test_studies",
        "test_the_diagnosis_reads_a_real_runs_populations",
    ),
    "python -m docs.studies.map_elites": (
        "tests.docs.test_studies",
        "test_the_map_elites_study_reads_real_runs",
    ),
    "python -m docs.studies.replication": (
        "tests.analysis.test_endpoints",
        "test_the_replication_script_",
    ),
    "python -m docs.studies.saturation": (
        "tests.docs.test_studies",
        "test_the_saturation_study_reads_a_real_walkers_run",
    ),
    "wandb sync": (
        "tests.run.loggers.test_wandb",
        "test_offline_run_holds_metrics_config_images_and_checkpoint",
    ),
    "PYTHONPATH=. qe-train": (
        "tests.docs.test_examples",
        "test_the_objective_how_to_runs_a_folder_of_ones_own_from_another_directory",
    ),
}
CI = ("pip install -r requirements-torch.txt", "pip install -e", "python -m pytest", "mkdocs")
NOT_HERE = {"pip install hydra-submitit-launcher": "a SLURM cluster"}


def commands(page: Path) -> list[str]:
    """The command lines of a page's ``bash`` blocks: continuations joined, comments left out."""
    out = []
    for block in re.findall(r"```bash\n(.*?)```", page.read_text(), flags=re.S):
        for line in block.replace("\\\n", " ").splitlines():
            line = re.sub(r"\s+#.*$", "", line).strip()
            if line and not line.startswith("#"):
                out.append(re.sub(r"\s+", " ", line))
    return out


SHOWN = sorted({cmd for page in PAGES for cmd in commands(page)})
TRAIN = [c for c in SHOWN if c.startswith("python train.py")]


def rule(cmd: str) -> str:
    """How a shown command is run: here, by another test, by CI, or not on this machine."""
    if cmd.startswith("python train.py") or cmd.startswith("python -m qe.analysis.report"):
        return "here"
    for prefix, (module, function) in ELSEWHERE.items():
        if cmd.startswith(prefix):
            return f"test {module}::{function}"
    if cmd.startswith("python -m qe.bench"):
        return f"test tests.bench.test_{cmd.split()[3]}"
    if any(cmd.startswith(p) for p in NOT_HERE):
        return "not here"
    parts = [part.strip() for part in cmd.split("&&")]
    if all(part.startswith((*CI, "python train.py")) for part in parts):
        return "CI"
    return "none"


@pytest.mark.parametrize("cmd", SHOWN)
def test_every_command_shown_is_run_somewhere(cmd):
    how = rule(cmd)
    assert how != "none", f"no test runs the documented command: {cmd}"
    if how.startswith("test "):
        module, _, function = how[5:].partition("::")
        names = dir(importlib.import_module(module))
        assert not function or any(n.startswith(function) for n in names), f"{how} does not exist"


def job(cmd: str) -> list[str]:
    """A training command's overrides: a multirun's first job, without what only places it or runs it."""
    words = shlex.split(cmd)[2:]
    multirun = "-m" in words
    words = [w for w in words if w != "-m" and not w.startswith(DROPPED)]
    if not multirun:
        return words
    plain = [w for w in words if not any(c in w.split("=", 1)[-1] for c in ",(")]
    with initialize_config_module("qe.conf", version_base="1.3"):
        cfg = compose("config", overrides=plain, return_hydra_config=True)
    swept = [w for w in words if w not in plain]
    given = {w.split("=", 1)[0] for w in words}
    swept += [f"{k}={v}" for k, v in (cfg.hydra.sweeper.params or {}).items() if k not in given]
    parsed = OverridesParser.create().parse_overrides(swept)
    first = BasicSweeper.split_arguments(parsed, None)[0][0]
    return [*plain, *first]


def small(overrides: list[str]) -> list[str]:
    """A command's overrides at a small size; a GPU device named where this machine has none becomes warp's
    CPU device (the command's task and settings otherwise as shown)."""
    if not torch.cuda.is_available():
        overrides = [re.sub(r"^(env\.task\.make_env\.device)=cuda(:\w+)?$", r"\1=cpu", o) for o in overrides]
    with initialize_config_module("qe.conf", version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    target = cfg.env.task.make_env._target_  # the MuJoCo and PyBullet robots, gymnasium's or Warp's: short
    robot = target.endswith(("make_gym_env", "make_warp_env"))
    return [*overrides, *SMALL, *(ROBOT if robot else [])]


@pytest.mark.parametrize("cmd", TRAIN)
def test_each_training_command_shown_trains_at_a_small_size(compose_cfg, tmp_path, cmd):
    overrides = job(cmd)
    if any(w.startswith("-") for w in overrides):  # --help, --cfg job: print and exit
        out = run_cli(*overrides, timeout=120)
        assert out.returncode == 0, out.stderr
        return
    trainer = train(compose_cfg(*small(overrides)), str(tmp_path / "run"))
    assert trainer.generation == 1 and len(trainer.rows) == 1


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep")
    widths = "env.task.make_env.trap.width=0.0857143,0.3"
    out = run_cli("-m", *POINT_FAST, "objective=es,quality_evolvability", widths, f"hydra.sweep.dir={root}")
    assert out.returncode == 0, out.stderr
    return root


@pytest.mark.parametrize("cmd", [c for c in SHOWN if c.startswith("python -m qe.analysis.report")])
def test_each_report_command_shown_reports_a_small_sweep(small_sweep, tmp_path, cmd):
    words = shlex.split(cmd)[4:]
    by = words[words.index("--by") + 1] if "--by" in words else None
    summary = report([small_sweep], tmp_path / "report", by)
    assert (tmp_path / "report" / "summary.md").exists() and summary
