"""Mirrored sampling, the ES gradient and the optimizer's step, on plain tensors."""

import pytest
import torch

from qe.algorithm.es import Request, Sampling, ascend, check_sampling, gradient, sample
from qe.algorithm.noise import NoiseTable
from qe.evaluation.records import Evaluation


@pytest.fixture(scope="module")
def noise():
    return NoiseTable(size=200_000, seed=1)


def test_mirrored_offspring(noise):
    mu = torch.randn(5)
    off = sample(mu, noise, 8, 0.1, True, seed=3, generation=7)
    theta = off.params()
    assert theta.shape == (8, 5) and (off.seed, off.generation) == (3, 7)
    assert torch.allclose((theta[:4] + theta[4:]) / 2, mu.expand(4, 5), atol=1e-6)
    assert torch.allclose(off.params(slice(2, 6)), theta[2:6])
    again = sample(mu, noise, 8, 0.1, True, 3, 7)
    assert torch.equal(again.offsets, off.offsets)
    assert not torch.equal(sample(mu, noise, 8, 0.1, True, 3, 8).offsets, off.offsets)


def test_gradient_matches_analytic_gradient_of_smooth_function(noise):
    d = 6
    c = torch.linspace(-1, 1, d)
    off = sample(torch.zeros(d), noise, 20_000, 0.05, True, 0, 0)
    f = -((off.params() - c) ** 2).sum(1)  # ∇ at μ = −2(μ − c) = 2c
    g = gradient(off, f)
    analytic = 2 * c
    assert torch.nn.functional.cosine_similarity(g, analytic, dim=0) > 0.99
    assert torch.allclose(g, analytic, atol=0.1)


def test_gradient_of_a_linear_function_without_mirroring(noise):
    a = torch.tensor([1.0, -2.0, 0.5])
    off = sample(torch.zeros(3), noise, 20_000, 0.1, False, 1, 0)
    assert torch.allclose(gradient(off, off.params() @ a), a, atol=0.06)


def test_adam_step_ascends_with_coupled_weight_decay():
    mu = torch.tensor([1.0, -1.0])
    opt = torch.optim.Adam([mu], lr=0.01, weight_decay=0.5)
    ascend(opt, mu, torch.tensor([2.0, 0.0]))
    # Adam's first step moves each coordinate by lr · sign(−g + wd·μ): (−2 + 0.5) < 0 → up; (0 − 0.5) < 0 → up
    assert torch.allclose(mu, torch.tensor([1.01, -0.99]), atol=1e-6)


@pytest.mark.parametrize(
    "args, match",
    [
        ((7, 0.1, True, 1, 0), "population=7 is not allowed with mirrored sampling; it must be even"),
        ((8, 0.0, True, 1, 0), r"sigma=0.0 is not allowed; it must be a finite number > 0"),
        ((8, float("nan"), True, 1, 0), r"sigma=nan is not allowed"),
        ((1, 0.1, False, 1, 0), r"population=1 is not allowed; it must be an integer >= 2"),
        ((8, 0.1, "maybe", 1, 0), r"mirrored='maybe' is not allowed; it must be true or false"),
        ((8, 0.1, True, 0, 0), r"center_episodes=0 is not allowed; it must be an integer >= 1"),
        ((8, 0.1, True, 1, True), r"seed=True is not allowed; it must be an integer"),
    ],
)
def test_bad_sampling_settings_are_one_line(args, match):
    with pytest.raises(ValueError, match=match):
        check_sampling(*args)


def test_one_sampling_draws_the_offspring_and_names_the_measurements(noise):
    sampling = Sampling(population=8, sigma=0.1, center_episodes=3, seed=3, noise=noise)
    mu = torch.randn(5)
    assert torch.equal(sampling.sample(mu, 7).offsets, sample(mu, noise, 8, 0.1, True, 3, 7).offsets)
    m = sampling.measurement(mu, 4, "a1")
    assert (m.seed, m.generation, m.episodes, m.tag) == (3, 4, 3, "a1") and torch.equal(m.params, mu)
    mu += 1  # the measurement holds a copy: the strategy may step its centre
    assert not torch.equal(m.params, mu)
    with pytest.raises(ValueError, match="population=7 is not allowed with mirrored sampling"):
        Sampling(population=7, noise=noise)
    defaults = Sampling(noise=noise)  # the paper's
    assert (defaults.population, defaults.sigma, defaults.mirrored) == (10_000, 0.02, True)


def test_a_request_measures_its_centre_once(noise):
    off = sample(torch.zeros(2), noise, 4, 0.1, True, 0, 0)
    measured = Evaluation(indices=torch.arange(1), fitness=torch.zeros(1), bc=torch.zeros(1, 2))
    assert (
        Request(off, center_episodes=2).center is None and Request(off, center=measured).center_episodes == 0
    )
    for bad in ({}, {"center_episodes": 2, "center": measured}):
        with pytest.raises(ValueError, match="a request measures its centre once"):
            Request(off, **bad)


def test_offspring_built_on_a_device_are_the_cpu_s_rows(noise):
    off = sample(torch.randn(5), noise, 8, 0.1, True, seed=3, generation=7)
    idx = torch.tensor([6, 1, 4])
    assert torch.equal(off.params(idx, "cpu"), off.params(idx))
    on_meta = off.params(idx, "meta")  # another device: built there, from the table's copy there
    assert on_meta.device.type == "meta" and on_meta.shape == (3, 5)
    assert noise.on(None) is noise.table and noise.on("meta") is noise.on("meta")  # copied once


def test_noise_table_is_reproducible_and_bounded():
    a, b = NoiseTable(1000, seed=5), NoiseTable(1000, seed=5)
    assert torch.equal(a.table, b.table)
    offs = a.sample_offsets(500, 900, torch.Generator().manual_seed(0))
    assert int(offs.max()) <= 100
    with pytest.raises(ValueError, match="smaller than the 2000 parameters"):
        a.check_dim(2000)
    with pytest.raises(ValueError, match="size=0 is not allowed; it must be an integer >= 1"):
        NoiseTable(0, seed=1)
