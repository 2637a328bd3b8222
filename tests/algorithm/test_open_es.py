"""OpenES through ask/tell: its θ0, its determinism, its step and its state."""

import copy

import torch

from qe.algorithm.noise import NoiseTable
from qe.algorithm.open_es import OpenES
from qe.seeding import INIT_STREAM, generator


def init(gen):
    return torch.randn(4, generator=gen)


def adam(params):
    return torch.optim.Adam(params, lr=0.05)


def strategy(seed=7):
    return OpenES(10, 0.1, True, 2, seed, NoiseTable(10_000, seed=3), adam, init)


def test_the_centre_starts_at_the_seeds_theta0_and_asks_its_own_offspring():
    es = strategy()
    assert torch.equal(es.center, init(generator(7, 0, INIT_STREAM)))
    off = es.ask(4)
    assert torch.equal(off.center, es.center) and off.center is not es.center
    assert (off.seed, off.generation, off.center_episodes, off.size) == (7, 4, 2, 10)
    assert torch.equal(es.ask(4).offsets, off.offsets) and not torch.equal(
        strategy(8).ask(4).offsets, off.offsets
    )


def test_tell_ascends_the_utilities_and_returns_the_gradient():
    es = strategy()
    off = es.ask(0)
    target = torch.ones(4) * 5.0
    utilities = -((off.params() - target) ** 2).sum(dim=1).double()
    before = (es.center - target).norm()
    grad = es.tell(off, utilities)
    assert grad.shape == (4,) and (es.center - target).norm() < before
    assert es.metrics() == {"center_norm": float(es.center.norm())}


def test_state_round_trips_into_a_fresh_strategy():
    es = strategy()
    for g in range(3):
        off = es.ask(g)
        es.tell(off, torch.linspace(-0.5, 0.5, off.size, dtype=torch.float64))
    other = strategy()
    other.load_state_dict(copy.deepcopy(es.state_dict()))  # as torch.save and torch.load give it
    assert torch.equal(other.center, es.center)
    off_a, off_b = es.ask(3), other.ask(3)
    u = torch.linspace(0.5, -0.5, 10, dtype=torch.float64)
    assert torch.equal(es.tell(off_a, u), other.tell(off_b, u)) and torch.equal(es.center, other.center)
