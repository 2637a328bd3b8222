"""A run's identity (``qe.run.identity``): which keys define a run, and the refusal's one-line account of
how two runs differ."""

from qe.run.identity import NAMED_DIFFERENCES, differences, resumable, run_identity


def test_what_may_change_on_resume_is_left_out_of_the_identity(compose_cfg):
    identity = run_identity(compose_cfg("env=deceptive_point"))
    assert {"seed", "population", "sigma", "noise.seed", "env.name"} <= set(identity)
    assert not any(resumable(key) for key in identity)
    assert resumable("generations") and resumable("output.population_every") and resumable("logger.mode")
    assert not resumable("generations_extra") and not resumable("env.task.batch")


def test_differences_name_each_differing_key_with_both_values():
    theirs = {"population": 100, "sigma": 0.02, "env.name": "point", "only_there": 1}
    ours = {"population": 200, "sigma": 0.02, "env.name": "point", "only_here": [1, 2]}
    assert differences(theirs, ours) == [
        "only_here unset there, [1, 2] here",
        "only_there 1 there, unset here",
        "population 100 there, 200 here",
    ]
    assert differences(theirs, dict(theirs)) == []


def test_a_group_against_a_leaf_is_one_difference_named_at_the_group():
    theirs = {"env.trap.depth": 0.1, "env.trap.width": 0.2, "env.trapeze": 1}
    ours = {"env.trap": None, "env.trapeze": 1}
    assert differences(theirs, ours) == ["env.trap {'depth': 0.1, 'width': 0.2} there, None here"]
    assert differences(ours, theirs) == ["env.trap None there, {'depth': 0.1, 'width': 0.2} here"]


def test_the_line_names_the_first_differences_and_counts_the_rest():
    theirs = {f"k{i:02d}": i for i in range(20)}
    ours = {f"k{i:02d}": -i for i in range(20)}
    phrases = differences(theirs, ours)
    assert phrases[:NAMED_DIFFERENCES] == [
        f"k{i:02d} {i} there, {-i} here" for i in range(1, NAMED_DIFFERENCES + 1)
    ]
    assert phrases[NAMED_DIFFERENCES:] == [f"and {19 - NAMED_DIFFERENCES} more keys"]


def test_long_values_are_cut_short():
    (phrase,) = differences({"fn": "x" * 200}, {"fn": "y"})
    assert phrase.startswith("fn 'xxx") and "..." in phrase and len(phrase) < 100


def test_a_group_one_side_lacks_is_one_difference_named_at_its_root():
    theirs = {"objective.name": "es", "objective.ranker": "scalar"}
    ours = {
        "objective.name": "qe",
        "objective.ranker": "scalar",
        "objective.parts.ev.a": 1,
        "objective.parts.ev.b": 2,
    }
    assert differences(theirs, ours) == [
        "objective.name 'es' there, 'qe' here",
        "objective.parts unset there, {'ev': {'a': 1, 'b': 2}} here",
    ]
