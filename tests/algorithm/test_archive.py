"""The MAP-Elites archive (pyribs) as the strategy uses it: insertion against a hand-built grid, the
state that restores it, and the one-line refusals of bad cells and bounds."""

import numpy as np
import pytest
import torch

from qe.algorithm import archive as archives

LOW, HIGH, DIMS = np.array([-50.0, -50.0]), np.array([50.0, 50.0]), np.array([10, 5])


def hand_cell(bc: np.ndarray) -> int:
    """The cell of a BC in a 10 × 5 grid over [−50, 50]², built by hand: out-of-bounds BCs in the edge
    cells, the cells numbered row-major."""
    ij = np.clip(np.floor((bc - LOW) / (HIGH - LOW) * DIMS).astype(int), 0, DIMS - 1)
    return int(ij[0] * DIMS[1] + ij[1])


def test_offers_fill_and_replace_as_a_hand_built_grid_with_strict_replacement():
    rng = np.random.default_rng(0)
    archive = archives.grid(3, DIMS.tolist(), [[-50, 50], [-50, 50]], qd_score_offset=-100.0)
    hand: dict[int, tuple[float, np.ndarray, np.ndarray]] = {}
    for step in range(400):
        bc = rng.uniform(-80, 80, 2)  # a third of them outside the bounds
        fitness = float(rng.integers(-5, 5))  # many ties: an equal return must not replace
        theta = torch.tensor(rng.normal(size=3), dtype=torch.float32)
        cell, status = archives.offer(archive, theta, fitness, torch.tensor(bc))
        expected = hand_cell(bc)
        assert cell == expected
        if expected not in hand:
            assert status == 2
            hand[expected] = (fitness, bc, theta.numpy())
        elif fitness > hand[expected][0]:
            assert status == 1
            hand[expected] = (fitness, bc, theta.numpy())
        else:
            assert status == 0, (step, fitness, hand[expected][0])
    elites = archives.elites(archive, ("solution", "objective", "measures"))
    assert sorted(elites) == sorted(hand)
    for cell, (fitness, bc, theta) in hand.items():
        assert elites[cell]["objective"] == fitness
        assert np.array_equal(elites[cell]["measures"], bc)
        assert np.array_equal(elites[cell]["solution"], theta)
    stats = archive.stats
    assert stats.coverage == pytest.approx(len(hand) / 50)
    assert stats.qd_score == pytest.approx(sum(f + 100.0 for f, _, _ in hand.values()))


def test_the_saved_state_restores_the_same_elites():
    archive = archives.grid(2, [4, 4], [[0, 1], [0, 1]], qd_score_offset=0.0)
    for i in range(6):
        archives.offer(
            archive, torch.tensor([i, -i], dtype=torch.float32), float(i), torch.tensor([i / 6, 0.5])
        )
    saved = archives.state(archive)
    again = archives.grid(2, [4, 4], [[0, 1], [0, 1]], qd_score_offset=0.0)
    archives.restore(again, saved)
    for key, value in archives.state(again).items():
        assert torch.equal(value, saved[key]), key
    assert again.stats.qd_score == archive.stats.qd_score
    other = archives.grid(2, [2, 2], [[0, 1], [0, 1]], qd_score_offset=0.0)
    with pytest.raises(ValueError, match="another archive"):
        archives.restore(other, saved)


def test_a_cvt_archive_takes_the_same_offers():
    archive = archives.cvt(2, cells=20, ranges=[[-1, 1], [-1, 1]], qd_score_offset=-1.0, samples=2000, seed=3)
    cell, status = archives.offer(archive, torch.zeros(2), 0.5, torch.tensor([0.2, 0.1]))
    assert status == 2 and archives.cell_of(archive, torch.tensor([0.2, 0.1])) == cell
    assert archives.offer(archive, torch.ones(2), 0.5, torch.tensor([0.2, 0.1]))[1] == 0


@pytest.mark.parametrize(
    "dims, ranges, match",
    [
        ([0, 10], [[-1, 1], [-1, 1]], r"archive.dims=\[0, 10\] is not allowed"),
        ([10], [[-1, 1], [-1, 1]], "one entry per BC dimension"),
        ([10, 10], [[1, -1], [-1, 1]], r"archive.ranges=.* low < high"),
        ([10, 10], [[-1, float("inf")], [-1, 1]], r"archive.ranges=.* finite"),
        ([10, 10], [-1, 1], r"archive.ranges=.* pairs"),
    ],
)
def test_bad_cells_or_bounds_are_refused_in_one_line(dims, ranges, match):
    with pytest.raises(ValueError, match=match) as err:
        archives.grid(4, dims, ranges, qd_score_offset=0.0)
    assert "\n" not in str(err.value)
