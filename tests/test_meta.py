"""The meta-population (Conti et al.'s M agents): the choice by novelty, its determinism, what a
generation changes, the state, and the config checks."""

import pytest
import torch

from objectives import Fitness, Novelty
from qe.run.build import ConfigError
from qe.run.cli import train
from qe.evaluation.records import Evaluation
from qe.algorithm.meta import Agent, MetaPopulation, agents_state, best_center
from qe.run.outputs import RunOutputs
from qe.seeding import INIT_STREAM, generator
from qe.run.trainer import TIMING_KEYS

from .conftest import POINT_FAST, run_cli

NS = ("objective=novelty", "objective.agents=3", *POINT_FAST, "output.histogram=false")


def optimizer_tensors(agent: Agent) -> list[list[float]]:
    """Every tensor of an agent's optimizer state, as lists (empty for an agent never updated)."""
    return [t.tolist() for s in agent.optimizer.state_dict()["state"].values() for t in s.values()]


def measured(bc: list[list[float]], fitness: list[float]) -> Evaluation:
    return Evaluation(torch.arange(len(bc)), torch.tensor(fitness), torch.tensor(bc))


def population(bcs: list[list[list[float]]], archive: list[list[float]]) -> MetaPopulation:
    novelty = Novelty(k=1)
    novelty.add(torch.tensor(archive))
    agents = []
    for bc in bcs:
        center = torch.zeros(2)
        agents.append(Agent(center, torch.optim.Adam([center]), measured(bc, [0.0] * len(bc))))
    return MetaPopulation(agents, {"novelty": novelty})


def test_agents_are_chosen_in_proportion_to_their_novelty():
    # agent BCs (means of their episodes) at 1, 3 and 0 from the one archive entry: p = (1, 3, 0) / 4
    meta = population([[[1.0, 0.0], [1.0, 0.0]], [[0.0, 2.0], [0.0, 4.0]], [[0.0, 0.0]]], [[0.0, 0.0]])
    assert torch.allclose(meta.probabilities(), torch.tensor([0.25, 0.75, 0.0], dtype=torch.float64))
    picks = [meta.choose(seed=0, generation=g) for g in range(400)]
    assert 2 not in picks and 0.65 < picks.count(1) / 400 < 0.85
    assert picks == [meta.choose(seed=0, generation=g) for g in range(400)]  # (seed, generation) alone
    assert picks != [meta.choose(seed=1, generation=g) for g in range(400)]


def test_with_every_novelty_zero_the_choice_is_uniform():
    meta = population([[[0.0, 0.0]], [[0.0, 0.0]]], [[0.0, 0.0]])
    assert torch.equal(meta.probabilities(), torch.tensor([0.5, 0.5], dtype=torch.float64))


def test_agents_start_from_their_own_theta0_and_one_agent_is_the_plain_run():
    def init(gen):
        return torch.randn(4, generator=gen)

    meta = MetaPopulation.create(3, init, lambda p: torch.optim.Adam(p), 7, {"novelty": Novelty()})
    for m, agent in enumerate(meta.agents):
        assert torch.equal(agent.center, init(generator(7, m, INIT_STREAM)))
    assert meta.unmeasured() == [0, 1, 2]
    single = MetaPopulation.create(1, init, lambda p: torch.optim.Adam(p), 7, {"fitness": Fitness()})
    assert single.unmeasured() == [] and single.choose(7, 0) == 0


def test_more_than_one_agent_needs_a_novelty_objective():
    with pytest.raises(ValueError, match="objective.agents=2 chooses agents by novelty.*'fitness'"):
        MetaPopulation.create(
            2, lambda g: torch.zeros(3), lambda p: torch.optim.Adam(p), 0, {"fitness": Fitness()}
        )
    with pytest.raises(ValueError, match="integer >= 1, got 0"):
        MetaPopulation.create(0, lambda g: torch.zeros(3), lambda p: torch.optim.Adam(p), 0, {})


