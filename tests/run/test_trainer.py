"""The trainer: one loop for every strategy, built directly from parts (no config) and from configs; its
checkpoint is composed of its parts' states, a resume restores every part, and a resume of another seed
or method is refused."""

import copy
import time

import numpy as np
import pytest
import torch

from qe.algorithm.es import Sampling
from qe.algorithm.meta import MetaPopulation
from qe.algorithm.noise import NoiseTable
from qe.algorithm.open_es import OpenES
from qe.algorithm.rankers import ScalarRanker, WeightedRanker
from qe.algorithm.selection import Selection
from qe.evaluation.records import Evaluation
from qe.evaluation.tasks import FunctionTask
from qe.objectives import Fitness, Novelty
from qe.parts import Part
from qe.run.config import ConfigError
from qe.run.launch import train
from qe.run.outputs import RunOutputs
from qe.run.trainer import TIMING_KEYS, Trainer, population_metrics
from qe.seeding import INIT_STREAM, generator
from tests.conftest import POINT_FAST, run_cli

STATEFUL = ("objective=es", "objective.objectives.fitness._target_=tests.stateful_objectives.ArchiveBonus")


def direct_trainer(strategy_cls=OpenES, generations=4, **strategy_kwargs) -> Trainer:
    """A trainer built from parts in Python, as a user composing their own run would: ES on a function."""
    task = FunctionTask("qe.envs.functions:sphere", dim=6, init_std=1.0)
    objectives = {"fitness": Fitness()}
    kwargs = (
        {"novelty": objectives.setdefault("novelty", Novelty(k=3, archive_add="center", distance="plain"))}
        if strategy_kwargs
        else {}
    )
    sampling = Sampling(population=40, sigma=0.1, center_episodes=2, seed=0, noise=NoiseTable(10_000, seed=1))
    strategy = strategy_cls(
        init_params=task.init_params, sampling=sampling, optimizer=ADAM, **strategy_kwargs, **kwargs
    )
    ranker = WeightedRanker([1.0, 0.0]) if strategy_kwargs else ScalarRanker(mode="centered_ranks")
    return Trainer(
        strategy, task, Selection(objectives, ranker), generations, population_every=2, progress=False
    )


def ADAM(params):
    return torch.optim.Adam(params, lr=0.05)


def test_a_trainer_built_from_parts_runs_its_loop_and_ascends():
    trainer = direct_trainer()
    trainer.start()
    rows = trainer.run()
    assert [r["generation"] for r in rows] == [0, 1, 2, 3] and trainer.generation == 4
    assert rows[-1]["fitness_mean"] > rows[0]["fitness_mean"]  # sphere: towards θ = 1
    assert rows[-1]["env_steps"] == 0 and rows[-1]["invalid_episodes"] == 0  # a function task: no env steps
    assert trainer.outputs is None and trainer.state_dict()["generation"] == 4


class SlowRecord(Part):
    """A logger whose ``update`` (a generation's record, on the main rank) takes ``seconds``."""

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds

    def update(self, gen) -> None:
        time.sleep(self.seconds)


def test_wall_time_counts_each_generations_record_so_a_rank_ahead_cannot_hide_it():
    # With several workers the other ranks start the next generation while the main rank records this
    # one (metrics, checkpoint, logger): a clock that skipped the record would show them working for free.
    trainer = direct_trainer(generations=3)
    trainer.logger = SlowRecord(0.5)
    trainer.start()
    rows = trainer.run()
    assert all(b["wall_s"] - a["wall_s"] >= 0.5 for a, b in zip(rows, rows[1:], strict=False))
    assert rows[0]["wall_s"] < 0.5  # the first generation of a process: no record before it


