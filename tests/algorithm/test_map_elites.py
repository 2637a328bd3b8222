"""ME-ES's parts on plain tensors: the parent rules (ME-ES's code and QDax's) against hand computations,
the choice from a scripted archive, the training return b a cell keeps, and the config checks."""

import functools

import pytest
import torch

from qe.algorithm import archive as archives
from qe.algorithm.es import Request, Sampling, gradient
from qe.algorithm.map_elites import MapElitesES, exploit_probabilities, explore_probabilities
from qe.algorithm.noise import NoiseTable
from qe.evaluation.records import Evaluation
from qe.objectives import Novelty

F64 = torch.float64


def test_code_explore_biases_the_five_most_novel():
    novelty = torch.tensor([1.0, 7.0, 2.0, 6.0, 3.0, 5.0, 4.0], dtype=F64)
    p = explore_probabilities(novelty, "code")
    top = torch.tensor([0.0, 7.0, 0.0, 6.0, 3.0, 5.0, 4.0], dtype=F64)  # all but the 5 most novel at 0
    assert torch.allclose(p, 0.1 / 7 + 0.9 * top / top.sum())
    assert p.sum().item() == pytest.approx(1.0)


def test_explore_without_novelty_is_uniform_and_qdax_is_uniform_over_the_top_five():
    assert torch.equal(
        explore_probabilities(torch.zeros(4, dtype=F64), "code"), torch.full((4,), 0.25, dtype=F64)
    )
    p = explore_probabilities(torch.tensor([1.0, 7.0, 2.0, 6.0, 3.0, 5.0, 4.0], dtype=F64), "qdax")
    assert torch.equal(p, torch.tensor([0, 0.2, 0, 0.2, 0.2, 0.2, 0.2], dtype=F64))


def test_code_exploit_takes_the_best_cell_on_heads_or_while_few_are_filled():
    b = torch.tensor([3.0, 9.0, 1.0, 2.0], dtype=F64)
    for coin in (0.1, 0.9):  # fewer than 5 cells: the best whatever the coin
        assert torch.equal(exploit_probabilities(b, b, "code", coin), torch.tensor([0, 1.0, 0, 0], dtype=F64))
    b = torch.tensor([3.0, 9.0, 1.0, 2.0, 8.0, -1.0, 4.0, 0.0], dtype=F64)
    assert int(torch.argmax(exploit_probabilities(b, b, "code", 0.2))) == 1


def test_code_exploit_on_tails_takes_the_two_best_of_the_last_five_in_proportion():
    # 8 cells: the recent ones are cells 4..7 (the last 5, but no earlier than the middle), b shifted so
    # its least (−1) is 1: the two best recent, cells 4 (8 → 10) and 6 (4 → 6), at 10/16 and 6/16
    b = torch.tensor([3.0, 9.0, 1.0, 2.0, 8.0, -1.0, 4.0, 0.0], dtype=F64)
    p = exploit_probabilities(b, b, "code", 0.7)
    assert torch.allclose(p, torch.tensor([0, 0, 0, 0, 10 / 16, 0, 6 / 16, 0], dtype=F64))


def test_among_equal_returns_the_later_cell_is_the_best_as_in_the_code():
    # a step's b goes to the cell it left and to the cell it made: ties are common, and the code's flipped
    # argsort takes the more recently discovered
    b = torch.tensor([4.0, 1.0, 4.0, 2.0], dtype=F64)
    assert int(torch.argmax(exploit_probabilities(b, b, "code", 0.1))) == 2
    b = torch.tensor([0.0, 0.0, 0.0, 0.0, 3.0, 1.0, 3.0, 3.0], dtype=F64)  # recent: cells 4..7
    p = exploit_probabilities(b, b, "code", 0.9)
    assert torch.allclose(p, torch.tensor([0, 0, 0, 0, 0, 0, 0.5, 0.5], dtype=F64))


def test_qdax_exploit_is_uniform_over_the_two_fittest_or_the_two_best_recent():
    fitness = torch.tensor([3.0, 9.0, 1.0, 2.0, 8.0, -1.0, 4.0, 0.0], dtype=F64)
    best = exploit_probabilities(fitness * 0, fitness, "qdax", 0.2)
    assert torch.equal(best, torch.tensor([0, 0.5, 0, 0, 0.5, 0, 0, 0], dtype=F64))
    recent = exploit_probabilities(fitness * 0, fitness, "qdax", 0.7)  # of cells 3..7
    assert torch.equal(recent, torch.tensor([0, 0, 0, 0, 0.5, 0, 0.5, 0], dtype=F64))


