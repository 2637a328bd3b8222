"""The meta-population (Conti et al.'s M agents): the choice by novelty, its determinism, what a
generation changes, the state, and the config checks."""

import pytest
import torch

from qe.algorithm.es import Sampling
from qe.algorithm.meta import Agent, MetaPopulation
from qe.algorithm.noise import NoiseTable
from qe.evaluation.records import Evaluation
from qe.objectives import Fitness, Novelty
from qe.run.config import ConfigError
from qe.run.launch import train
from qe.run.outputs import RunOutputs
from qe.run.trainer import TIMING_KEYS
from qe.seeding import INIT_STREAM, generator
from tests.conftest import POINT_FAST, run_cli

NS = ("objective=novelty", "strategy.agents=3", *POINT_FAST, "output.histogram=false")


def optimizer_tensors(agent: Agent) -> list[list[float]]:
    """Every tensor of an agent's optimizer state, as lists (empty for an agent never updated)."""
    return [t.tolist() for s in agent.optimizer.state_dict()["state"].values() for t in s.values()]


def measured(bc: list[list[float]], fitness: list[float]) -> Evaluation:
    return Evaluation(torch.arange(len(bc)), torch.tensor(fitness), torch.tensor(bc))


def sampling(seed: int = 0, center_episodes: int = 1) -> Sampling:
    return Sampling(4, 0.1, True, center_episodes, seed, NoiseTable(1000, seed=0))


def population(bcs: list[list[list[float]]], archive: list[list[float]], seed: int = 0) -> MetaPopulation:
    """Agents whose centres were measured at ``bcs`` (their episodes'), against ``archive``."""
    novelty = Novelty(k=1, archive_add="center", distance="plain")
    novelty.add(torch.tensor(archive))
    meta = MetaPopulation(lambda gen: torch.zeros(2), novelty, len(bcs), sampling(seed), torch.optim.Adam)
    for agent, bc in zip(meta.agents, bcs, strict=True):
        agent.measured = measured(bc, [0.0] * len(bc))
    return meta


def test_agents_are_chosen_in_proportion_to_their_novelty():
    # agent BCs (means of their episodes) at 1, 3 and 0 from the one archive entry: p = (1, 3, 0) / 4
    bcs = [[[1.0, 0.0], [1.0, 0.0]], [[0.0, 2.0], [0.0, 4.0]], [[0.0, 0.0]]]
    meta = population(bcs, [[0.0, 0.0]])
    assert torch.allclose(meta.probabilities(), torch.tensor([0.25, 0.75, 0.0], dtype=torch.float64))
    picks = [meta.ask(g).parent for g in range(400)]
    assert 2 not in picks and 0.65 < picks.count(1) / 400 < 0.85
    assert picks == [meta.ask(g).parent for g in range(400)]  # (seed, generation) alone
    assert picks != [population(bcs, [[0.0, 0.0]], seed=1).ask(g).parent for g in range(400)]


def test_with_every_novelty_zero_the_choice_is_uniform():
    meta = population([[[0.0, 0.0]], [[0.0, 0.0]]], [[0.0, 0.0]])
    assert torch.equal(meta.probabilities(), torch.tensor([0.5, 0.5], dtype=torch.float64))


def test_agents_start_from_their_own_theta0_and_agent_0_from_the_runs():
    def init(gen):
        return torch.randn(4, generator=gen)

    novelty = Novelty(k=10, archive_add="center", distance="plain")
    meta = MetaPopulation(init, novelty, 3, sampling(7), torch.optim.Adam)
    for m, agent in enumerate(meta.agents):
        assert torch.equal(agent.center, init(generator(7, m, INIT_STREAM))) and agent.measured is None


def test_the_request_carries_the_chosen_agents_measurement_and_no_centre_episodes():
    meta = population([[[1.0, 0.0]], [[0.0, 3.0]]], [[0.0, 0.0]])
    request = meta.ask(0)
    assert request.center_episodes == 0 and request.center is meta.agents[request.parent].measured
    assert torch.equal(request.offspring.center, meta.agents[request.parent].center)