def test_agent_state_round_trips_and_old_checkpoints_read_as_one_agent():
    meta = population([[[1.0, 0.0]], [[0.0, 2.0]]], [[0.0, 0.0]])
    meta.agents[1].center += 3.0
    other = population([[[9.0, 9.0]], [[9.0, 9.0]]], [[0.0, 0.0]])
    other.load_state_dict(meta.state_dict())
    assert torch.equal(other.agents[1].center, meta.agents[1].center)
    assert torch.equal(other.agents[1].measured.bc, meta.agents[1].measured.bc)
    with pytest.raises(ValueError, match="holds 2 agents, not 1"):
        MetaPopulation([meta.agents[0]], {}).load_state_dict(meta.state_dict())
    old = {"center": torch.ones(3), "optimizer": {"state": {}}}
    assert torch.equal(agents_state(old)[0]["center"], torch.ones(3)) and torch.equal(
        best_center(old), torch.ones(3)
    )


def test_best_center_is_the_agent_measured_fittest():
    meta = population([[[1.0, 0.0]], [[0.0, 2.0]]], [[0.0, 0.0]])
    meta.agents[1].measured = measured([[0.0, 2.0]], [5.0])
    meta.agents[1].center += 1.0
    assert torch.equal(best_center({"agents": meta.state_dict()}), meta.agents[1].center)
    for agent in meta.agents:  # a checkpoint of generation 0, written before any centre was measured
        agent.measured = None
    assert torch.equal(best_center({"agents": meta.state_dict()}), meta.agents[0].center)


def test_each_generation_updates_only_the_chosen_agent(compose_cfg, tmp_path):
    trainer = train(compose_cfg(*NS, "generations=1"), str(tmp_path / "one"))
    (row,) = trainer.outputs.read_metrics()
    fresh = train(compose_cfg(*NS, "generations=0"), str(tmp_path / "zero"))
    moved = [
        not torch.equal(a.center, b.center)
        for a, b in zip(trainer.meta.agents, fresh.meta.agents, strict=True)
    ]
    assert moved == [m == row["agent"] for m in range(3)]
    assert row["novelty_archive_size"] == 4  # θ^0_0, θ^1_0, θ^2_0, then the updated agent's centre


def test_a_meta_population_run_is_the_same_with_two_workers_and_across_a_resume(compose_cfg, tmp_path):
    def rows(trainer):
        return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in trainer.outputs.read_metrics()]

    one = train(compose_cfg(*NS, "generations=6"), str(tmp_path / "one"))
    two = train(compose_cfg(*NS, "generations=6", "workers=2"), str(tmp_path / "two"))
    train(compose_cfg(*NS, "generations=3"), str(tmp_path / "cut"))
    resumed = train(compose_cfg(*NS, "generations=6"), str(tmp_path / "cut"))
    assert rows(one) == rows(two) == rows(resumed)
    assert (
        len({r["agent"] for r in rows(one)}) > 1
    )  # several agents were chosen, so each one's state mattered
    for a, b in zip(one.meta.agents, resumed.meta.agents, strict=True):
        assert torch.equal(a.center, b.center)
        assert optimizer_tensors(a) == optimizer_tensors(b)


def test_a_resume_with_another_agent_count_is_refused(compose_cfg, tmp_path):
    train(compose_cfg(*NS, "generations=1"), str(tmp_path))
    before = RunOutputs(tmp_path).read_metrics()
    with pytest.raises(ConfigError, match="objective.agents 3 there, 2 here"):
        train(compose_cfg(*NS, "generations=2", "objective.agents=2"), str(tmp_path))
    assert RunOutputs(tmp_path).read_metrics() == before


@pytest.mark.parametrize(
    "override, message",
    [
        ("objective.agents=3", "objective: objective.agents=3 chooses agents by novelty"),
        ("objective.agents=0", "objective.agents=0 is not allowed; it must be an integer >= 1"),
    ],
)
def test_bad_agent_counts_are_one_line_exit_2(tmp_path, override, message):
    out = run_cli("objective=es", override, *POINT_FAST, f"hydra.run.dir={tmp_path}")
    assert out.returncode == 2 and message in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "metrics.jsonl").exists()
