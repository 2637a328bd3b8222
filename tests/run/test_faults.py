"""Faults injected into real runs: signals, killed processes, bad physics, exact resume."""

import contextlib
import json
import os
import shlex
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from qe.algorithm.rankers import ScalarRanker
from qe.algorithm.selection import Selection
from qe.evaluation.records import Evaluation
from qe.objectives import Fitness
from qe.run.cli import hydra_quoted
from qe.run.launch import train
from qe.run.outputs import RunOutputs, read_checkpoint
from qe.run.trainer import TIMING_KEYS
from tests.conftest import FAST, ROOT, refuse_in_process, run_cli
from tests.run.test_distributed import free_port

SLOW_ENOUGH = [*FAST, "generations=12", "population=200"]  # ~0.1 s a generation: time to hit it


def outcome(run_dir):
    rows = RunOutputs(run_dir).read_metrics()
    center = read_checkpoint(run_dir / "checkpoint.pt")["center"]
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in rows], center


def start(*args, **kw):
    cmd = [sys.executable, str(ROOT / "train.py"), *args]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def wait_for_rows(run_dir, n, proc, timeout=120):
    deadline = time.monotonic() + timeout
    while len(RunOutputs(run_dir).read_metrics()) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.01)


@pytest.fixture(scope="module")
def undisturbed(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("undisturbed")
    out = run_cli(*SLOW_ENOUGH, f"hydra.run.dir={run_dir}")
    assert out.returncode == 0, out.stderr
    return outcome(run_dir)


def test_rerun_in_the_same_directory_resumes_automatically(tmp_path, undisturbed):
    first = run_cli(*SLOW_ENOUGH, "generations=5", f"hydra.run.dir={tmp_path}")
    assert first.returncode == 0, first.stderr
    again = run_cli(*SLOW_ENOUGH, f"hydra.run.dir={tmp_path}")
    assert again.returncode == 0, again.stderr
    assert outcome(tmp_path)[0] == undisturbed[0] and torch.equal(outcome(tmp_path)[1], undisturbed[1])
    kept = sorted(p.name for p in (tmp_path / "checkpoints").iterdir())
    assert kept == ["gen_00010.pt", "gen_00011.pt", "gen_00012.pt"]


def test_resume_false_refuses_a_directory_holding_a_run(compose_cfg, tmp_path):
    train(compose_cfg(*FAST), str(tmp_path))
    before = (tmp_path / "metrics.jsonl").read_bytes()
    code, _, err = refuse_in_process(*FAST, "resume=false", f"hydra.run.dir={tmp_path}")
    assert code == 2 and "already holds a run" in err
    assert (tmp_path / "metrics.jsonl").read_bytes() == before


@pytest.mark.parametrize("sig, workers", [(signal.SIGTERM, 1), (signal.SIGINT, 2)])
def test_a_signal_stops_cleanly_and_the_run_resumes_exactly(tmp_path, undisturbed, sig, workers):
    run_dir = tmp_path / "a run's dir, 1"  # the printed command quotes it for the shell and for Hydra
    where = f"hydra.run.dir={hydra_quoted(str(run_dir))}"
    proc = start(*SLOW_ENOUGH, f"workers={workers}", where, start_new_session=True)
    wait_for_rows(run_dir, 3, proc)
    os.killpg(proc.pid, sig)  # as Ctrl-C does: to every process of the run
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err
    assert f"stopped by {signal.Signals(sig).name}" in err and "continue with: python train.py" in err
    done = read_checkpoint(run_dir / "checkpoint.pt")["generation"]
    assert 3 <= done < 12 and len(RunOutputs(run_dir).read_metrics()) in (done, done + 1)
    command = shlex.split(err.split("continue with: ")[1].strip())  # as a shell reads the pasted line
    assert command[:2] == ["python", "train.py"]
    resumed = run_cli(*command[2:], f"workers={workers}")
    assert resumed.returncode == 0, resumed.stderr
    rows, center = outcome(run_dir)
    assert rows == undisturbed[0] and torch.equal(center, undisturbed[1])


HANGS = ["env=function", "env.fn=tests.faulty_functions:hangs_on_rank_0", "env.dim=4", "+env.task.chunk=4"]


@pytest.mark.parametrize("workers", [1, 2])
def test_a_task_that_hangs_on_rank_0_ends_the_run_after_the_timeout(tmp_path, workers):
    proc = start(*FAST, *HANGS, f"workers={workers}", "worker_timeout_s=2", f"hydra.run.dir={tmp_path}")
    _, err = proc.communicate(timeout=120)
    (line,) = err.strip().splitlines()
    assert proc.returncode == 1
    assert line.startswith(
        "error: rank 0 made no progress for worker_timeout_s=2 s at generation 0: its task hangs (no env "
        f"step taken, no function call returned); the checkpoint in {tmp_path} holds 0 completed "
        "generations; continue with: python train.py"
    ), line
    assert RunOutputs(tmp_path).load_checkpoint()["generation"] == 0


def test_ctrl_c_stops_a_task_that_hangs_with_the_resume_line(tmp_path):
    proc = start(*FAST, *HANGS, f"hydra.run.dir={tmp_path}", start_new_session=True)
    deadline = time.monotonic() + 60
    while not (tmp_path / "checkpoint.pt").exists():  # generation 0's checkpoint: the loop has begun
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    time.sleep(1.0)
    asked = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # once
    _, err = proc.communicate(timeout=60)
    assert time.monotonic() - asked < 10  # worker_timeout_s is 600: the stop did not wait for it
    assert proc.returncode == 130
    (line,) = err.strip().splitlines()
    assert line.startswith(f"stopped by SIGINT; the checkpoint in {tmp_path} holds 0 completed generations")
    assert "continue with: python train.py" in line


def test_a_disk_that_fills_keeps_the_last_checkpoint_and_the_run_resumes(mounted_tmpfs, undisturbed):
    disk = mounted_tmpfs("size=150k")  # fills within a few generations of snapshots and checkpoints
    run_dir = disk / "run"
    out = run_cli(*SLOW_ENOUGH, "output.population_every=1", f"hydra.run.dir={run_dir}")
    assert out.returncode == 1
    (line,) = out.stderr.strip().splitlines()
    assert line.startswith(f"error: cannot write {run_dir}/") and "the disk holding it is full (" in line, (
        line
    )
    done = RunOutputs(run_dir).load_checkpoint()["generation"]
    assert 1 <= done < 12, done
    assert f"holds {done} completed generations; continue with: python train.py" in line
    assert not list(run_dir.rglob("*.tmp"))  # no temporary file left behind
    subprocess.run(["mount", "-o", "remount,size=20m", str(disk)], check=True)
    command = shlex.split(line.split("continue with: ")[1])
    resumed = run_cli(*command[2:])
    assert resumed.returncode == 0, resumed.stderr
    rows, center = outcome(run_dir)
    assert rows == undisturbed[0] and torch.equal(center, undisturbed[1])


def test_killed_while_writing_leaves_readable_outputs_and_resumes_exactly(tmp_path, undisturbed):
    rng = np.random.default_rng(0)
    for _ in range(4):  # SIGKILL at random moments, most of them inside a generation's writes
        done = len(RunOutputs(tmp_path).read_metrics())
        proc = start(*SLOW_ENOUGH, f"hydra.run.dir={tmp_path}")
        wait_for_rows(tmp_path, done + 1, proc)  # the run is going again, then dies at a random moment
        time.sleep(rng.uniform(0.0, 0.3))
        proc.kill()
        proc.communicate()
        state = RunOutputs(tmp_path).load_checkpoint()
        rows = RunOutputs(tmp_path).read_metrics()
        assert state is not None and [r["generation"] for r in rows][: state["generation"]] == list(
            range(state["generation"])
        )
    final = run_cli(*SLOW_ENOUGH, f"hydra.run.dir={tmp_path}")
    assert final.returncode == 0, final.stderr
    lines = (tmp_path / "metrics.jsonl").read_text().splitlines()
    assert [json.loads(line)["generation"] for line in lines] == list(range(12))
    rows, center = outcome(tmp_path)
    assert rows == undisturbed[0] and torch.equal(center, undisturbed[1])


def test_metrics_line_cut_short_is_ignored_and_dropped_on_resume(tmp_path, undisturbed):
    assert run_cli(*SLOW_ENOUGH, "generations=4", f"hydra.run.dir={tmp_path}").returncode == 0
    with open(tmp_path / "metrics.jsonl", "a") as f:
        f.write('{"generation": 4, "fitness_me')  # what a kill in the middle of an append leaves
    assert len(RunOutputs(tmp_path).read_metrics()) == 4
    assert run_cli(*SLOW_ENOUGH, f"hydra.run.dir={tmp_path}").returncode == 0
    rows, center = outcome(tmp_path)
    assert rows == undisturbed[0] and torch.equal(center, undisturbed[1])


def faulty(fault):
    return [
        "env=gym", f"env.id=tests.faulty_envs:qe_test/Point-{fault}-v0", "env.outcome=null",
        "env.task.batch_size=8",
    ]  # fmt: skip


@pytest.mark.parametrize("fault", ["nan_obs", "inf_fitness"])
def test_non_finite_episodes_get_the_worst_utility_and_the_run_goes_on(compose_cfg, tmp_path, fault):
    cfg = compose_cfg("objective=es", *FAST, "population=40", *faulty(fault))
    trainer = train(cfg, str(tmp_path))
    rows = trainer.outputs.read_metrics()
    assert len(rows) == 3 and torch.isfinite(trainer.strategy.center).all()
    pop = np.load(tmp_path / "population" / "gen_00002.npz")
    assert rows[-1]["invalid_episodes"] == int(pop["invalid"].sum()) > 0
    assert all(np.isfinite(r["fitness_mean"]) and np.isfinite(r["evolvability"]) for r in rows)
    if fault == "nan_obs":
        assert (pop["episode_length"][pop["invalid"]] == 10).all()


def test_invalid_offspring_get_the_lowest_utility_and_do_not_disturb_the_others():
    fitness = torch.tensor([3.0, float("nan"), 1.0, 2.0, float("inf"), 0.0], dtype=torch.float64)
    invalid = ~torch.isfinite(fitness)
    ev = Evaluation(torch.arange(6), fitness, torch.zeros(6, 2), extras={"invalid": invalid})
    u = Selection({"fitness": Fitness()}, ScalarRanker(mode="centered_ranks")).utilities(ev)
    alone = ScalarRanker(mode="centered_ranks")(fitness[~invalid][:, None])
    assert torch.equal(u[~invalid], alone.double()) and (u[invalid] == alone.min()).all()


@pytest.mark.parametrize("workers", [1, 2])
def test_an_env_that_raises_is_named_with_generation_offspring_and_seed(tmp_path, workers):
    out = run_cli(
        "objective=es",
        *FAST,
        "population=40",
        f"workers={workers}",
        *faulty("raise_"),
        f"hydra.run.dir={tmp_path}",
    )
    assert out.returncode == 1 and "Traceback" not in out.stderr
    (line,) = out.stderr.strip().splitlines()  # one line, whichever rank met the fault
    assert "env tests.faulty_envs:qe_test/Point-raise_-v0 raised RuntimeError: injected fault" in line
    assert "at generation 0, offspring " in line and "(episode seed " in line
    seed = int(line.split("(episode seed ")[1].split(")")[0])
    assert seed % 5 == 0
    assert RunOutputs(tmp_path).load_checkpoint()["generation"] == 0  # the last checkpoint is intact


def children(parent: int) -> list[int]:
    """The processes whose parent is ``parent`` (read from /proc)."""
    found = []
    for entry in os.listdir("/proc"):
        try:
            with open(f"/proc/{entry}/stat") as f:
                if int(f.read().rsplit(")", 1)[1].split()[1]) == parent:
                    found.append(int(entry))
        except (OSError, ValueError):
            continue
    return found


def workers_of(main: int) -> list[int]:
    """The worker processes of the run ``main``: the children of its fork server (``qe.run.workers``)."""
    (server,) = [pid for pid in children(main) if b"forkserver" in open(f"/proc/{pid}/cmdline", "rb").read()]
    return children(server)


@pytest.mark.parametrize("sig", [signal.SIGSTOP, signal.SIGKILL])
def test_a_frozen_or_killed_worker_ends_the_run_naming_it(tmp_path, sig):
    proc = start(
        *SLOW_ENOUGH, "generations=200", "workers=2", "worker_timeout_s=5", f"hydra.run.dir={tmp_path}"
    )
    wait_for_rows(tmp_path, 2, proc)
    (worker,) = workers_of(proc.pid)
    os.kill(worker, sig)
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        with contextlib.suppress(ProcessLookupError):  # the run kills its workers as it ends
            os.kill(worker, signal.SIGKILL)
    (line,) = err.strip().splitlines()  # one line: no traceback, no warning about what the worker left
    assert proc.returncode == 1 and line.startswith("error: "), err
    if sig == signal.SIGSTOP:
        assert "worker rank 1 stopped answering at generation " in line
        assert "(frozen: no result within worker_timeout_s=5)" in line
    else:  # the group loses a killed rank at once, long before the timeout, and says how it ended
        assert "worker rank 1 was killed by SIGKILL at generation " in line
    assert RunOutputs(tmp_path).load_checkpoint()["generation"] >= 2  # the checkpoint is kept


def rank_pids(parent: int, rank: int) -> list[int]:
    """Processes below ``parent`` that torchrun started as ``rank`` (read from /proc)."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{entry}/environ", "rb") as f:
                env = f.read().split(b"\0")
        except OSError:
            continue
        if f"RANK={rank}".encode() in env and ppid == parent:
            found.append(int(entry))
    return found


def test_a_worker_killed_under_torchrun_restarts_from_the_checkpoint(tmp_path, undisturbed):
    port = free_port()
    cmd = [
        sys.executable, "-m", "torch.distributed.run", "--nproc_per_node=2", "--max-restarts=1",
        f"--master_port={port}", str(ROOT / "train.py"), *SLOW_ENOUGH, f"hydra.run.dir={tmp_path}",
    ]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_rows(tmp_path, 3, proc)
    (victim,) = rank_pids(proc.pid, 1)
    os.kill(victim, signal.SIGKILL)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert "failed (exitcode: -9) local_rank: 1" in err
    assert "resuming from" in (tmp_path / "cli.log").read_text()
    rows, center = outcome(tmp_path)
    assert rows == undisturbed[0] and torch.equal(center, undisturbed[1])
