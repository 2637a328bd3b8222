import pytest
import torch

from qe.objectives import EntropyEvolvability, Fitness, VarianceEvolvability, kde_entropy
from qe.shaping import centered_ranks


def test_fitness_is_the_fitness():
    f = torch.tensor([1.0, -2.0, 3.5])
    assert torch.equal(Fitness()(fitness=f, bc=torch.zeros(3, 2)), f.double())


def test_variance_evolvability_mean_is_the_bc_covariance_trace():
    bc = torch.randn(500, 3, dtype=torch.float64) * torch.tensor([1.0, 2.0, 0.5], dtype=torch.float64)
    evo = VarianceEvolvability(centered_bc_ranks=False)(fitness=torch.zeros(500), bc=bc)
    trace = torch.trace(torch.cov(bc.T, correction=0))
    assert evo.shape == (500,)
    assert float(evo.mean()) == pytest.approx(float(trace), rel=1e-10)
    far = int(((bc - bc.mean(0)) ** 2).sum(1).argmax())
    assert int(evo.argmax()) == far


def test_variance_evolvability_bc_rank_variant():
    bc = torch.randn(50, 2, dtype=torch.float64)
    evo = VarianceEvolvability(centered_bc_ranks=True)(fitness=torch.zeros(50), bc=bc)
    assert torch.allclose(evo, (centered_ranks(bc) ** 2).sum(1))
    assert float(evo.max()) <= 0.5 + 1e-12  # two dims, each r̃² ≤ 0.25


def test_entropy_weights_match_finite_difference_gradient():
    torch.manual_seed(0)
    p, h = 30, 0.7
    bc = torch.randn(p, 2, dtype=torch.float64)
    w = EntropyEvolvability(bandwidth=h)(fitness=torch.zeros(p), bc=bc)
    ranks = centered_ranks(bc)
    eps = 1e-6
    for m in range(p):
        up, down = torch.ones(p, dtype=torch.float64), torch.ones(p, dtype=torch.float64)
        up[m] += eps
        down[m] -= eps
        fd = (kde_entropy(ranks, h, up) - kde_entropy(ranks, h, down)) / (2 * eps)
        assert float(w[m]) / p == pytest.approx(float(fd), rel=1e-5, abs=1e-9)


def test_entropy_weights_favour_isolated_behaviours():
    bc = (
        torch.cat([torch.zeros(20, 2), torch.tensor([[5.0, 5.0]])]).double()
        + 1e-3 * torch.randn(21, 2).double()
    )
    w = EntropyEvolvability(bandwidth=1.0)(fitness=torch.zeros(21), bc=bc)
    assert int(w.argmax()) == 20


def test_entropy_bandwidth_must_be_positive():
    with pytest.raises(ValueError, match="bandwidth=0 is not allowed; it must be a finite number > 0"):
        EntropyEvolvability(bandwidth=0)
