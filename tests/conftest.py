import os
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_module

from qe.run.config import group_options

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("WANDB_MODE", "offline")


def _method(name: str):
    with initialize_config_module("qe.conf", version_base="1.3"):
        return compose("config", overrides=[f"objective={name}"])


METHODS = group_options("objective")  # every method the config offers
COLORS = {m: _method(m).objective.color for m in METHODS}  # each method's colour in the figures
ME_METHODS = [m for m in METHODS if "phases" in _method(m).objective]  # ME-ES and kin: a MAP-Elites archive
NOVELTY_METHODS = [  # Conti et al.'s kin
    m for m in METHODS if "novelty" in _method(m).objective.objectives and m not in ME_METHODS
]
OTHER_METHODS = [m for m in METHODS if m not in NOVELTY_METHODS + ME_METHODS]  # ES and the evolvability ones
ENVS = group_options("env")
POINT_ENVS = [e for e in ENVS if e.endswith("point") or e == "point"]

# Small and fast: a run of these settings takes well under a second per generation.
FAST = [
    "workers=1",
    "logger=local",
    "population=64",
    "generations=3",
    "center_episodes=2",
    "progress=false",
    "noise.size=200000",
    "output.population_every=2",
]
# FAST on a point robot: its 64 offspring and 2 centre episodes in one wave of 66 slots (the default 503
# slots would step mostly idle robots; the slot count changes the speed only, tests/envs/test_point.py).
POINT_FAST = [*FAST, "env.task.batch_size=66"]


@pytest.fixture
def compose_cfg():
    def _compose(*overrides: str):
        with initialize_config_module("qe.conf", version_base="1.3"):
            return compose("config", overrides=list(overrides))

    return _compose


def refuse_in_process(*args: str):
    """``train.py *args`` as ``qe.run.cli.main`` runs it, in this process, for a command the CLI refuses
    before any work (exit 2): the same parsing, checks, line and exit code as ``run_cli``, without a
    fresh interpreter's imports. Returns (exit code, stdout, stderr); the logging handlers Hydra adds
    and ``sys.argv`` are put back. Refusals a fresh process must show (nothing printed while the run's
    modules load) are tested with ``run_cli``.
    """
    import contextlib
    import io
    import logging

    from qe.run import cli

    root, argv = logging.getLogger(), sys.argv
    handlers, level = list(root.handlers), root.level
    out, err = io.StringIO(), io.StringIO()
    code = 0
    try:
        sys.argv = [str(ROOT / "train.py"), *args]
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            cli.main()
    except SystemExit as stop:
        code = stop.code if isinstance(stop.code, int) else 1
    finally:
        sys.argv = argv
        for handler in root.handlers:
            if handler not in handlers:
                handler.close()
        root.handlers[:], root.level = handlers, level
    return code, out.getvalue(), err.getvalue()


def run_cli(*args: str, cwd: Path | None = None, timeout: float = 300):
    import subprocess

    return subprocess.run(
        [sys.executable, str(ROOT / "train.py"), *args],
        cwd=cwd or ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def sweep_and_report(root: Path, *args: str, by: str | None = None) -> Path:
    """A real multirun into ``root`` (``train.py -m *args``), then ``python -m qe.analysis.report root``
    (``--by by``)."""
    import subprocess

    out = run_cli("-m", *args, f"hydra.sweep.dir={root}", timeout=600)
    assert out.returncode == 0, out.stderr
    report = subprocess.run(
        [sys.executable, "-m", "qe.analysis.report", str(root), *(["--by", by] if by else [])],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert report.returncode == 0, report.stderr
    return root


@pytest.fixture
def mounted_tmpfs(tmp_path):
    """``mount(options)`` mounts a tmpfs at a new folder and returns it (skips where this machine does
    not allow mounting); every mount is undone at the end."""
    import subprocess

    mounts = []

    def mount(options: str) -> Path:
        where = tmp_path / f"tmpfs{len(mounts)}"
        where.mkdir()
        out = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], capture_output=True
        )
        if out.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {out.stderr.decode().strip()}")
        mounts.append(where)
        return where

    yield mount
    for where in mounts:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)
