"""A run directory from elsewhere is data: reading it (``qe.analysis.report``, ``qe.analysis.render``)
never runs its code."""

import base64
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest
from omegaconf import OmegaConf

from qe.analysis.outcomes import fall_back_shares
from qe.analysis.runs import Run
from qe.analysis.trust import UntrustedConfig, check_trusted
from qe.run.config import conf_targets, targets
from tests.conftest import OTHER_METHODS, POINT_FAST, ROOT, run_cli


class Touch:
    """Unpickling this creates ``path``: the proof that a payload ran."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return os.system, (f"touch {self.path}",)


def payload(marker) -> dict:
    """Standard targets only, past Hydra's own block list: torch.load unpickles the bytes it is given."""
    data = base64.b64encode(pickle.dumps(Touch(marker))).decode()
    inner = {"_target_": "base64.b64decode", "s": data}
    return {
        "_target_": "torch.load",
        "weights_only": False,
        "f": {"_target_": "io.BytesIO", "initial_bytes": inner},
    }


def plant(run_dir, where: str, marker) -> None:
    """Put the payload into a run's .hydra/config.yaml: at ``where`` itself, or (``via:KEY``) at a node
    elsewhere that ``KEY`` points to by interpolation."""
    path = run_dir / ".hydra" / "config.yaml"
    cfg = OmegaConf.load(path)
    if where.startswith("via:"):
        cfg.stash = payload(marker)
        OmegaConf.update(cfg, where[4:], "${stash}", force_add=True)
    else:
        OmegaConf.update(cfg, where, payload(marker), force_add=True)
    OmegaConf.save(cfg, path)


@pytest.fixture
def snapshot_run(compose_cfg, tmp_path):
    """A run directory with a config and one population snapshot on both sides of the wall."""
    (tmp_path / ".hydra").mkdir()
    OmegaConf.save(compose_cfg("objective=quality_evolvability"), tmp_path / ".hydra" / "config.yaml")
    rng = np.random.default_rng(0)
    bc = rng.normal(size=(50, 2)) + [5.0, 0.0]
    (tmp_path / "population").mkdir()
    np.savez(tmp_path / "population" / "gen_00001.npz", fitness=bc[:, 0], bc=bc, escaped=bc[:, 0] > 5.5)
    return tmp_path


def shares(run_dir, trusted=()):
    """The fall-back analysis of a run directory: what rebuilds its objectives and ranker."""
    raw = OmegaConf.to_container(OmegaConf.load(run_dir / ".hydra" / "config.yaml"), resolve=False)
    return fall_back_shares(Run(run_dir, raw, [{"generation": 1}]), "escaped", trusted)


@pytest.mark.parametrize(
    "where",
    [
        "objective.ranker.extra",
        "objective.objectives.fitness.extra",
        "via:objective.ranker.normalization",
        "objective.objectives.evolvability",
    ],
)
def test_a_payload_in_a_runs_objectives_is_refused_and_never_runs(snapshot_run, where):
    marker = snapshot_run / "MARKER"
    plant(snapshot_run, where, marker)
    with pytest.raises(UntrustedConfig, match=r"'torch.load' is not one of this project's classes.*--trust"):
        shares(snapshot_run)
    assert not marker.exists()


def test_a_target_the_user_trusts_is_built(snapshot_run):
    cfg = OmegaConf.load(snapshot_run / ".hydra" / "config.yaml")
    cfg.objective.objectives.fitness = {"_target_": "docs.examples.spread.Spread"}
    OmegaConf.save(cfg, snapshot_run / ".hydra" / "config.yaml")
    with pytest.raises(UntrustedConfig, match="docs.examples.spread.Spread"):
        shares(snapshot_run)
    [row] = shares(snapshot_run, trusted=("docs.examples.spread.Spread",))
    assert row["generation"] == 1


def test_targets_are_found_in_nested_nodes_and_lists():
    node = {"a": {"_target_": "x.Y", "b": [{"_target_": "z.W"}, 1]}, "c": 2}
    assert list(targets(node)) == [("a._target_", "x.Y"), ("a.b[0]._target_", "z.W")]
    with pytest.raises(UntrustedConfig, match=r"a.b\[0\]._target_='z.W'"):
        check_trusted(node, "", trusted=("x.Y",))
    check_trusted(node, "", trusted=("x.Y", "z.W"))


@pytest.mark.parametrize("objective", OTHER_METHODS)
def test_every_target_the_project_configs_compose_is_the_projects_own(compose_cfg, objective):
    cfg = compose_cfg(f"objective={objective}", "env=deceptive_ant", "logger=wandb")
    found = {t for _, t in targets(OmegaConf.to_container(cfg, resolve=True))}
    assert found and found <= set(conf_targets()), found - set(conf_targets())


def test_report_refuses_a_payload_in_one_line_and_reads_a_cut_metrics_line(tmp_path):
    widths = "env.task.make_env.trap.width=0.0857143,0.3"
    out = run_cli(
        "-m", *POINT_FAST, "output.population_every=1", widths, f"hydra.sweep.dir={tmp_path / 'sweep'}"
    )
    assert out.returncode == 0, out.stderr
    first, second = sorted(p for p in (tmp_path / "sweep").iterdir() if p.is_dir())
    metrics = first / "metrics.jsonl"
    metrics.write_text(metrics.read_text()[:-30])  # what a run killed while appending leaves

    def report(*args):
        cmd = [
            sys.executable,
            "-m",
            "qe.analysis.report",
            str(tmp_path / "sweep"),
            "--out",
            str(tmp_path / "r"),
            "--by",
            "env.task.make_env.trap.width",
            *args,
        ]
        return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)

    ok = report()
    assert ok.returncode == 0, ok.stderr
    assert f"{metrics}: left out line 3" in ok.stderr
    summary = (tmp_path / "r" / "summary.md").read_text()
    assert "| QE-ES | 1 | 2 |" in summary  # the cut run counts, with the two rows it holds

    marker = tmp_path / "MARKER"
    plant(second, "via:objective.ranker.normalization", marker)
    refused = report()
    assert refused.returncode == 2
    assert (
        refused.stderr.strip().splitlines()[-1].startswith("error: objective.ranker.normalization._target_=")
    )
    assert "Traceback" not in refused.stderr and not marker.exists()
