"""Every example of the docs is a file, run here: each how-to's code, trained for a few generations."""

import re
from pathlib import Path

import pytest
from hydra import compose, initialize_config_module

from qe.run import launch
from qe.run.outputs import RunOutputs, read_checkpoint
from qe.run.trainer import TIMING_KEYS
from tests.conftest import FAST, POINT_FAST, ROOT, run_cli

EXAMPLES = ROOT / "docs" / "examples"
SEARCH = f"hydra.searchpath=[file://{EXAMPLES / 'conf'}]"


def example_blocks(page: Path) -> list[tuple[str, str]]:
    """(path, code) of every block a page marks ``<!-- example: path -->``."""
    found = re.findall(r"<!-- example: (\S+) -->\n```\w*\n(.*?)```", page.read_text(), flags=re.S)
    return [(path, code) for path, code in found]


PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_example_a_page_shows_is_the_file_the_tests_run(page):
    for path, code in example_blocks(page):
        assert (ROOT / path).read_text() == code, f"{page.name} shows another {path} than the file"


def test_the_python_api_example_runs_qe_es_without_hydra():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, str(EXAMPLES / "python_api.py")], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)  # fmt: skip
    assert out.returncode == 0, out.stderr
    fitness = float(re.fullmatch(r"centre's fitness (-?\d+\.\d+)\n", out.stdout).group(1))
    assert fitness > -5.0  # from θ_0 ~ N(0, 1) at about −20: the centre climbed
    assert "hydra" not in subprocess.run(
        [sys.executable, "-c", "import runpy, sys; runpy.run_path(sys.argv[1]); print(sorted(sys.modules))",
         str(EXAMPLES / "python_api.py")], cwd=ROOT, capture_output=True, text=True, timeout=300,
    ).stdout  # fmt: skip


def rows(run_dir: Path) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in RunOutputs(run_dir).read_metrics()]


def train(tmp_path, *args, name="run"):
    """A run of the examples' configs in this process (the how-tos' commands themselves run in
    ``tests/docs/test_commands.py``): what is tested here is the example code, not the command line."""
    with initialize_config_module("qe.conf", version_base="1.3"):
        cfg = compose("config", overrides=[SEARCH, *args])
    launch.train(cfg, str(tmp_path / name))
    return rows(tmp_path / name)


def test_the_objective_how_to_trains_its_method(tmp_path):
    got = train(tmp_path, "objective=quality_spread", *POINT_FAST)
    assert len(got) == 3 and got[-1]["evolvability"] > 0


def test_the_objective_how_to_runs_a_folder_of_ones_own_from_another_directory(tmp_path):
    """The guide's ``mine/`` (``my_spread.py``, ``configs/objective/quality_spread.yaml``), run by the
    installed ``qe-train``, whose ``sys.path`` holds neither the project's root nor the working directory."""
    import os
    import subprocess
    import sys

    mine, other = tmp_path / "mine", tmp_path / "other"
    (mine / "configs" / "objective").mkdir(parents=True)
    other.mkdir()
    (mine / "my_spread.py").write_text((EXAMPLES / "spread.py").read_text())
    yaml = (EXAMPLES / "conf" / "objective" / "quality_spread.yaml").read_text()
    (mine / "configs" / "objective" / "quality_spread.yaml").write_text(yaml.replace("docs.examples.", "my_"))
    qe_train = Path(sys.executable).with_name("qe-train")  # pyproject.toml's [project.scripts]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}

    def run(cwd, search, name, **extra):
        args = [str(qe_train), f"hydra.searchpath=[file://{search}]", "objective=quality_spread", *POINT_FAST,
                f"hydra.run.dir={tmp_path / name}"]  # fmt: skip
        env_here = {**env, **extra}
        return subprocess.run(args, cwd=cwd, env=env_here, capture_output=True, text=True, timeout=300)

    refused = run(other, "../mine/configs", "refused")  # a relative search path, from another directory
    assert refused.returncode == 2 and not (tmp_path / "refused" / "metrics.jsonl").exists()
    (line,) = refused.stderr.splitlines()
    assert line.startswith(
        "error: objective.objectives.spread._target_='my_spread.Spread' cannot be imported: module "
        "'my_spread' is not on sys.path: add the folder that holds my_spread.py (or my_spread/) to "
        "PYTHONPATH; classes here:"
    )
    out = run(mine, "configs", "run", PYTHONPATH=".")  # the guide's command
    assert out.returncode == 0, out.stderr
    assert len(rows(tmp_path / "run")) == 3
    (mine / "configs").rename(mine / "conf")  # a conf/ of one's own on PYTHONPATH: the project's is qe.conf
    own = run(mine, "conf", "own", PYTHONPATH=".")
    assert own.returncode == 0, own.stderr
    assert rows(tmp_path / "own") == rows(tmp_path / "run")


