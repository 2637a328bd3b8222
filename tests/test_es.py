import pytest
import torch

from qe.algorithm.es import MirroredES
from qe.algorithm.noise import NoiseTable


@pytest.fixture(scope="module")
def noise():
    return NoiseTable(size=200_000, seed=1)


def test_mirrored_offspring(noise):
    es = MirroredES(noise, population=8, sigma=0.1)
    mu = torch.randn(5)
    off = es.ask(mu, seed=3, generation=7)
    theta = off.params(noise)
    assert theta.shape == (8, 5)
    assert torch.allclose((theta[:4] + theta[4:]) / 2, mu.expand(4, 5), atol=1e-6)
    assert torch.allclose(off.params(noise, slice(2, 6)), theta[2:6])
    again = es.ask(mu, seed=3, generation=7)
    assert torch.equal(again.offsets, off.offsets)
    assert not torch.equal(es.ask(mu, seed=3, generation=8).offsets, off.offsets)


def test_gradient_matches_analytic_gradient_of_smooth_function(noise):
    d = 6
    c = torch.linspace(-1, 1, d)
    mu = torch.zeros(d)
    es = MirroredES(noise, population=20_000, sigma=0.05)
    off = es.ask(mu, seed=0, generation=0)
    theta = off.params(noise)
    f = -((theta - c) ** 2).sum(1)  # ∇ at μ = −2(μ − c) = 2c
    g = es.gradient(off, f)
    analytic = 2 * c
    cos = torch.nn.functional.cosine_similarity(g, analytic, dim=0)
    assert cos > 0.99
    assert torch.allclose(g, analytic, atol=0.1)


def test_gradient_of_a_linear_function_without_mirroring(noise):
    a = torch.tensor([1.0, -2.0, 0.5])
    es = MirroredES(noise, population=20_000, sigma=0.1, mirrored=False)
    off = es.ask(torch.zeros(3), seed=1, generation=0)
    g = es.gradient(off, off.params(noise) @ a)
    assert torch.allclose(g, a, atol=0.06)


def test_adam_step_ascends_with_coupled_weight_decay(noise):
    mu = torch.tensor([1.0, -1.0])
    opt = torch.optim.Adam([mu], lr=0.01, weight_decay=0.5)
    MirroredES.step(opt, mu, torch.tensor([2.0, 0.0]))
    # Adam's first step moves each coordinate by lr · sign(−g + wd·μ): (−2 + 0.5) < 0 → up; (0 − 0.5) < 0 → up
    assert torch.allclose(mu, torch.tensor([1.01, -0.99]), atol=1e-6)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"population": 7, "sigma": 0.1}, "even with mirrored sampling, got 7"),
        ({"population": 8, "sigma": 0.0}, "sigma must be > 0, got 0.0"),
        ({"population": 8, "sigma": -1.0}, "sigma must be > 0, got -1.0"),
    ],
)
def test_bad_settings_are_clear_errors(noise, kwargs, match):
    with pytest.raises(ValueError, match=match):
        MirroredES(noise, **kwargs)


def test_noise_table_is_reproducible_and_bounded():
    a, b = NoiseTable(1000, seed=5), NoiseTable(1000, seed=5)
    assert torch.equal(a.table, b.table)
    offs = a.sample_offsets(500, 900, torch.Generator().manual_seed(0))
    assert int(offs.max()) <= 100
    with pytest.raises(ValueError, match="smaller than the 2000 parameters"):
        a.check_dim(2000)
