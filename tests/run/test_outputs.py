"""RunOutputs: metrics appended a line at a time, cut lines, rewritten rows, atomic checkpoints, fallbacks."""

import numpy as np
import torch

from qe.run.outputs import RunOutputs


def test_metrics_append_read_and_rewrite(tmp_path):
    out = RunOutputs(tmp_path, keep_checkpoints=0)
    for g in range(4):
        out.append_metrics({"generation": g, "fitness_mean": g / 2})
    assert [r["generation"] for r in out.read_metrics()] == [0, 1, 2, 3]
    out.write_metrics(out.read_metrics()[:2])  # what a resume does, from the checkpoint's rows
    assert out.read_metrics() == [
        {"generation": 0, "fitness_mean": 0.0},
        {"generation": 1, "fitness_mean": 0.5},
    ]


def test_a_metrics_line_cut_short_is_left_out(tmp_path):
    out = RunOutputs(tmp_path, keep_checkpoints=0)
    out.append_metrics({"generation": 0})
    with open(out.metrics_path, "a") as f:
        f.write('{"generation": 1, "fit')
    assert out.read_metrics() == [{"generation": 0}]
    out.write_metrics(out.read_metrics())  # a resume rewrites the rows it holds: the cut line goes
    assert out.metrics_path.read_text() == '{"generation": 0}\n'


def test_checkpoints_are_kept_as_links_and_a_damaged_one_falls_back(tmp_path):
    out = RunOutputs(tmp_path, keep_checkpoints=2)
    for g in range(4):
        out.save_checkpoint({"generation": g, "center": torch.full((3,), float(g))})
    kept = sorted(p.name for p in out.checkpoints_dir.iterdir())
    assert kept == ["gen_00002.pt", "gen_00003.pt"]
    assert (out.checkpoints_dir / "gen_00003.pt").stat().st_ino == out.checkpoint_path.stat().st_ino
    assert out.load_checkpoint()["generation"] == 3
    out.checkpoint_path.unlink()
    (out.checkpoints_dir / "gen_00003.pt").write_bytes(b"not a checkpoint")
    assert out.load_checkpoint()["generation"] == 2 and out.has_checkpoint()
    assert not list(tmp_path.rglob("*.tmp"))


def test_population_snapshots_round_trip(tmp_path):
    out = RunOutputs(tmp_path)
    path = out.save_population(7, {"fitness": torch.arange(4.0), "bc": torch.ones(4, 2)})
    assert path.name == "gen_00007.npz"
    with np.load(path) as data:
        assert data["fitness"].tolist() == [0, 1, 2, 3] and data["bc"].shape == (4, 2)
