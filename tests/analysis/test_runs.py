"""Runs read back from their directories: an older run's config gets the keys added since; every file
and value of a run from elsewhere is checked before it is used."""

import json
import os

import numpy as np
import pytest
from omegaconf import OmegaConf

from qe.analysis.outcomes import selection_of
from qe.analysis.runs import BadRun, find_runs, with_added_keys
from qe.run.files import UnsafeFile
from tests.run.test_files import ALIAS_BOMB


def test_a_key_added_since_is_filled_with_the_value_the_run_had():
    ranker = {"_target_": "qe.algorithm.rankers.NSGA2Ranker", "normalization": "front"}
    robot = {"_target_": "qe.envs.PointEnv", "diagnostics": False}
    config = {"objective": {"ranker": ranker}, "env": {"task": {"make_env": robot}}}
    out = with_added_keys(config)
    assert out["objective"]["ranker"] == {"_target_": "qe.algorithm.rankers.NSGA2Ranker",
                                          "normalization": "front", "crowding": True}  # fmt: skip
    assert out["env"]["task"]["make_env"]["diagnostics"] is False  # a value the run set is kept


def test_only_the_part_the_key_belongs_to_gets_it():
    config = {"objective": {"ranker": {"_target_": "qe.algorithm.rankers.ScalarRanker", "mode": "raw"}}}
    assert "crowding" not in with_added_keys(config)["objective"]["ranker"]
    assert with_added_keys({"seed": 0}) == {"seed": 0}


def test_an_older_qe_es_run_is_rebuilt_with_the_ranking_it_had(tmp_path):
    run_dir = tmp_path / "run"
    (run_dir / ".hydra").mkdir(parents=True)
    ranker = {"_target_": "qe.algorithm.rankers.NSGA2Ranker", "normalization": "population"}
    objectives = {
        "fitness": {"_target_": "qe.objectives.Fitness"},
        "evolvability": {"_target_": "qe.objectives.VarianceEvolvability", "centered_bc_ranks": False},
    }
    method = {"name": "quality_evolvability", "objectives": objectives, "ranker": ranker}
    config = {"seed": 3, "env": {"name": "point"}, "objective": method}
    OmegaConf.save(OmegaConf.create(config), run_dir / ".hydra" / "config.yaml")
    (run_dir / "metrics.jsonl").write_text(json.dumps({"generation": 0, "fitness_mean": 1.0}) + "\n")
    [run] = find_runs([tmp_path])
    assert run.seed == 3 and selection_of(run).ranker.crowding is True


def handmade_run(root, config: dict | None = None, rows: list | None = None):
    """A run directory written by hand: a config, two metrics rows and a snapshot on both sides."""
    run_dir = root / "run"
    (run_dir / ".hydra").mkdir(parents=True)
    config = config or {"seed": 3, "env": {"name": "deceptive_point"}, "objective": {"name": "es"}}
    OmegaConf.save(OmegaConf.create(config), run_dir / ".hydra" / "config.yaml")
    rows = rows or [{"generation": g, "fitness_mean": 1.0 + g, "evolvability": 0.1, "escaped_frac": 0.5}
                    for g in range(2)]  # fmt: skip
    (run_dir / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (run_dir / "population").mkdir()
    bc = np.random.default_rng(0).normal(size=(8, 2))
    np.savez(run_dir / "population" / "gen_00001.npz", fitness=bc[:, 0], bc=bc, escaped=bc[:, 0] > 0)
    return run_dir


def test_a_metrics_row_with_values_of_the_wrong_kind_is_left_out_and_named(tmp_path, capsys):
    rows = [
        {"generation": 0, "fitness_mean": 1.0},
        {"generation": "1", "fitness_mean": 2.0},
        {"generation": 2, "fitness_mean": [3]},
        {"generation": 3, "fitness_mean": 4.0, "escaped_frac": "x"},
        {"generation": 4, "fitness_mean": None},
    ]
    handmade_run(tmp_path, rows=rows)
    [run] = find_runs([tmp_path])
    assert [r["generation"] for r in run.rows] == [0, 4]  # null reads as NaN, a number
    assert "left out line 2, 3, 4 (not a metrics row" in capsys.readouterr().err


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("seed", "abc", r"config.yaml: seed='abc' is not an integer"),
        ("seed", True, r"seed=True is not an integer"),
        ("env", {"name": {"a": 1}}, r"env.name is a dict; a run's env.name is a name"),
        ("env", {"name": "/abs/path"}, r"env.name='/abs/path' is not a file name"),
        ("objective", {"name": "../.."}, r"objective.name='../..' is not a file name"),
    ],
)
def test_a_config_value_of_the_wrong_kind_is_one_line(tmp_path, key, value, message):
    config = {"seed": 3, "env": {"name": "deceptive_point"}, "objective": {"name": "es"}, key: value}
    handmade_run(tmp_path, config)
    with pytest.raises(ValueError, match=message):
        find_runs([tmp_path])