def test_the_same_loop_runs_a_meta_population_and_measures_each_centre_once():
    trainer = direct_trainer(MetaPopulation, generations=3, agents=3)
    trainer.start()
    rows = trainer.run()
    novelty = trainer.selection.objectives["novelty"]
    # each agent's θ0, then each generation's updated centre: every measurement observed once
    assert [r["novelty_archive_size"] for r in rows] == [4.0, 5.0, 6.0] and len(novelty.archive) == 6
    assert {r["agent"] for r in rows} <= {0, 1, 2}


def test_a_trainers_state_resumes_a_fresh_one_exactly():
    full = direct_trainer(generations=4)
    full.start()
    full.run()
    cut = direct_trainer(generations=2)
    cut.start()
    cut.run()
    resumed = direct_trainer(generations=4)
    resumed.load_state_dict(copy.deepcopy(cut.state_dict()))  # as torch.save and torch.load give it
    resumed.start()
    resumed.run()
    assert rows_of_trainer(resumed) == rows_of_trainer(full)
    assert torch.equal(resumed.strategy.center, full.strategy.center)


def rows_of_trainer(trainer):
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in trainer.rows]


def rows_of(trainer):
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in trainer.outputs.read_metrics()]


def test_checkpoint_holds_each_parts_state(compose_cfg, tmp_path):
    cfg = compose_cfg(*STATEFUL, *POINT_FAST, "output.histogram=false", "env.task.obs_record_prob=0.2")
    trainer = train(cfg, str(tmp_path))
    state = RunOutputs(tmp_path).load_checkpoint()
    assert state["format"] == 5 and state["generation"] == 3 and state["config"]["seed"] == 0
    assert torch.equal(state["center"], trainer.strategy.center)
    assert (
        state["config"]["objective.objectives.fitness._target_"] == "tests.stateful_objectives.ArchiveBonus"
    )
    assert state["config"]["strategy._target_"] == "qe.algorithm.open_es.OpenES"
    archive = state["selection"]["objectives"]["fitness"]
    assert archive["generations"] == [0, 1, 2] and archive["archive"].shape == (3, 2)
    assert torch.equal(state["task"]["obs_norm"]["sum"], trainer.task.obs_norm.sum)
    assert float(state["task"]["obs_norm"]["count"]) > 350  # at least one recorded 350-step episode
    assert state["strategy"]["optimizer"]["state"]


def test_a_run_starts_from_the_seeds_theta0(compose_cfg, tmp_path):
    trainer = train(compose_cfg("objective=es", *POINT_FAST, "generations=0", "seed=3"), str(tmp_path))
    assert torch.equal(trainer.strategy.center, trainer.task.init_params(generator(3, 0, INIT_STREAM)))


def test_stateful_run_resumed_equals_an_uninterrupted_one(compose_cfg, tmp_path):
    full = train(compose_cfg(*STATEFUL, *POINT_FAST, "generations=4"), str(tmp_path / "full"))
    train(compose_cfg(*STATEFUL, *POINT_FAST, "generations=2"), str(tmp_path / "cut"))
    resumed = train(compose_cfg(*STATEFUL, *POINT_FAST, "generations=4"), str(tmp_path / "cut"))
    assert rows_of(resumed) == rows_of(full) and torch.equal(resumed.strategy.center, full.strategy.center)
    assert resumed.selection.objectives["fitness"].generations == [0, 1, 2, 3]


def test_without_the_objectives_state_the_resumed_run_differs(compose_cfg, tmp_path):
    """The control for the test above: the archive matters, so losing it would be seen."""
    full = train(compose_cfg(*STATEFUL, *POINT_FAST, "generations=4"), str(tmp_path / "full"))
    train(compose_cfg(*STATEFUL, *POINT_FAST, "generations=2"), str(tmp_path / "cut"))
    outputs = RunOutputs(tmp_path / "cut", keep_checkpoints=0)
    state = outputs.load_checkpoint()
    state["selection"]["objectives"]["fitness"] = {
        "archive": torch.zeros(0, 2, dtype=torch.float64),
        "generations": [],
    }
    outputs.save_checkpoint(state)
    for old in (tmp_path / "cut" / "checkpoints").glob("*.pt"):
        old.unlink()
    resumed = train(compose_cfg(*STATEFUL, *POINT_FAST, "generations=4"), str(tmp_path / "cut"))
    assert not torch.equal(resumed.strategy.center, full.strategy.center)


