"""WeightedRanker (NSR-ES) against ranks by hand, and NSRA-ES's weight schedule on a scripted sequence."""

import pytest
import torch

from qe.algorithm.rankers import AdaptiveWeightedRanker, WeightedRanker
from qe.evaluation.records import Evaluation
from tests.generations import generation


def test_weighted_sum_of_centered_ranks_by_hand():
    scores = torch.tensor([[1.0, 10.0], [2.0, 30.0], [3.0, 20.0], [0.0, 40.0]])
    # fitness ranks 1, 2, 3, 0 → (r / 3 − 0.5); novelty ranks 0, 2, 1, 3
    fitness = torch.tensor([1, 2, 3, 0]) / 3 - 0.5
    novelty = torch.tensor([0, 2, 1, 3]) / 3 - 0.5
    u = WeightedRanker([0.5, 0.5])(scores)
    assert torch.allclose(u, (0.5 * fitness + 0.5 * novelty).double())
    assert torch.allclose(WeightedRanker([1.0, 0.0])(scores), fitness.double())
    assert WeightedRanker([0.2, 0.3, 0.5]).objectives == (3, 3)


@pytest.mark.parametrize("weights", [[], [-1.0, 2.0], [0.0, 0.0], [float("nan"), 1.0]])
def test_bad_weights_are_refused(weights):
    with pytest.raises(
        ValueError, match="is not allowed; it must be finite numbers >= 0 with a positive sum"
    ):
        WeightedRanker(weights)


def test_nsra_weight_schedule_on_a_scripted_centre_fitness():
    ranker = AdaptiveWeightedRanker(delta=0.25, patience=2, initial_weight=1.0)
    fitness = [1.0, 0.5, 0.5, 0.5, 0.5, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9, 2.0]
    weights = []
    for f in fitness:
        ranker.adapt(f)
        weights.append(ranker.weight)
    assert weights == [1.0, 1.0, 0.75, 0.75, 0.5, 0.5, 0.25, 0.25, 0.0, 0.0, 0.0, 0.25]
    assert ranker.state_dict() == {"weight": 0.25, "best": 2.0, "stale": 0}


def test_nsra_mixes_ranks_with_its_weight_and_reads_the_centres_fitness():
    ranker = AdaptiveWeightedRanker(delta=0.5, patience=1, initial_weight=1.0)
    scores = torch.tensor([[1.0, 3.0], [2.0, 1.0], [3.0, 2.0]])
    assert torch.allclose(ranker(scores), torch.tensor([-0.5, 0.0, 0.5], dtype=torch.float64))
    center = Evaluation(torch.arange(2), torch.tensor([1.0, 3.0]), torch.zeros(2, 2))
    ranker.update(generation(center, center, 0))  # centre fitness 2.0: an improvement on −inf
    ranker.update(generation(center, center, 1))  # no improvement, patience 1: halfway to novelty
    assert ranker.weight == 0.5 and ranker.metrics() == {"fitness_weight": 0.5}
    expected = 0.5 * torch.tensor([-0.5, 0.0, 0.5]) + 0.5 * torch.tensor([0.5, -0.5, 0.0])
    assert torch.allclose(ranker(scores), expected.double())
    other = AdaptiveWeightedRanker(delta=0.5, patience=1, initial_weight=1.0)
    other.load_state_dict(ranker.state_dict())
    assert torch.equal(other(scores), ranker(scores))