def test_a_runs_files_are_read_only_as_bounded_regular_files(tmp_path):
    run_dir = handmade_run(tmp_path)
    config = run_dir / ".hydra" / "config.yaml"
    config.write_text(ALIAS_BOMB)
    with pytest.raises(UnsafeFile, match="holds a YAML alias"):
        find_runs([tmp_path])
    config.write_text("- a list\n")
    with pytest.raises(BadRun, match="does not hold a mapping"):
        find_runs([tmp_path])
    config.unlink()
    handmade_config = {"seed": 1, "env": {"name": "p"}, "objective": {"name": "es"}}
    OmegaConf.save(OmegaConf.create(handmade_config), config)
    metrics = run_dir / "metrics.jsonl"
    metrics.unlink()
    metrics.symlink_to("/dev/zero")
    with pytest.raises(UnsafeFile, match="metrics.jsonl is a symbolic link"):
        find_runs([tmp_path])
    metrics.unlink()
    os.mkfifo(metrics)
    with pytest.raises(UnsafeFile, match="metrics.jsonl is not a regular file"):
        find_runs([tmp_path])


@pytest.mark.parametrize(
    "geometry, message",
    [
        ({"boxes": [[0, 1, 2]]}, "boxes is not rows of 4 finite numbers"),
        ({"boxes": [[0, 1, 2, "x"]]}, "boxes is not rows of 4 finite numbers"),
        ({"start": [0, float("nan")]}, "start is not 2 finite numbers"),
        ([1, 2], "does not hold a mapping"),
    ],
)
def test_a_malformed_geometry_is_one_line(tmp_path, geometry, message):
    run_dir = handmade_run(tmp_path)
    (run_dir / "geometry.json").write_text(json.dumps(geometry))
    [run] = find_runs([tmp_path])
    with pytest.raises(BadRun, match=message):
        run.geometry()
    (run_dir / "geometry.json").write_text(json.dumps({"boxes": [[0, 1, 2, 3]], "goal": [1, 2], "x": {}}))
    assert run.geometry() == {"boxes": [[0.0, 1.0, 2.0, 3.0]], "goal": [1.0, 2.0]}


def test_a_malformed_snapshot_is_one_line(tmp_path):
    run_dir = handmade_run(tmp_path)
    [run] = find_runs([tmp_path])
    assert run.last_population()["bc"].shape == (8, 2)
    snap = run_dir / "population" / "gen_00002.npz"
    np.savez(snap, bc=np.zeros((8, 2)), fitness=np.zeros(3))
    with pytest.raises(
        BadRun, match=r"gen_00002.npz: fitness \(float64, shape \(3,\)\) is not one number per"
    ):
        run.last_population()
    np.savez(snap, bc=np.zeros(8))
    with pytest.raises(BadRun, match="bc is not a 2-D array"):
        run.last_population()
    np.savez(snap, bc=np.zeros((8, 2)), names=np.array([object()] * 8, dtype=object))
    with pytest.raises(BadRun, match="not a readable snapshot: Object arrays cannot be loaded"):
        run.last_population()
    (run_dir / "population" / "gen_odd.npz").write_text("not a snapshot name: left alone")
    snap.unlink()
    assert [g for g, _ in run.populations()] == [1]
