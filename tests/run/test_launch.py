"""A run directory holds one run: a resume of another config, a second live run, unreadable
checkpoints and bad values are each refused with one line and exit 2, and leave every file as it was; a
resume loses and doubles no metrics row."""

import json
import os
import shutil
import subprocess
import sys

import pytest

import qe
from qe.run.build import build
from qe.run.config import ConfigError
from qe.run.launch import check_resume, train
from qe.run.outputs import RunOutputs, read_checkpoint
from tests.checkouts import other_checkout, run_from, sources_of
from tests.conftest import FAST, ROOT, refuse_in_process, run_cli

BASE = [*FAST, "objective=es", "env.task.batch_size=66", "output.histogram=false"]


def snapshot(directory):
    """Every file under ``directory`` (hidden ones too) with its bytes."""
    return {
        str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()
    }


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished 3-generation run, copied afresh for each test."""
    run_dir = tmp_path_factory.mktemp("finished") / "run"
    out = run_cli(*BASE, f"hydra.run.dir={run_dir}")
    assert out.returncode == 0, out.stderr
    return run_dir


@pytest.fixture
def run_dir(finished, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(finished, copy)
    return copy


def refused(run_dir, *overrides):
    """Run the CLI on ``run_dir``; assert one line, exit 2 and no file changed; return the line."""
    before = snapshot(run_dir)
    code, _, err = refuse_in_process(*BASE, *overrides, f"hydra.run.dir={run_dir}")
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert snapshot(run_dir) == before
    return lines[0]


def test_a_resume_with_another_seed_is_one_line_and_changes_no_file_hydra_included(run_dir):
    line = refused(run_dir, "generations=5", "seed=1")
    assert "holds another run (seed 0 there, 1 here)" in line


@pytest.mark.parametrize(
    "override, named",
    [
        ("population=100", "population 64 there, 100 here"),
        ("env=point", "env.name 'deceptive_point' there, 'point' here"),
        ("objective=quality_evolvability", "objective.name 'es' there, 'quality_evolvability' here"),
        ("sigma=0.5", "sigma 0.02 there, 0.5 here"),
        ("noise.seed=7", "noise.seed 42 there, 7 here"),
        ("env=directional_point", "env.name 'deceptive_point' there, 'directional_point' here"),
    ],
)
def test_a_resume_with_another_config_is_refused_and_changes_no_file(compose_cfg, run_dir, override, named):
    before = snapshot(run_dir)
    with pytest.raises(ConfigError, match="holds another run") as refusal:
        train(compose_cfg(*BASE, "generations=5", override), str(run_dir))
    assert named in str(refusal.value) and snapshot(run_dir) == before


def test_what_may_change_on_resume_does(run_dir):
    out = run_cli(*BASE, "generations=4", "env.task.batch_size=16", "output.population_every=1",
                  "progress=true", f"hydra.run.dir={run_dir}")  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert [r["generation"] for r in RunOutputs(run_dir).read_metrics()] == [0, 1, 2, 3]


def test_a_second_live_run_in_the_directory_is_refused_naming_its_pid(run_dir):
    holder = subprocess.Popen(
        [sys.executable, "-c", "from qe.run.outputs import RunOutputs; "
         f"l = RunOutputs({str(run_dir)!r}).lock(); print('locked', flush=True); input()"],
        cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "locked"
        line = refused(run_dir, "generations=5")
        assert f"is in use by a live run (pid {holder.pid})" in line
    finally:
        holder.communicate("\n")


def test_the_lock_of_a_killed_run_is_taken_over(run_dir):
    (run_dir / "run.lock").write_text("999999\n")  # left by a run killed with -9: no process holds it
    out = run_cli(*BASE, "generations=4", f"hydra.run.dir={run_dir}")
    assert out.returncode == 0, out.stderr
    assert len(RunOutputs(run_dir).read_metrics()) == 4


@pytest.mark.parametrize("resume", ["auto", "true"])
def test_unreadable_checkpoints_are_refused_and_nothing_is_deleted(run_dir, resume):
    for ckpt in [run_dir / "checkpoint.pt", *(run_dir / "checkpoints").glob("*.pt")]:
        ckpt.write_bytes(b"not a checkpoint")
    line = refused(run_dir, "generations=5", f"resume={resume}")
    assert "holds checkpoint files that cannot be read" in line and "start the run elsewhere" in line


def test_metrics_without_a_checkpoint_are_refused(run_dir):
    (run_dir / "checkpoint.pt").unlink()
    shutil.rmtree(run_dir / "checkpoints")
    line = refused(run_dir, "generations=5")
    assert "holds metrics.jsonl but no checkpoint" in line


def test_resume_true_in_an_empty_directory_is_refused(tmp_path):
    code, _, err = refuse_in_process(*BASE, "resume=true", f"hydra.run.dir={tmp_path}")
    assert code == 2 and "resume=true but" in err and "holds no checkpoint" in err


def test_a_resume_by_other_code_is_one_line_naming_both_and_changes_no_file(run_dir, tmp_path):
    other = other_checkout(tmp_path / "other")  # this code with one docstring edited
    before = snapshot(run_dir)
    out = run_from(other, *BASE, "generations=4", f"hydra.run.dir={run_dir}")
    assert out.returncode == 2, out.stderr
    v = qe.__version__
    assert out.stderr.strip() == (
        f"error: {run_dir} holds a checkpoint written by other code (qe-es {v}, sources {sources_of(ROOT)} "
        f"there; qe-es {v}, sources {sources_of(other)} here): resume it with the code that wrote it, or "
        "continue it with this code with resume=other_code"
    )
    assert snapshot(run_dir) == before


def test_resume_other_code_continues_the_run_and_its_checkpoints_are_the_new_code_s(run_dir, tmp_path):
    other = other_checkout(tmp_path / "other")
    out = run_from(other, *BASE, "generations=4", "resume=other_code", f"hydra.run.dir={run_dir}")
    assert out.returncode == 0, out.stderr
    assert [r["generation"] for r in RunOutputs(run_dir).read_metrics()] == [0, 1, 2, 3]
    assert read_checkpoint(run_dir / "checkpoint.pt")["sources"] == sources_of(other)  # resumes as it
    log = (run_dir / "cli.log").read_text()
    assert (
        f"the checkpoint was written by other code (qe-es {qe.__version__}, sources {sources_of(ROOT)})"
        in log
    )


def test_resume_other_code_in_an_empty_directory_is_refused(compose_cfg, tmp_path):
    with pytest.raises(ConfigError, match=f"^resume=other_code but {tmp_path} holds no checkpoint$"):
        check_resume(compose_cfg(*BASE, "resume=other_code"), RunOutputs(tmp_path))


def test_a_half_written_last_row_under_a_newer_checkpoint_is_restored(run_dir):
    rows = RunOutputs(run_dir).read_metrics()
    text = (run_dir / "metrics.jsonl").read_text()
    cut = text.rstrip("\n").rfind("\n") + 1 + 20
    (run_dir / "metrics.jsonl").write_text(text[:cut])  # generation 2's row cut short; checkpoint covers it
    assert len(RunOutputs(run_dir).read_metrics()) == 2
    out = run_cli(*BASE, "generations=4", f"hydra.run.dir={run_dir}")
    assert out.returncode == 0, out.stderr
    lines = (run_dir / "metrics.jsonl").read_text().splitlines()
    assert [json.loads(line)["generation"] for line in lines] == [0, 1, 2, 3]
    assert json.loads(lines[2]) == rows[2]


def test_the_log_names_the_checkpoint_a_resume_fell_back_to(run_dir):
    (run_dir / "checkpoint.pt").write_bytes(b"damaged")
    out = run_cli(*BASE, "generations=4", f"hydra.run.dir={run_dir}")
    assert out.returncode == 0, out.stderr
    log = (run_dir / "cli.log").read_text()
    assert f"resuming from {run_dir / 'checkpoints' / 'gen_00003.pt'} at generation 3" in log


BAD = [
    ("sigma=nan", "sigma=nan is not allowed; it must be a finite number > 0"),
    ("sigma=inf", "sigma=inf is not allowed"),
    ("sigma=abc", "sigma='abc' is not allowed"),
    ("mirrored=maybe", "mirrored='maybe' is not allowed; it must be true or false"),
    ("generations=1.5", "generations=1.5 is not allowed; it must be an integer >= 0"),
    ("+foo=1", "unknown config key 'foo'"),
    ("+output.every=1", "unknown config key output.every"),
    ("center_episodes=0", "center_episodes=0 is not allowed; it must be an integer >= 1"),
    ("population=abc", "population='abc' is not allowed; it must be an integer >= 2"),
    ("seed=abc", "seed='abc' is not allowed; it must be an integer"),
    ("seed=true", "seed=True is not allowed; it must be an integer"),
    ("workers=0", "workers=0 is not allowed; it must be auto or an integer >= 1"),
    ("workers=-3", "workers=-3 is not allowed"),
    ("workers=abc", "workers='abc' is not allowed"),
    ("resume=maybe", "resume='maybe' is not allowed; it must be auto, true, false or other_code"),
    ("noise.size=10", "noise.size=10: noise table of size 10 is smaller than the"),
    ("output.population_every=0", "output.population_every=0 is not allowed"),
    ("optimizer.lr=nan", "optimizer: Invalid learning rate: nan"),
]


@pytest.mark.parametrize("override, message", BAD)
def test_a_bad_value_is_refused_before_anything_is_built(compose_cfg, override, message):
    with pytest.raises(ConfigError) as refusal:
        build(compose_cfg(*BASE, override))
    assert message in str(refusal.value)


@pytest.mark.parametrize("override", ["sigma=nan", "+foo=1", "workers=abc"])
def test_a_bad_value_is_one_line_and_exit_2_before_any_work(tmp_path, override):
    code, _, err = refuse_in_process(*BASE, override, f"hydra.run.dir={tmp_path}")
    assert code == 2 and err.startswith("error: "), err
    assert len(err.strip().splitlines()) == 1
    assert not {"metrics.jsonl", "checkpoint.pt", ".hydra"} & set(os.listdir(tmp_path))


@pytest.mark.parametrize("override", ["population_every=0", "sigma=nan"])
def test_a_bad_value_on_resume_changes_no_file(run_dir, override):
    key, value = override.split("=")
    refused(run_dir, f"{'output.' if key == 'population_every' else ''}{key}={value}")


FUNCTION = [*FAST, "objective=es", "env=function", "env.dim=4"]


def test_a_function_that_raises_at_the_probe_says_what_it_raised(tmp_path):
    code, _, err = refuse_in_process(
        *FUNCTION, "env.fn=tests.faulty_functions:raises", f"hydra.run.dir={tmp_path}"
    )
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "raised RuntimeError: the simulator licence has expired" in err
    assert "cannot be built" not in err


def test_a_function_extra_of_the_wrong_shape_is_one_line(tmp_path):
    code, _, err = refuse_in_process(
        *FUNCTION, "env.fn=tests.faulty_functions:wrong_extra", f"hydra.run.dir={tmp_path}"
    )
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "returned 'cost' of shape (1,), expected (2,) or (2, ...)" in err


def test_a_generation_with_no_valid_offspring_stops_with_one_line(tmp_path):
    out = run_cli(*FUNCTION, "env.fn=tests.faulty_functions:all_nan", f"hydra.run.dir={tmp_path}")
    assert out.returncode == 1
    (line,) = out.stderr.strip().splitlines()
    assert "every one of the 64 offspring of generation 0 is invalid (a non-finite fitness, BC or" in line
    assert RunOutputs(tmp_path).load_checkpoint()["generation"] == 0  # the checkpoint before it is kept


def test_metrics_stay_strict_json_when_a_mean_overflows(tmp_path):
    out = run_cli(*FUNCTION, "env.fn=tests.faulty_functions:overflowing", f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr

    def refuse(constant):
        raise ValueError(f"{constant} is not JSON")

    lines = (tmp_path / "metrics.jsonl").read_text().splitlines()
    rows = [json.loads(line, parse_constant=refuse) for line in lines]
    assert [r["fitness_mean"] for r in rows] == [None] * 3  # inf, written as null
    assert all(r != r for r in (row["fitness_mean"] for row in RunOutputs(tmp_path).read_metrics()))  # NaN


def test_generations_below_the_checkpoints_are_refused(run_dir):
    line = refused(run_dir, "generations=2")
    assert line == (
        f"error: generations=2 is below the 3 generations the checkpoint in {run_dir} holds; ask for "
        "generations >= 3 to continue it, or start elsewhere (hydra.run.dir=...)"
    )


def test_a_complete_run_says_so(run_dir):
    out = run_cli(*BASE, f"hydra.run.dir={run_dir}")
    assert out.returncode == 0, out.stderr
    assert f"the run in {run_dir} is complete: its checkpoint holds all 3 generations" in out.stdout
    assert len(RunOutputs(run_dir).read_metrics()) == 3


def test_a_run_directory_that_is_a_file_is_one_line_before_any_work(tmp_path):
    (tmp_path / "taken").write_text("a file")
    where = tmp_path / "taken" / "run"
    code, _, err = refuse_in_process(*BASE, f"hydra.run.dir={where}")
    assert code == 2
    assert err.strip() == (
        f"error: hydra.run.dir={where}: {where.parent} is a file, not a directory; choose another"
    )


def test_a_read_only_run_directory_is_one_line_before_any_work(mounted_tmpfs):
    disk = mounted_tmpfs("ro,size=1m")
    code, _, err = refuse_in_process(*BASE, f"hydra.run.dir={disk / 'run'}")
    assert code == 2
    assert err.strip() == (
        f"error: hydra.run.dir={disk / 'run'}: {disk} cannot be written (read-only); choose another"
    )