def test_a_generation_by_hand_measures_every_agent_first_then_only_the_stepped_one():
    """The protocol with evaluations made by hand: no task, no process."""
    novelty = Novelty(k=1, archive_add="center", distance="plain")
    meta = MetaPopulation(lambda gen: torch.zeros(2), novelty, 3, sampling(center_episodes=2))
    with pytest.raises(RuntimeError, match=r"agents \[0, 1, 2\] are not measured"):
        meta.ask(0)
    first = meta.measurements(0)
    assert [(m.tag, m.generation, m.episodes) for m in first] == [("a0", 0, 2), ("a1", 0, 2), ("a2", 0, 2)]
    meta.measured(first, [measured([[float(m), 1.0]] * 2, [float(m)] * 2) for m in range(3)])
    novelty.add(torch.tensor([[0.0, 1.0]]))
    assert meta.measurements(0) == []
    request = meta.ask(0)
    chosen = request.parent
    before = [a.center.clone() for a in meta.agents]
    utilities = torch.linspace(-0.5, 0.5, 4, dtype=torch.float64)
    meta.tell(request, utilities)
    assert [not torch.equal(a.center, b) for a, b in zip(meta.agents, before, strict=True)] == [
        m == chosen for m in range(3)
    ]
    (again,) = meta.measurements(1)  # the stepped agent, seeded as the next generation's
    assert (again.tag, again.generation) == (f"a{chosen}", 1) and torch.equal(
        again.params, meta.agents[chosen].center
    )
    meta.measured([again], [measured([[9.0, 9.0]] * 2, [1.0] * 2)])
    assert meta.measurements(1) == [] and torch.equal(
        meta.agents[chosen].measured.bc[0], torch.tensor([9.0, 9.0])
    )


def test_agent_state_round_trips_and_the_centre_to_show_is_the_fittest_measured():
    meta = population([[[1.0, 0.0]], [[0.0, 2.0]]], [[0.0, 0.0]])
    meta.agents[1].center += 3.0
    meta.agents[1].measured = measured([[0.0, 2.0]], [5.0])
    other = population([[[9.0, 9.0]], [[9.0, 9.0]]], [[0.0, 0.0]])
    other.load_state_dict(meta.state_dict())
    assert torch.equal(other.agents[1].center, meta.agents[1].center)
    assert torch.equal(other.agents[1].measured.bc, meta.agents[1].measured.bc)
    assert torch.equal(meta.center, meta.agents[1].center)
    with pytest.raises(ValueError, match="holds 2 agents, not 1"):
        population([[[0.0, 0.0]]], [[0.0, 0.0]]).load_state_dict(meta.state_dict())
    for agent in meta.agents:  # a checkpoint of generation 0, written before any centre was measured
        agent.measured = None
    assert torch.equal(meta.center, meta.agents[0].center)


def test_the_novelty_argument_must_be_a_novelty_objective():
    with pytest.raises(ValueError, match="novelty=Fitness is not allowed; it must name a Novelty objective"):
        MetaPopulation(lambda gen: torch.zeros(2), Fitness(), 2, sampling())


def test_each_generation_updates_only_the_chosen_agent(compose_cfg, tmp_path):
    trainer = train(compose_cfg(*NS, "generations=1"), str(tmp_path / "one"))
    (row,) = trainer.outputs.read_metrics()
    fresh = train(compose_cfg(*NS, "generations=0"), str(tmp_path / "zero"))
    moved = [
        not torch.equal(a.center, b.center)
        for a, b in zip(trainer.strategy.agents, fresh.strategy.agents, strict=True)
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
    for a, b in zip(one.strategy.agents, resumed.strategy.agents, strict=True):
        assert torch.equal(a.center, b.center)
        assert optimizer_tensors(a) == optimizer_tensors(b)


def test_a_resume_with_another_agent_count_is_refused(compose_cfg, tmp_path):
    train(compose_cfg(*NS, "generations=1"), str(tmp_path))
    before = RunOutputs(tmp_path).read_metrics()
    with pytest.raises(ConfigError, match="strategy.agents 3 there, 2 here"):
        train(compose_cfg(*NS, "generations=2", "strategy.agents=2"), str(tmp_path))
    assert RunOutputs(tmp_path).read_metrics() == before


@pytest.mark.parametrize(
    "overrides, message",
    [
        (
            ["objective=es", "strategy=meta_population"],
            "strategy.novelty='novelty' is not allowed; it must name",
        ),
        (
            ["objective=novelty", "strategy.agents=0"],
            "strategy.agents=0 is not allowed; it must be an integer >= 1",
        ),
    ],
)
def test_bad_agent_settings_are_one_line_exit_2(tmp_path, overrides, message):
    out = run_cli(*overrides, *POINT_FAST, f"hydra.run.dir={tmp_path}")
    assert out.returncode == 2 and message in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "metrics.jsonl").exists()
