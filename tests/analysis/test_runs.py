"""Runs read back from their directories: an older run's config gets the keys added since."""

import json

from omegaconf import OmegaConf

from qe.analysis.outcomes import selection_of
from qe.analysis.runs import find_runs, with_added_keys


def test_a_key_added_since_is_filled_with_the_value_the_run_had():
    ranker = {"_target_": "qe.algorithm.rankers.NSGA2Ranker", "normalization": "front"}
    robot = {"_target_": "envs.PointEnv", "diagnostics": False}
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
        "fitness": {"_target_": "objectives.Fitness"},
        "evolvability": {"_target_": "objectives.VarianceEvolvability", "centered_bc_ranks": False},
    }
    method = {"name": "quality_evolvability", "objectives": objectives, "ranker": ranker}
    config = {"seed": 3, "env": {"name": "point"}, "objective": method}
    OmegaConf.save(OmegaConf.create(config), run_dir / ".hydra" / "config.yaml")
    (run_dir / "metrics.jsonl").write_text(json.dumps({"generation": 0, "fitness_mean": 1.0}) + "\n")
    [run] = find_runs([tmp_path])
    assert run.seed == 3 and selection_of(run).ranker.crowding is True
