"""OpenES through ask/tell: its θ0, its determinism, its step and its state."""

import copy

import torch

from qe.algorithm.es import Sampling, adam
from qe.algorithm.noise import NoiseTable
from qe.algorithm.open_es import OpenES
from qe.seeding import INIT_STREAM, generator


def init(gen):
    return torch.randn(4, generator=gen)


def fast_adam(params):
    return torch.optim.Adam(params, lr=0.05)


def strategy(seed=7):
    sampling = Sampling(
        population=10, sigma=0.1, center_episodes=2, seed=seed, noise=NoiseTable(10_000, seed=3)
    )
    return OpenES(init, sampling, fast_adam)


def test_its_defaults_are_the_papers():
    es = OpenES(init, Sampling(noise=NoiseTable(10_000, seed=3)))
    s = es.sampling
    assert (s.population, s.sigma, s.mirrored, s.center_episodes, s.seed) == (10_000, 0.02, True, 5, 0)
    (group,) = es.optimizer.param_groups
    assert isinstance(es.optimizer, torch.optim.Adam)
    assert (group["lr"], tuple(group["betas"]), group["eps"], group["weight_decay"]) == (
        0.01,
        (0.9, 0.999),
        1e-8,
        0.005,
    )
    assert adam([torch.zeros(1)]).defaults == es.optimizer.defaults  # the factory's defaults are the paper's


def test_the_centre_starts_at_the_seeds_theta0_and_asks_its_own_offspring():
    es = strategy()
    assert torch.equal(es.center, init(generator(7, 0, INIT_STREAM)))
    request = es.ask(4)
    off = request.offspring
    assert torch.equal(off.center, es.center) and off.center is not es.center
    assert (off.seed, off.generation, off.size) == (7, 4, 10)
    assert (request.center_episodes, request.center, request.phase) == (2, None, None)  # μ measured beside
    assert es.measurements(4) == []  # nothing to measure before it draws
    assert torch.equal(es.ask(4).offspring.offsets, off.offsets) and not torch.equal(
        strategy(8).ask(4).offspring.offsets, off.offsets
    )


def test_tell_ascends_the_utilities_and_returns_the_gradient():
    es = strategy()
    request = es.ask(0)
    target = torch.ones(4) * 5.0
    utilities = -((request.offspring.params() - target) ** 2).sum(dim=1).double()
    before = (es.center - target).norm()
    grad = es.tell(request, utilities)
    assert grad.shape == (4,) and (es.center - target).norm() < before
    assert es.metrics() == {"center_norm": float(es.center.norm())}


def test_state_round_trips_into_a_fresh_strategy():
    es = strategy()
    for g in range(3):
        request = es.ask(g)
        es.tell(request, torch.linspace(-0.5, 0.5, request.offspring.size, dtype=torch.float64))
    other = strategy()
    other.load_state_dict(copy.deepcopy(es.state_dict()))  # as torch.save and torch.load give it
    assert torch.equal(other.center, es.center)
    off_a, off_b = es.ask(3), other.ask(3)
    u = torch.linspace(0.5, -0.5, 10, dtype=torch.float64)
    assert torch.equal(es.tell(off_a, u), other.tell(off_b, u)) and torch.equal(es.center, other.center)
