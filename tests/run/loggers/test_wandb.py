"""Real offline W&B runs, read back from the run's transaction log."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from qe.run.launch import train
from tests.conftest import POINT_FAST, ROOT, refuse_in_process, run_cli
from tests.run.loggers import wandb_records

RUN = [*[o for o in POINT_FAST if o != "logger=local"], "logger=wandb", "logger.mode=offline"]


def wandb_logs(run_dir: Path) -> list[Path]:
    return sorted(run_dir.glob("wandb/offline-run-*/run-*.wandb"))


def metrics(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]


def test_offline_run_holds_metrics_config_images_and_checkpoint(tmp_path):
    out = run_cli(*RUN, "seed=3", "logger.tags=[a,b]", f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr
    (log,) = wandb_logs(tmp_path)
    info = wandb_records.run_info(log)
    assert info.display_name == "quality_evolvability_deceptive_point_s3"
    assert info.run_group == "deceptive_point" and list(info.tags) == ["a", "b"]
    config = {u.key: json.loads(u.value_json) for u in info.config.update}
    assert config["seed"] == 3 and config["objective"]["name"] == "quality_evolvability"
    rows = metrics(tmp_path)
    logged = [h for h in wandb_records.history(log) if "fitness_mean" in h]
    assert [h["_step"] for h in logged] == [r["generation"] for r in rows] == [0, 1, 2]
    for h, r in zip(logged, rows, strict=True):
        assert h["fitness_mean"] == r["fitness_mean"] and h["evolvability"] == r["evolvability"]
        assert [h["bc_mean/0"], h["bc_mean/1"]] == r["bc_mean"]
    images = [h for h in wandb_records.history(log) if h.get("final_positions/_type") == "image-file"]
    assert [h["_step"] for h in images] == [0, 2]  # population_every=2 and the last generation
    for h in images:
        assert (log.parent / "files" / h["final_positions/path"]).stat().st_size > 1000
    assert "artifact" in wandb_records.kinds(log)
    assert (tmp_path / "histograms" / "gen_00002.png").exists()


def test_resumed_run_continues_the_same_wandb_run(tmp_path):
    first = run_cli(*RUN, f"hydra.run.dir={tmp_path}")
    assert first.returncode == 0, first.stderr
    second = run_cli(*RUN, "generations=5", "resume=true", f"hydra.run.dir={tmp_path}")
    assert second.returncode == 0, second.stderr
    logs = wandb_logs(tmp_path)
    assert len(logs) == 2
    ids = {wandb_records.run_info(log).run_id for log in logs}
    assert len(ids) == 1
    steps = [h["_step"] for log in logs for h in wandb_records.history(log) if "fitness_mean" in h]
    assert sorted(steps) == [0, 1, 2, 3, 4]


def test_local_logger_writes_no_wandb_files(compose_cfg, tmp_path):
    train(compose_cfg(*POINT_FAST), str(tmp_path))
    assert (tmp_path / "metrics.jsonl").exists() and not (tmp_path / "wandb").exists()


def test_unknown_wandb_mode_is_refused(tmp_path):
    code, _, err = refuse_in_process(*RUN, "logger.mode=sometimes", f"hydra.run.dir={tmp_path}")
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "logger.mode='sometimes' is not allowed; it must be one of" in err and "offline" in err
    assert not (tmp_path / "metrics.jsonl").exists()


def run_with_env(*args, env: dict):
    cmd = [sys.executable, str(ROOT / "train.py"), *args]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)


def test_a_read_only_home_neither_fails_the_run_nor_is_written_to(tmp_path, mounted_tmpfs):
    home = mounted_tmpfs("ro,size=1m")
    env = {k: v for k, v in os.environ.items() if not k.startswith("WANDB_") or k == "WANDB_MODE"}
    out = run_with_env(*RUN, f"hydra.run.dir={tmp_path / 'run'}", env={**env, "HOME": str(home)})
    assert out.returncode == 0, out.stderr
    assert "artifact" in wandb_records.kinds(wandb_logs(tmp_path / "run")[0])  # the checkpoint was staged
    assert any((tmp_path / "run" / "wandb" / ".data").rglob("*"))  # where W&B staged it: the run's directory


def test_online_without_an_api_key_logs_offline_with_a_warning(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith("WANDB_")}
    out = run_with_env(
        *RUN, "logger.mode=online", f"hydra.run.dir={tmp_path}", env={**env, "HOME": str(tmp_path)}
    )
    assert out.returncode == 0, out.stderr
    assert "W&B online could not start (No API key configured." in out.stdout + out.stderr
    assert "logging offline to" in out.stdout + out.stderr
    (log,) = wandb_logs(tmp_path)
    assert len([h for h in wandb_records.history(log) if "fitness_mean" in h]) == 3


def test_online_without_a_network_falls_back_before_training(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith("WANDB_")}
    env.update(
        HOME=str(tmp_path), WANDB_API_KEY="0" * 40, WANDB_BASE_URL="http://127.0.0.1:9"
    )  # nothing there
    out = run_with_env(
        *RUN, "logger.mode=online", "logger.init_timeout_s=3", f"hydra.run.dir={tmp_path}", env=env
    )
    assert out.returncode == 0, out.stderr
    assert "W&B online could not start" in out.stdout + out.stderr
    assert len(wandb_logs(tmp_path)) == 1 and len(metrics(tmp_path)) == 3


def test_a_logger_that_fails_at_the_end_does_not_fail_a_finished_run(tmp_path):
    out = run_cli(
        *POINT_FAST, "logger._target_=tests.faulty_loggers.FailsAtTheEnd", f"hydra.run.dir={tmp_path}"
    )
    assert out.returncode == 0, out.stderr
    assert "the logger (FailsAtTheEnd) failed in finish (OSError: [Errno 28] No space left on device)" in (
        out.stdout + out.stderr
    )
    assert len(metrics(tmp_path)) == 3


def test_a_logger_that_cannot_start_stops_the_run_before_training(tmp_path):
    out = run_cli(
        *POINT_FAST, "logger._target_=tests.faulty_loggers.FailsToStart", f"hydra.run.dir={tmp_path}"
    )
    assert out.returncode == 1
    (line,) = out.stderr.strip().splitlines()
    assert line == (
        "error: the logger (FailsToStart) could not start: ConnectionError: the tracker's server refused the "
        f"connection; {tmp_path} holds no checkpoint, so there is nothing to continue: start the run again"
    )
    assert not (tmp_path / "metrics.jsonl").exists()


def fill(disk: Path, leave: int) -> None:
    """Fill the mounted ``disk`` but for ``leave`` bytes."""
    with open(disk / "filler", "wb") as f:
        f.write(b"\0" * (shutil.disk_usage(disk).free - leave))
    assert shutil.disk_usage(disk).free == leave


@pytest.mark.parametrize("leave", [0, 128 * 1024])  # full from the start; full within the run
def test_wandb_on_a_full_disk_stops_in_one_warning_and_the_run_finishes(tmp_path, mounted_tmpfs, leave):
    disk = mounted_tmpfs("size=1m")
    fill(disk, leave)
    out = run_cli(*RUN, f"logger.dir={disk}", f"hydra.run.dir={tmp_path / 'run'}")
    assert out.returncode == 0, out.stderr
    said = out.stdout + out.stderr
    assert "Logging error" not in said and "Traceback" not in said, said  # was 242 lines of them
    (warning,) = [line for line in said.splitlines() if "WARNING" in line]
    assert re.search(
        rf"W&B logging stopped at generation \d: the disk holding {re.escape(str(disk))}/wandb is full "
        r"\([\d,]+ bytes free\); the run goes on, its directory holds every output$",
        warning,
    ), warning
    assert [r["generation"] for r in metrics(tmp_path / "run")] == [0, 1, 2]
    assert len(list(disk.glob("wandb/offline-run-*/run-*.wandb"))) == 1  # what W&B wrote is still there