def centre(theta: torch.Tensor) -> Evaluation:
    """A scripted measurement: two episodes whose BC is θ's first two entries, return their sum."""
    bc = theta[:2].double().repeat(2, 1)
    return Evaluation(torch.arange(2), bc.sum(dim=1).float(), bc.float())


def strategy(phases=("exploit", "explore"), parent_rule="code", seed=0, steps=2, dim=4) -> MapElitesES:
    novelty = Novelty(k=3, archive_add="center", distance="squared")
    grid = functools.partial(archives.grid, dims=[10, 10], ranges=[[-5, 5], [-5, 5]], qd_score_offset=-10)
    return MapElitesES(
        lambda gen: torch.zeros(dim), grid, novelty, phases=list(phases), steps_per_parent=steps,
        parent_rule=parent_rule, sampling=Sampling(4, 0.1, True, 2, seed, NoiseTable(10_000, seed=0)),
        optimizer=functools.partial(torch.optim.Adam, lr=0.1),
    )  # fmt: skip


def measure(me: MapElitesES, generation: int) -> list[str]:
    """What the trainer does with ``measurements``: each centre measured (scripted), shown to the novelty
    archive as to every part, then handed back; returns the tags."""
    wanted = me.measurements(generation)
    evaluations = [centre(m.params) for m in wanted]
    for ev in evaluations:
        me.novelty.observe(ev, generation)
    me.measured(wanted, evaluations)
    return [m.tag for m in wanted]


def step(me: MapElitesES, request: Request, returns: list[float], moved_to: list[float], g: int) -> None:
    """A step whose offspring returned ``returns``, its centre then put at ``moved_to``, measured."""
    ev = Evaluation(torch.arange(4), torch.tensor(returns), torch.zeros(4, 2))
    me.tell(request, torch.zeros(4, dtype=F64), ev)
    me._center.data.copy_(torch.tensor(moved_to))  # as if the step had moved the centre there
    assert measure(me, g + 1) == [f"g{g + 1}"]


def scripted(me: MapElitesES, points: list[tuple[float, float, float]]) -> None:
    """Elites at the BCs (x, y) with training return b, offered in order (each its own cell)."""
    for x, y, b in points:
        theta = torch.tensor([x, y, 0.0, 0.0])
        assert me.offer(theta, centre(theta), b) == 2
        me.novelty.observe(centre(theta), 0)


def test_the_parent_is_drawn_from_the_phases_probabilities_by_seed_and_generation():
    me = strategy(phases=("exploit",))
    scripted(me, [(-4, -4, 0.0), (-2, 0, 5.0), (0, 2, 1.0), (2, 2, 3.0), (4, 0, 2.0), (4, 4, 4.0)])
    # exploit, 6 cells: heads → cell 1 (b 5); tails → the 2 best of the last 3 recent (b 3 and 4)
    picks = []
    for g in range(0, 4000, 2):
        me.choose(g)
        picks.append(me.discovered.index(me.parent))
    share = {i: picks.count(i) / len(picks) for i in set(picks)}
    assert set(share) == {1, 3, 5}
    assert share[1] == pytest.approx(0.5, abs=0.04)
    assert share[5] == pytest.approx(0.5 * 5 / 9, abs=0.04)  # b 4 and 3 shifted by 1: 5 and 4
    again = strategy(phases=("exploit",))
    scripted(again, [(-4, -4, 0.0), (-2, 0, 5.0), (0, 2, 1.0), (2, 2, 3.0), (4, 0, 2.0), (4, 4, 4.0)])
    for g in (0, 2, 40):
        me.choose(g), again.choose(g)
        assert me.parent == again.parent
        assert torch.equal(
            me._center, torch.tensor(archives.elites(me.archive, ("solution",))[me.parent]["solution"])
        )


