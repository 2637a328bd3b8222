"""Novelty against a brute-force reference, and its archive as the objective's own state."""

import pytest
import torch

from qe.evaluation.records import Evaluation
from qe.objectives import Novelty
from tests.generations import generation


def brute_force(bc, archive, k):
    """Mean of the k smallest Euclidean distances from each BC to the archive (k = min(k, N))."""
    if len(archive) == 0:
        return torch.zeros(len(bc), dtype=torch.float64)
    out = []
    for b in bc.double():
        d = sorted(float(torch.linalg.vector_norm(b - a)) for a in archive.double())
        out.append(sum(d[: min(k, len(d))]) / min(k, len(d)))
    return torch.tensor(out, dtype=torch.float64)


@pytest.mark.parametrize("d", [1, 2, 3])
@pytest.mark.parametrize("k, n", [(3, 20), (10, 4), (1, 1)])
def test_novelty_matches_brute_force(d, k, n):
    gen = torch.Generator().manual_seed(d * 100 + n)
    archive, bc = torch.randn(n, d, generator=gen), torch.randn(15, d, generator=gen)
    nov = Novelty(k=k, archive_add="none", distance="plain")
    nov.add(archive)
    assert torch.allclose(nov(fitness=None, bc=bc), brute_force(bc, archive, k), atol=1e-12)


def test_ties_and_duplicates_in_the_archive():
    archive = torch.tensor([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
    nov = Novelty(k=3, archive_add="none", distance="plain")
    nov.add(archive)
    bc = torch.tensor([[0.0, 0.0], [0.5, 0.0], [0.0, 0.0]])
    got = nov(fitness=None, bc=bc)
    assert torch.allclose(got, brute_force(bc, archive, 3), atol=1e-12)
    assert got[0] == got[2] and float(got[0]) == pytest.approx(1 / 3)  # 0, 0 and one of the four at 1


def test_an_empty_archive_gives_zeros_and_the_call_form_equals_novelty():
    nov = Novelty(k=10, archive_add="center", distance="plain")
    bc = torch.randn(6, 2)
    assert torch.equal(nov(fitness=torch.zeros(6), bc=bc), torch.zeros(6, dtype=torch.float64))
    nov.add(torch.randn(30, 2))
    assert torch.equal(nov(fitness=torch.zeros(6), bc=bc), nov(fitness=None, bc=bc))


def test_the_current_policys_bc_joins_before_its_offspring_are_scored():
    nov = Novelty(k=1, archive_add="center", distance="plain")
    center = Evaluation(torch.arange(2), torch.zeros(2), torch.tensor([[1.0, 1.0], [3.0, 1.0]]))
    nov.observe(center, 0)
    assert torch.equal(
        nov.archive, torch.tensor([[2.0, 1.0]], dtype=torch.float64)
    )  # the mean of its episodes
    assert float(nov(fitness=None, bc=torch.tensor([[2.0, 4.0]]))[0]) == pytest.approx(3.0)
    offspring = Evaluation(torch.arange(3), torch.zeros(3), torch.zeros(3, 2))
    nov.update(generation(offspring, center, 0))
    assert len(nov.archive) == 1 and nov.metrics() == {"archive_size": 1.0}
    every = Novelty(k=1, archive_add="offspring", distance="plain")
    every.observe(center, 0)
    every.update(generation(offspring, center, 0))
    assert len(every.archive) == 3


def test_archive_round_trips_and_bad_settings_are_refused():
    nov = Novelty(k=2, archive_add="center", distance="plain")
    nov.add(torch.randn(5, 3))
    other = Novelty(k=2, archive_add="center", distance="plain")
    other.load_state_dict(nov.state_dict())
    bc = torch.randn(4, 3)
    assert torch.equal(other(fitness=None, bc=bc), nov(fitness=None, bc=bc))
    with pytest.raises(ValueError, match="dimension 2 added to an archive of dimension 3"):
        nov.add(torch.zeros(1, 2))
    with pytest.raises(ValueError, match="k=0 is not allowed; it must be an integer >= 1"):
        Novelty(k=0, archive_add="center", distance="plain")
    with pytest.raises(ValueError, match="archive_add='all' is not allowed; it must be one of"):
        Novelty(k=10, archive_add="all", distance="plain")
