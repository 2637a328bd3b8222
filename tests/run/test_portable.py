"""``portable=true``: the same numbers whichever kernels the machine's libraries would pick."""

import os
import subprocess
import sys

import pytest

from qe.run.config import ConfigError
from qe.run.launch import train
from qe.run.outputs import RunOutputs
from qe.run.portable import cpu_flags, pinned_environment
from qe.run.trainer import TIMING_KEYS
from tests.conftest import POINT_FAST, ROOT

pytestmark = pytest.mark.skipif(
    not {"avx2", "fma"} <= cpu_flags(), reason="portable=true needs an x86-64 CPU with AVX2 and FMA"
)


def run(run_dir, *args, **env):
    cmd = [sys.executable, str(ROOT / "train.py"), *POINT_FAST, *args, f"hydra.run.dir={run_dir}"]
    out = subprocess.run(
        cmd, cwd=ROOT, capture_output=True, text=True, timeout=300, env={**os.environ, **env}
    )
    assert out.returncode == 0, out.stderr
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in RunOutputs(run_dir).read_metrics()]


def test_portable_runs_agree_whatever_kernels_the_environment_asks_for(tmp_path):
    plain = run(tmp_path / "plain", "portable=true")
    other = run(
        tmp_path / "other", "portable=true", OPENBLAS_CORETYPE="Sandybridge", ATEN_CPU_CAPABILITY="default"
    )
    two = run(tmp_path / "two", "portable=true", "workers=2")
    assert plain == other == two and len(plain) == 3


def test_a_portable_run_equals_one_pinned_by_hand(tmp_path):
    """What an AVX2 machine computes: its libraries pick these kernels themselves."""
    by_hand = {k: v for k, v in pinned_environment().items() if k != "QE_PORTABLE"}
    assert run(tmp_path / "portable", "portable=true") == run(tmp_path / "by_hand", **by_hand)


def test_portable_only_in_a_config_file_is_refused(compose_cfg, tmp_path):
    cfg = compose_cfg(*POINT_FAST, "portable=true")
    with pytest.raises(ConfigError, match="must be given on the command line"):
        train(cfg, str(tmp_path))
    assert not (tmp_path / "checkpoint.pt").exists()