@pytest.mark.parametrize(
    "override, message",
    [
        ("seed=1", "seed 0 there, 1 here"),
        ("objective=quality_evolvability", "objective.name 'es' there, 'quality_evolvability' here"),
    ],
)
def test_a_resume_of_another_seed_or_method_is_refused(compose_cfg, tmp_path, override, message):
    train(compose_cfg("objective=es", *POINT_FAST, "generations=1"), str(tmp_path))
    before = RunOutputs(tmp_path).read_metrics()
    with pytest.raises(
        ConfigError, match=f"holds another run .*{message.replace('(', '.').replace(')', '.')}"
    ):
        train(compose_cfg("objective=es", *POINT_FAST, "generations=2", override), str(tmp_path))
    assert RunOutputs(tmp_path).read_metrics() == before


def test_a_refused_resume_is_one_line_and_exit_2(compose_cfg, tmp_path):
    train(compose_cfg("objective=es", *POINT_FAST, "generations=1"), str(tmp_path))
    out = run_cli("objective=es", *POINT_FAST, "generations=2", "seed=5", f"hydra.run.dir={tmp_path}")
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    assert "holds another run (seed 0 there, 5 here)" in out.stderr


def test_a_snapshot_holds_what_rebuilds_each_offspring_and_the_step(compose_cfg, tmp_path):
    diagnosed = ["env.task.make_env.diagnostics=true", "env.task.extra_keys=[escaped,distance,at_rest]"]
    cfg = compose_cfg(*POINT_FAST, "objective=quality_evolvability", "generations=2", *diagnosed)
    trainer = train(cfg, str(tmp_path))
    with np.load(tmp_path / "population" / "gen_00000.npz") as data:
        snap = {k: torch.as_tensor(data[k]) for k in data.files}
    noise = NoiseTable(cfg.noise.size, cfg.noise.seed)
    eps = noise.get(snap["noise_offset"], snap["center"].numel()).double() * snap["noise_sign"][:, None]
    grad = (snap["utilities"][:, None] * eps).sum(0) / (cfg.population * cfg.sigma)
    assert float(grad.norm()) == pytest.approx(trainer.rows[0]["grad_norm"], rel=1e-5)  # g = Σ u s ε / (P σ)
    step = trainer.strategy.center - snap["center"]  # Adam's first step: along g, element by element
    assert float(torch.nn.functional.cosine_similarity(step.double(), grad, dim=0)) > 0.5
    assert snap["utilities"].shape == snap["fitness"].shape == (cfg.population,)
    row = trainer.rows[0]
    assert row["distance_mean"] == pytest.approx(float(snap["bc"].norm(dim=1).mean()), rel=1e-5)
    assert row["at_rest_mean"] == pytest.approx(float(snap["at_rest"].double().mean()))
    assert "episode_length_mean" not in row and 0.0 <= row["identical_bc_share"] <= 1.0


def test_identical_bcs_are_counted_among_the_valid_offspring():
    bc = torch.tensor([[0.0, 0.0], [0.0, 0.0], [1.0, 2.0], [3.0, 4.0], [1.0, 2.0], [3.0, 4.0]])
    invalid = torch.tensor([False] * 5 + [True])  # its BC, a copy of a valid one's, is not counted
    ev = Evaluation(torch.arange(6), torch.arange(6.0), bc, {"speed": torch.arange(6.0), "invalid": invalid})
    row = population_metrics(ev)
    assert row["identical_bc_share"] == pytest.approx(4 / 5)
    assert row["speed_mean"] == pytest.approx(2.0) and row["invalid_episodes"] == 1
