"""Selection: objective counts declared by rankers, scores and utilities, and the parts' state."""

import pytest
import torch

from qe.algorithm.rankers import NSGA2Ranker, ScalarRanker
from qe.algorithm.selection import Selection
from qe.evaluation.records import Evaluation
from qe.objectives import Fitness, VarianceEvolvability
from tests.generations import generation
from tests.stateful_objectives import ArchiveBonus


def evaluation(p=8, seed=0):
    gen = torch.Generator().manual_seed(seed)
    return Evaluation(torch.arange(p), torch.randn(p, generator=gen), torch.randn(p, 2, generator=gen))


@pytest.mark.parametrize(
    "objectives, ranker, message",
    [
        (
            {"f": Fitness()},
            NSGA2Ranker(normalization="population", crowding=True),
            "NSGA2Ranker ranks at least 2 objectives, got 1: ['f']",
        ),
        (
            {"f": Fitness(), "e": VarianceEvolvability(centered_bc_ranks=False)},
            ScalarRanker(mode="centered_ranks"),
            "ScalarRanker ranks exactly 1 objective, got 2",
        ),
    ],
)
def test_a_ranker_declares_how_many_objectives_it_ranks(objectives, ranker, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        Selection(objectives, ranker)


def test_scores_are_one_column_per_objective_in_order_and_utilities_rank_them():
    ev = evaluation()
    sel = Selection(
        {"f": Fitness(), "e": VarianceEvolvability(centered_bc_ranks=False)},
        NSGA2Ranker(normalization="population", crowding=True),
    )
    scores = sel.scores(ev)
    assert torch.equal(scores[:, 0], ev.fitness.double())
    assert torch.allclose(scores[:, 1], ((ev.bc - ev.bc.mean(0)) ** 2).sum(1).double())
    ranker = NSGA2Ranker(normalization="population", crowding=True)
    assert torch.equal(sel.utilities(ev), ranker(scores).double())


def test_stateful_objective_updates_after_each_generation_and_round_trips_its_state():
    sel = Selection({"bonus": ArchiveBonus()}, ScalarRanker(mode="centered_ranks"))
    first = sel.scores(evaluation(seed=1))
    for g in range(3):
        sel.update(generation(evaluation(seed=g), evaluation(p=2, seed=10 + g), g))
    assert sel.objectives["bonus"].generations == [0, 1, 2] and len(sel.objectives["bonus"].archive) == 3
    later = sel.scores(evaluation(seed=1))
    assert not torch.equal(first, later)  # the archive changed the scores
    fresh = Selection({"bonus": ArchiveBonus()}, ScalarRanker(mode="centered_ranks"))
    fresh.load_state_dict(sel.state_dict())
    assert torch.equal(fresh.scores(evaluation(seed=1)), later)
    assert sel.state_dict()["ranker"] == {}


def test_stateless_parts_refuse_a_state_they_cannot_hold():
    sel = Selection({"f": Fitness()}, ScalarRanker(mode="centered_ranks"))
    with pytest.raises(ValueError, match="Fitness keeps no state"):
        sel.load_state_dict({"objectives": {"f": {"archive": 1}}, "ranker": {}})
    with pytest.raises(ValueError, match=r"holds objectives \['g'\], not \['f'\]"):
        sel.load_state_dict({"objectives": {"g": {}}, "ranker": {}})


def test_hooks_reach_every_part_in_order_and_metrics_are_named_after_them():
    seen = []

    class Recorder(Fitness):
        def __init__(self, name):
            self.label = name

        def observe(self, center, generation):
            seen.append(("observe", self.label, generation))

        def update(self, gen):
            seen.append(("update", self.label, gen.index))

        def metrics(self):
            return {"calls": float(len(seen))}

    ranker = NSGA2Ranker(normalization="population", crowding=True)
    sel = Selection({"a": Recorder("a"), "b": Recorder("b")}, ranker)
    sel.observe(evaluation(p=2), 4)
    sel.update(generation(evaluation(), evaluation(p=2), 4))
    assert seen == [("observe", "a", 4), ("observe", "b", 4), ("update", "a", 4), ("update", "b", 4)]
    assert sel.metrics() == {"a_calls": 4.0, "b_calls": 4.0}


def test_a_phase_ranks_its_own_objectives_alone():
    ev = evaluation(p=12)
    objectives = {"f": Fitness(), "e": VarianceEvolvability(centered_bc_ranks=False)}
    phased = Selection(objectives, ScalarRanker(mode="centered_ranks"), {"exploit": ["f"], "explore": ["e"]})
    alone = {
        name: Selection({name: obj}, ScalarRanker(mode="centered_ranks")) for name, obj in objectives.items()
    }
    assert torch.equal(phased.utilities(ev, "exploit"), alone["f"].utilities(ev))
    assert torch.equal(phased.utilities(ev, "explore"), alone["e"].utilities(ev))
    assert not torch.equal(phased.utilities(ev, "exploit"), phased.utilities(ev, "explore"))
    with pytest.raises(ValueError, match="phase 'wander' is not one the method ranks"):
        phased.utilities(ev, "wander")
    with pytest.raises(ValueError, match="the method ranks by phase"):
        phased.utilities(ev)


@pytest.mark.parametrize(
    "phases, message",
    [
        ({"exploit": ["f", "x"]}, r"phases.exploit=\['f', 'x'\] is not allowed"),
        ({"exploit": []}, r"phases.exploit=\[\] is not allowed"),
        ({"exploit": ["f", "f"]}, r"phases.exploit=\['f', 'f'\] is not allowed"),
        ({"exploit": ["f", "e"]}, "ScalarRanker ranks exactly 1 objective, got 2"),
    ],
)
def test_bad_phases_are_refused_in_one_line(phases, message):
    objectives = {"f": Fitness(), "e": VarianceEvolvability(centered_bc_ranks=False)}
    with pytest.raises(ValueError, match=message):
        Selection(objectives, ScalarRanker(mode="centered_ranks"), phases)