def test_the_stateful_objective_keeps_its_archive_through_a_resume(tmp_path):
    full = train(tmp_path, "objective=archive_bonus", *POINT_FAST, "generations=4", name="full")
    train(tmp_path, "objective=archive_bonus", *POINT_FAST, "generations=2", name="cut")
    resumed = train(tmp_path, "objective=archive_bonus", *POINT_FAST, "generations=4", name="cut")
    assert resumed == full and [r["fitness_archive_size"] for r in full] == [1.0, 2.0, 3.0, 4.0]


def test_the_ranker_how_to_trains_and_refuses_one_objective(tmp_path):
    assert len(train(tmp_path, "objective=borda_evolvability", *POINT_FAST)) == 3
    out = run_cli(SEARCH, "objective=borda_evolvability", "~objective.objectives.evolvability", *POINT_FAST,
                  f"hydra.run.dir={tmp_path / 'one'}")  # fmt: skip
    assert out.returncode == 2 and "BordaRanker ranks at least 2 objectives, got 1" in out.stderr


def test_the_strategy_how_to_fills_its_grid_and_resumes(tmp_path):
    args = ["strategy=elite_archive", "strategy.switch_every=2", "objective=es", *POINT_FAST]
    full = train(tmp_path, *args, "generations=4", name="full")
    train(tmp_path, *args, "generations=3", name="cut")
    assert train(tmp_path, *args, "generations=4", name="cut") == full
    assert all(r["elites"] >= 1 for r in full)
    state = read_checkpoint(tmp_path / "full" / "checkpoint.pt")["strategy"]
    assert len(state["cells"]) == full[-1]["elites"]


@pytest.mark.parametrize(
    "args",
    [
        ["env=function", "env.fn=docs.examples.tasks:rosenbrock", "env.dim=6", "env.init_std=1.0"],
        ["env=gym", "env.id=Pendulum-v1", "env.task.batch_size=4", "population=8", "generations=2",
         "center_episodes=1"],
        ["env=low_power_ant", "population=4", "generations=1", "center_episodes=1", "env.task.max_steps=30",
         "env.task.batch_size=2"],
    ],
    ids=["function", "gymnasium", "pybullet robot"],
)  # fmt: skip
def test_the_task_how_to_trains_each_kind_of_task(tmp_path, args):
    got = train(tmp_path, "objective=es", *FAST, *args)
    assert got and all(r["invalid_episodes"] == 0 for r in got)


def test_the_map_elites_how_to_lists_an_archive_runs_elites(tmp_path):
    import subprocess
    import sys

    from docs.examples.archive_elites import elites

    got = train(tmp_path, "objective=me_es_explore_exploit", "strategy.steps_per_parent=2", *POINT_FAST)
    found = elites(tmp_path / "run")
    assert (
        len(found) == got[-1]["archive_size"] and max(e["return"] for e in found) == got[-1]["best_fitness"]
    )
    out = subprocess.run([sys.executable, str(EXAMPLES / "archive_elites.py"), str(tmp_path / "run")],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stderr
    best = max(found, key=lambda e: e["return"])
    assert out.stdout.splitlines()[0].startswith(f"cell {best['cell']:5d}  return {best['return']:8.3f}")


def test_the_tutorial_reads_a_real_runs_metrics(tmp_path, capsys):
    """The tutorial's reader on a small run: its rows, its first majority past the wall, its last snapshot."""
    import subprocess
    import sys

    import numpy as np

    from docs.examples.read_metrics import COLUMNS, main

    got = train(tmp_path, *POINT_FAST)  # the default method, QE-ES, on the deceptive point robot
    main(tmp_path / "run")
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == COLUMNS == ["generation", "fitness_mean", "evolvability", "escaped_frac",
                                           "center_fitness"]  # fmt: skip
    first, last = got[0], got[-1]  # generation 0, and the last (2), printed though not a multiple of 20
    for line, row in zip(lines[1:3], (first, last), strict=True):
        assert line.split() == [str(row["generation"]), *(f"{row[k]:.3f}" for k in COLUMNS[1:])]
    majority = next((r["generation"] for r in got if r["escaped_frac"] > 0.5), None)
    assert lines[3] == f"most offspring first past the wall at generation: {majority}"
    snapshot = np.load(tmp_path / "run" / "population" / "gen_00002.npz")
    share, fitness = snapshot["escaped"].mean(), snapshot["fitness"]
    assert lines[4] == (f"gen_00002.npz: {share:.1%} of 64 offspring past the wall, "
                        f"fitness {fitness.mean():.3f} ± {fitness.std():.3f}")  # fmt: skip
    assert f"{fitness.mean():.3f}" == f"{last['fitness_mean']:.3f}" and len(lines) == 5
    script = [sys.executable, str(EXAMPLES / "read_metrics.py"), str(tmp_path / "run")]  # the page's command
    out = subprocess.run(script, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == lines