def test_an_explore_parent_is_the_far_elite_as_often_as_its_novelty_says():
    me = strategy(phases=("explore",))
    cluster = [(0, 0, 0.0), (1.5, 0, 0.0), (0, 1.5, 0.0), (1.5, 1.5, 0.0), (-1.5, 0, 0.0), (0, -1.5, 0.0)]
    scripted(me, [*cluster, (4.5, 4.5, 0.0)])  # one far elite: the most novel by far
    bcs = torch.tensor([[x, y] for x, y, _ in [*cluster, (4.5, 4.5, 0.0)]], dtype=F64)
    novelty = me.novelty.novelty(bcs, members=True)  # squared distances to the 2 others nearest
    assert novelty[-1].item() == pytest.approx((18 + 29.25) / 2)
    p = me.probabilities("explore", coin=0.0)
    assert torch.allclose(p, explore_probabilities(novelty, "code")) and p[-1] > 0.5
    far = archives.cell_of(me.archive, torch.tensor([4.5, 4.5]))
    picks = []
    for g in range(0, 4000, 2):
        me.choose(g)
        picks.append(me.parent)
    assert picks.count(far) / len(picks) == pytest.approx(p[-1].item(), abs=0.04)


def test_b_follows_the_step_that_made_an_elite_and_the_steps_taken_from_it():
    me = strategy(phases=("exploit",), steps=100)
    with pytest.raises(RuntimeError, match="the chain's centre is not measured"):
        me.ask(0)
    assert measure(me, 0) == ["init"]  # θ_0 = 0 measured and entered: b = its own return, 0
    request = me.ask(0)
    start = me.parent
    assert me.best_train == {start: 0.0} and me.phase == "exploit" and measure(me, 0) == []
    step(me, request, [1.0, 7.0, 2.0, 3.0], [1.0, 1.0, 0.0, 0.0], 0)
    moved = archives.cell_of(me.archive, torch.tensor([1.0, 1.0]))
    # the step went from the start cell's elite (its b becomes 7) and made a new elite (b 7 too)
    assert me.best_train == {start: 7.0, moved: 7.0} and me.status == 2
    step(me, request, [1.0, 2.0, 9.0, 3.0], [1.0, 1.05, 0.0, 0.0], 1)  # the same cell, higher: replaced
    assert me.status == 1 and me.best_train == {start: 7.0, moved: 9.0}
    step(me, request, [4.0, 2.0, 0.0, 3.0], [1.0, 1.02, 0.0, 0.0], 2)  # a lower return, kept out
    # the step came from the cell's elite, so its b is this step's best (4); the offer is kept out
    assert me.status == 0 and me.best_train == {start: 7.0, moved: 4.0}
    step(me, request, [5.0, 2.0, 0.0, 3.0], [1.0, 1.02, 0.0, 0.0], 3)
    # this step came from a centre that is not the elite: no b changes
    assert me.status == 0 and me.best_train == {start: 7.0, moved: 4.0}


def test_the_gradient_scale_is_the_codes_or_the_textbooks():
    me = strategy()
    measure(me, 0)
    request = me.ask(0)
    u = torch.tensor([0.5, -0.5, 0.25, -0.25], dtype=F64)
    ev = Evaluation(torch.arange(4), torch.zeros(4), torch.zeros(4, 2))
    assert torch.allclose(me.tell(request, u, ev), gradient(request.offspring, u) * 0.1)
    me.gradient_scale = "sigma"
    assert torch.allclose(me.tell(request, u, ev), gradient(request.offspring, u))
    assert (
        request.phase == "exploit" and request.center is me.measured_center and request.center_episodes == 0
    )


@pytest.mark.parametrize(
    "change, match",
    [
        ({"phases": ["explore", "wander"]}, r"phases=\['explore', 'wander'\] is not allowed"),
        ({"phases": []}, r"phases=\[\] is not allowed"),
        ({"steps_per_parent": 0}, "steps_per_parent=0 is not allowed"),
        ({"parent_rule": "random"}, "parent_rule='random' is not allowed"),
        ({"gradient_scale": "none"}, "gradient_scale='none' is not allowed"),
    ],
)
def test_bad_settings_are_refused_in_one_line(change, match):
    settings = dict(phases=["exploit"], steps_per_parent=10, parent_rule="code", gradient_scale="code")
    settings.update(change)
    with pytest.raises(ValueError, match=match) as err:
        MapElitesES(
            lambda gen: torch.zeros(2),
            functools.partial(archives.grid, dims=[2, 2], ranges=[[0, 1], [0, 1]], qd_score_offset=0),
            Novelty(k=3, archive_add="center", distance="plain"),
            sampling=Sampling(4, 0.1, True, 2, 0, NoiseTable(1000, seed=0)),
            **settings,
        )
    assert "\n" not in str(err.value)
