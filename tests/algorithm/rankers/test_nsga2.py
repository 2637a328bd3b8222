"""NSGA2Ranker against a brute-force reference written the slow, obvious way."""

import functools

import numpy as np
import pytest
import torch

from qe.algorithm.rankers import NSGA2Ranker, crowding_distance, pareto_fronts


def brute_fronts(s):
    p = len(s)
    dom = [[bool(np.all(s[i] >= s[j]) and np.any(s[i] > s[j])) for j in range(p)] for i in range(p)]
    left, fronts = set(range(p)), []
    while left:
        front = sorted(i for i in left if not any(dom[j][i] for j in left))
        fronts.append(front)
        left -= set(front)
    return fronts


def brute_crowding(s, fronts, per_front=False):
    p, k = s.shape
    crowd = np.zeros(p)
    for front in fronts:
        for m in range(k):
            ordered = sorted(front, key=lambda i: s[i, m])  # stable: ties keep index order
            span = (s[front, m].max() - s[front, m].min()) if per_front else (s[:, m].max() - s[:, m].min())
            crowd[ordered[0]] = np.inf
            crowd[ordered[-1]] = np.inf
            for a in range(1, len(ordered) - 1):
                if span > 0:
                    crowd[ordered[a]] += (s[ordered[a + 1], m] - s[ordered[a - 1], m]) / span
    return crowd


def brute_order(s, per_front=False):
    fronts = brute_fronts(s)
    rank = {i: f for f, front in enumerate(fronts) for i in front}
    crowd = brute_crowding(s, fronts, per_front)

    def better(a, b):
        if rank[a] != rank[b]:
            return -1 if rank[a] < rank[b] else 1
        if crowd[a] != crowd[b]:
            return -1 if crowd[a] > crowd[b] else 1
        return -1 if a < b else 1

    return sorted(range(len(s)), key=functools.cmp_to_key(better))


def tied_scores(rng, p, k):
    s = rng.integers(0, 6, size=(p, k)).astype(float)  # few values: many ties and duplicates
    s[rng.integers(0, p, size=p // 5)] = s[0]  # exact duplicate rows
    return s


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("k", [2, 3])
def test_fronts_match_brute_force(seed, k):
    s = tied_scores(np.random.default_rng(seed), 40, k)
    front = pareto_fronts(s)
    for f, members in enumerate(brute_fronts(s)):
        assert sorted(np.flatnonzero(front == f).tolist()) == members


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("normalization", ["population", "front"])
def test_order_matches_brute_force_with_ties_and_duplicates(seed, normalization):
    rng = np.random.default_rng(100 + seed)
    s = tied_scores(rng, 50, 2) if seed % 2 else rng.normal(size=(50, 2))
    order = NSGA2Ranker(normalization=normalization, crowding=True).order(torch.from_numpy(s))
    assert order.tolist() == brute_order(s, per_front=normalization == "front")


def test_crowding_order_inside_one_front():
    # One front (a line of trade-offs) with uneven gaps: the isolated interior point must come first
    # after the two boundary points, and the crowded ones last.
    s = np.array([[0.0, 10.0], [1.0, 9.0], [1.1, 8.9], [5.0, 5.0], [9.0, 1.0], [10.0, 0.0], [1.2, 8.8]])
    front = pareto_fronts(s)
    assert (front == 0).all()
    crowd = crowding_distance(s, front, "population")
    assert np.isinf(crowd[[0, 5]]).all() and np.isfinite(crowd[[1, 2, 3, 4, 6]]).all()
    order = NSGA2Ranker(normalization="population", crowding=True).order(torch.from_numpy(s)).tolist()
    assert order[:2] == [0, 5]
    assert order[2] == 3  # the widest gap
    assert set(order[-3:]) == {1, 2, 6}
    assert order == brute_order(s)


def test_utilities_are_a_linspace_best_highest():
    s = torch.tensor([[0.0, 0.0], [2.0, 2.0], [1.0, 1.0], [3.0, 0.5]])
    u = NSGA2Ranker(normalization="population", crowding=True)(s)
    assert sorted(u.tolist()) == pytest.approx(np.linspace(-0.5, 0.5, 4).tolist())
    assert u[0] == pytest.approx(-0.5)  # dominated by everyone
    assert u[2] == pytest.approx(-1 / 6)  # the second front, after the two non-dominated points


def test_constant_objective_gives_no_nan():
    s = torch.stack([torch.arange(10.0), torch.full((10,), 3.0)], dim=1)
    u = NSGA2Ranker(normalization="population", crowding=True)(s)
    assert torch.isfinite(u).all()
    assert int(u.argmax()) == 9
    crowd = crowding_distance(s.numpy(), pareto_fronts(s.numpy()), "population")
    assert not np.isnan(crowd).any()


def test_deterministic_on_duplicates():
    s = torch.tensor([[1.0, 1.0]] * 4 + [[0.0, 2.0]] * 2)
    order = NSGA2Ranker(normalization="population", crowding=True).order(s).tolist()
    assert order == NSGA2Ranker(normalization="population", crowding=True).order(s.clone()).tolist()
    assert order == brute_order(s.numpy())


def test_one_objective_is_a_clear_error():
    with pytest.raises(ValueError, match="at least 2 objectives, got 1"):
        NSGA2Ranker(normalization="population", crowding=True)(torch.randn(8, 1))


def test_unknown_normalization():
    with pytest.raises(ValueError, match="'global'"):
        NSGA2Ranker(normalization="global", crowding=True)


@pytest.mark.parametrize("seed", range(4))
def test_without_crowding_each_front_is_in_index_order(seed):
    s = tied_scores(np.random.default_rng(200 + seed), 60, 2)
    order = NSGA2Ranker(normalization="population", crowding=False).order(torch.from_numpy(s)).tolist()
    assert order == sorted(range(60), key=lambda i: (pareto_fronts(s)[i], i))
    assert order != NSGA2Ranker(normalization="population", crowding=True).order(torch.from_numpy(s)).tolist()


def test_crowding_must_be_a_boolean():
    with pytest.raises(ValueError, match="crowding"):
        NSGA2Ranker(normalization="population", crowding="no")
