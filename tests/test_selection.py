"""Selection: objective counts declared by rankers, scores and utilities, and the parts' state."""

import pytest
import torch

from objectives import Fitness, VarianceEvolvability
from qe.evaluation.records import Evaluation
from qe.algorithm.rankers import NSGA2Ranker, ScalarRanker
from qe.algorithm.selection import Selection

from .stateful_objectives import ArchiveBonus


def evaluation(p=8, seed=0):
    gen = torch.Generator().manual_seed(seed)
    return Evaluation(torch.arange(p), torch.randn(p, generator=gen), torch.randn(p, 2, generator=gen))


@pytest.mark.parametrize(
    "objectives, ranker, message",
    [
        ({"f": Fitness()}, NSGA2Ranker(), "NSGA2Ranker ranks at least 2 objectives, got 1: ['f']"),
        (
            {"f": Fitness(), "e": VarianceEvolvability()},
            ScalarRanker(),
            "ScalarRanker ranks exactly 1 objective, got 2",
        ),
    ],
)
def test_a_ranker_declares_how_many_objectives_it_ranks(objectives, ranker, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        Selection(objectives, ranker)


def test_scores_are_one_column_per_objective_in_order_and_utilities_rank_them():
    ev = evaluation()
    sel = Selection({"f": Fitness(), "e": VarianceEvolvability()}, NSGA2Ranker())
    scores = sel.scores(ev, 0)
    assert torch.equal(scores[:, 0], ev.fitness.double())
    assert torch.allclose(scores[:, 1], ((ev.bc - ev.bc.mean(0)) ** 2).sum(1).double())
    assert torch.equal(sel.utilities(ev, 0), NSGA2Ranker()(scores).double())


def test_stateful_objective_updates_after_each_generation_and_round_trips_its_state():
    sel = Selection({"bonus": ArchiveBonus()}, ScalarRanker())
    first = sel.scores(evaluation(seed=1), 0)
    for g in range(3):
        sel.update(evaluation(seed=g), evaluation(p=2, seed=10 + g), g)
    assert sel.objectives["bonus"].generations == [0, 1, 2] and len(sel.objectives["bonus"].archive) == 3
    later = sel.scores(evaluation(seed=1), 3)
    assert not torch.equal(first, later)  # the archive changed the scores
    fresh = Selection({"bonus": ArchiveBonus()}, ScalarRanker())
    fresh.load_state_dict(sel.state_dict())
    assert torch.equal(fresh.scores(evaluation(seed=1), 3), later)
    assert sel.state_dict()["ranker"] == {}


def test_stateless_parts_refuse_a_state_they_cannot_hold():
    sel = Selection({"f": Fitness()}, ScalarRanker())
    with pytest.raises(ValueError, match="Fitness keeps no state"):
        sel.load_state_dict({"objectives": {"f": {"archive": 1}}, "ranker": {}})
    with pytest.raises(ValueError, match=r"holds objectives \['g'\], not \['f'\]"):
        sel.load_state_dict({"objectives": {"g": {}}, "ranker": {}})


def test_describe_names_the_classes_not_the_state():
    sel = Selection({"bonus": ArchiveBonus()}, ScalarRanker())
    before = sel.describe()
    sel.update(evaluation(), evaluation(p=2), 0)
    assert (
        sel.describe()
        == before
        == {
            "objectives": {"bonus": "tests.stateful_objectives.ArchiveBonus"},
            "ranker": "qe.algorithm.rankers.scalar.ScalarRanker",
        }
    )
