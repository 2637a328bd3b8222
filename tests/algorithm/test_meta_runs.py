"""The novelty methods in real runs: every config trains, NSRA-ES's state (archive, weight, and its five
agents' centres and optimizers) survives a resume bit for bit with 1 and 2 workers, and the archive size
and the weight reach metrics.jsonl and W&B."""

import json

import pytest
import torch

from qe.run.launch import train
from qe.run.trainer import TIMING_KEYS
from tests.conftest import NOVELTY_METHODS, POINT_FAST, run_cli
from tests.run.loggers import wandb_records

CONTI = ("novelty", "novelty_fitness", "novelty_fitness_adaptive")
NSRA = ("objective=novelty_fitness_adaptive", "objective.ranker.patience=1", "objective.ranker.delta=0.3")


def rows_of(trainer):
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in trainer.outputs.read_metrics()]


@pytest.mark.parametrize("objective", NOVELTY_METHODS)
def test_each_novelty_method_trains_and_grows_its_archive(compose_cfg, tmp_path, objective):
    trainer = train(
        compose_cfg(f"objective={objective}", *POINT_FAST, "output.histogram=false"), str(tmp_path)
    )
    rows = trainer.outputs.read_metrics()
    m = len(getattr(trainer.strategy, "agents", [None]))
    assert m == (5 if objective in CONTI else 1)  # Conti et al.'s M in the NS-ES configs
    # one agent: θ_t's BC once per generation; M agents: each θ^m_0, then the updated agent's centre
    expected = [1.0, 2.0, 3.0] if m == 1 else [m + 1.0, m + 2.0, m + 3.0]
    assert [r["novelty_archive_size"] for r in rows] == expected
    assert ("ranker_fitness_weight" in rows[0]) == (objective == "novelty_fitness_adaptive")
    assert len(trainer.selection.objectives["novelty"].archive) == expected[-1]


@pytest.mark.parametrize("workers", [1, 2])
def test_nsra_es_resumed_equals_an_uninterrupted_run(compose_cfg, tmp_path, workers):
    args = (*NSRA, *POINT_FAST, f"workers={workers}", "output.histogram=false")
    full = train(compose_cfg(*args, "generations=5"), str(tmp_path / "full"))
    train(compose_cfg(*args, "generations=2"), str(tmp_path / "cut"))
    resumed = train(compose_cfg(*args, "generations=5"), str(tmp_path / "cut"))
    assert rows_of(resumed) == rows_of(full) and torch.equal(resumed.strategy.center, full.strategy.center)
    weights = [r["ranker_fitness_weight"] for r in rows_of(full)]
    assert len(set(weights)) > 1, weights  # the schedule moved, so the resumed state mattered
    assert resumed.selection.ranker.state_dict() == full.selection.ranker.state_dict()
    assert torch.equal(
        resumed.selection.objectives["novelty"].archive, full.selection.objectives["novelty"].archive
    )


def test_archive_size_and_weight_are_logged_to_wandb(tmp_path):
    run = [o for o in POINT_FAST if o != "logger=local"]
    out = run_cli(*run, *NSRA, "logger=wandb", "logger.mode=offline", f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr
    (log,) = sorted(tmp_path.glob("wandb/offline-run-*/run-*.wandb"))
    logged = [h for h in wandb_records.history(log) if "fitness_mean" in h]
    rows = [json.loads(line) for line in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    assert (
        [h["novelty_archive_size"] for h in logged] == [r["novelty_archive_size"] for r in rows] == [6, 7, 8]
    )
    assert [h["ranker_fitness_weight"] for h in logged] == [r["ranker_fitness_weight"] for r in rows]
