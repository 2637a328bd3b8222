"""The final-position figure's view: square, and holding the offspring, the walls and the start."""

import numpy as np

from qe.run.figures import final_position_histogram, square_extent

WALLS = np.array([[2.5, 5.6, 1.4, 1.6], [2.5, 5.6, -1.6, -1.4], [5.4, 5.6, -1.6, 1.6]])


def test_a_population_pinned_at_the_wall_is_shown_with_the_start():
    pinned = np.full((1000, 2), [5.45, -1.43])
    lo, hi = square_extent(pinned, WALLS)
    assert (lo < [0.0, -1.6]).all() and (hi > [5.6, 1.6]).all()  # the start and the whole trap in view
    assert np.isclose(hi[0] - lo[0], hi[1] - lo[1])  # square


def test_every_offspring_and_wall_is_inside_the_view(tmp_path):
    xy = np.random.default_rng(0).normal(10.0, 8.0, size=(500, 2))
    lo, hi = square_extent(xy, WALLS)
    everything = np.concatenate([xy, WALLS[:, [0, 2]], WALLS[:, [1, 3]]])
    assert (everything > lo).all() and (everything < hi).all()
    path = final_position_histogram(xy, tmp_path / "f.png", {"boxes": WALLS.tolist()}, "t")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_maze_is_in_view_with_its_own_start_and_goal(tmp_path):
    xy = np.random.default_rng(1).normal(0.0, 1.0, size=(200, 2))
    geometry = {"boxes": WALLS.tolist(), "start": [-25.0, -25.0], "goal": [35.0, -25.0]}
    lo, hi = square_extent(xy, WALLS, np.array([geometry["start"], geometry["goal"]]))
    assert (lo < [-25.0, -25.0]).all() and (hi > [35.0, -25.0]).all()
    path = final_position_histogram(xy, tmp_path / "m.png", geometry, "t")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
