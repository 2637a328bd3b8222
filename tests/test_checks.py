"""The constructors' value checks (``qe.checks``): each accepts every valid value, edge values included,
and refuses the others in one line, ``name=value is not allowed; it must be ...``.

Tested: ``refuse``'s format; ``is_integer`` and ``integer`` (booleans are no integers, bounds inclusive);
``real`` (finite, not bool, ``low`` inclusive or strict, subnormal and huge values, the bound as ``:g``);
``boolean`` (no 0/1, no strings); ``choice``; ``within`` (a setting named below the prefix, or a message
after it); ``settings`` (the keyword arguments a class takes); ``keyword_error`` and ``nested`` (an
unknown key, a missing one, a failed check named below the node's key; any other ``TypeError`` left as
it is).
"""

import math

import numpy as np
import pytest

from qe import checks


def refusal(call) -> str:
    with pytest.raises(ValueError) as err:
        call()
    line = str(err.value)
    assert "\n" not in line
    return line


def test_refuse_makes_the_one_line_error_naming_the_value_as_python_writes_it():
    err = checks.refuse("noise.size", -3, "an integer >= 1")
    assert (
        isinstance(err, ValueError) and str(err) == "noise.size=-3 is not allowed; it must be an integer >= 1"
    )
    assert str(checks.refuse("mode", "raw ", "one of ['raw']")) == (
        "mode='raw ' is not allowed; it must be one of ['raw']"
    )


def test_is_integer_takes_ints_of_any_size_and_no_bools_floats_or_strings():
    for value in (0, -1, 7, 2**64, -(2**100)):
        assert checks.is_integer(value)
    for value in (True, False, 1.0, 2.5, "3", None, [1], float("inf")):
        assert not checks.is_integer(value)


def test_integer_accepts_every_int_at_least_low_and_returns_it():
    assert checks.integer("n", 0) == 0
    assert checks.integer("n", -(2**70)) == -(2**70)  # no bound: any int
    assert checks.integer("n", 1, low=1) == 1  # the bound itself
    assert checks.integer("n", 2**64, low=1) == 2**64
    assert checks.integer("n", -5, low=-5) == -5


@pytest.mark.parametrize(
    "value, low, line",
    [
        (0, 1, "n=0 is not allowed; it must be an integer >= 1"),
        (True, 0, "n=True is not allowed; it must be an integer >= 0"),  # a bool is no integer, though >= 0
        (False, None, "n=False is not allowed; it must be an integer"),
        (2.0, None, "n=2.0 is not allowed; it must be an integer"),
        ("3", 1, "n='3' is not allowed; it must be an integer >= 1"),
        (None, 1, "n=None is not allowed; it must be an integer >= 1"),
        (-6, -5, "n=-6 is not allowed; it must be an integer >= -5"),
    ],
)
def test_integer_refuses_what_is_no_int_or_below_low_in_one_line(value, low, line):
    assert refusal(lambda: checks.integer("n", value, low=low)) == line


def test_real_accepts_every_finite_number_within_its_bound_and_returns_a_float():
    for value in (0, 0.0, -1e308, 1.7976931348623157e308, 1e-300, 5e-324, 10**300, np.float64(0.25)):
        assert checks.real("x", value) == float(value) and type(checks.real("x", value)) is float
    assert checks.real("sigma", 1e-300, low=0.0, strict=True) == 1e-300  # just above a strict bound
    assert checks.real("sigma", 5e-324, low=0.0, strict=True) == 5e-324  # the least float above 0
    assert checks.real("x", 0.0, low=0.0) == 0.0  # the bound itself, not strict
    assert checks.real("x", -0.0, low=0.0) == 0.0
    assert checks.real("x", 3, low=2.5) == 3.0


@pytest.mark.parametrize(
    "value, low, strict, line",
    [
        (math.nan, None, False, "x=nan is not allowed; it must be a finite number"),
        (math.inf, 0.0, False, "x=inf is not allowed; it must be a finite number >= 0"),  # above the bound
        (-math.inf, None, False, "x=-inf is not allowed; it must be a finite number"),
        (True, None, False, "x=True is not allowed; it must be a finite number"),
        ("0.5", None, False, "x='0.5' is not allowed; it must be a finite number"),
        (None, 0.0, True, "x=None is not allowed; it must be a finite number > 0"),
        (0.0, 0.0, True, "x=0.0 is not allowed; it must be a finite number > 0"),
        (-0.0, 0.0, True, "x=-0.0 is not allowed; it must be a finite number > 0"),
        (0, 0.0, True, "x=0 is not allowed; it must be a finite number > 0"),
        (-1e-300, 0.0, False, "x=-1e-300 is not allowed; it must be a finite number >= 0"),
        (1e-301, 1e-300, True, "x=1e-301 is not allowed; it must be a finite number > 1e-300"),
        (0.49, 0.5, False, "x=0.49 is not allowed; it must be a finite number >= 0.5"),
    ],
)
def test_real_refuses_what_is_no_finite_number_or_out_of_bounds_in_one_line(value, low, strict, line):
    assert refusal(lambda: checks.real("x", value, low=low, strict=strict)) == line


def test_boolean_takes_true_and_false_only():
    assert checks.boolean("mirrored", True) is True and checks.boolean("mirrored", False) is False
    for value, shown in ((1, "1"), (0, "0"), ("true", "'true'"), (None, "None"), (1.0, "1.0")):
        assert refusal(lambda v=value: checks.boolean("mirrored", v)) == (
            f"mirrored={shown} is not allowed; it must be true or false"
        )


def test_choice_takes_one_of_its_options_and_names_them_all_when_refusing():
    assert checks.choice("mode", "raw", ("centered_ranks", "raw")) == "raw"
    assert checks.choice("mode", "b", (o for o in "ab")) == "b"  # any iterable of options
    assert refusal(lambda: checks.choice("mode", "Raw", ("centered_ranks", "raw"))) == (
        "mode='Raw' is not allowed; it must be one of ['centered_ranks', 'raw']"
    )
    assert refusal(lambda: checks.choice("mode", True, ("centered_ranks", "raw"))) == (
        "mode=True is not allowed; it must be one of ['centered_ranks', 'raw']"
    )
    assert refusal(lambda: checks.choice("k", None, [])) == "k=None is not allowed; it must be one of []"


def test_within_names_a_nested_setting_below_its_prefix_or_puts_the_prefix_before_the_message():
    inner = checks.refuse("clip", -1, "a finite number > 0")
    assert (
        str(checks.within("obs_norm", inner))
        == "obs_norm.clip=-1 is not allowed; it must be a finite number > 0"
    )
    assert str(checks.within("env.task", ValueError("policy.hidden=[0] is not allowed"))) == (
        "env.task.policy.hidden=[0] is not allowed"
    )
    plain = ValueError("noise table of size 3 is smaller than the 6 parameters; raise noise.size")
    assert str(checks.within("make_env", plain)) == (
        "make_env: noise table of size 3 is smaller than the 6 parameters; raise noise.size"
    )
    assert isinstance(checks.within("a", plain), ValueError)


class Part:
    """A part as a config node builds it: a positional argument from the building code, checked settings."""

    def __init__(self, dim, clip=5.0, *extra, mode="raw", **more):
        self.dim = checks.integer("dim", dim, low=1)
        self.clip = checks.real("clip", clip, low=0.0, strict=True)
        self.mode = checks.choice("mode", mode, ("raw", "ranks"))


class Strict:
    def __init__(self, dim, clip=5.0, *, mode="raw"):
        self.dim, self.clip = Part(dim, clip, mode=mode).dim, clip


def test_settings_are_the_keyword_arguments_a_class_or_function_takes_in_order():
    assert checks.settings(Part) == ["dim", "clip", "mode"]  # not *extra nor **more

    def fn(a, /, b, c=1, *, d):
        pass

    assert checks.settings(fn) == ["b", "c", "d"]  # a positional-only one no node can set


def test_keyword_error_names_an_unknown_key_with_the_settings_the_node_may_hold():
    with pytest.raises(TypeError) as err:
        Strict(3, bogus=1)
    assert str(checks.keyword_error("env.obs", Strict, err.value)) == (
        "unknown config key env.obs.bogus; Strict takes ['dim', 'clip', 'mode']"
    )
    assert str(checks.keyword_error("env.obs", Strict, err.value, given=["dim"])) == (
        "unknown config key env.obs.bogus; Strict takes ['clip', 'mode']"
    )


def test_keyword_error_names_the_missing_keys_and_leaves_other_type_errors():
    def fn(a, b, *, c):
        pass

    with pytest.raises(TypeError) as err:
        fn()
    assert str(checks.keyword_error("node", fn, err.value)) == "node lacks a, b, which fn requires"
    with pytest.raises(TypeError) as err:
        fn(1, 2)
    assert str(checks.keyword_error("node", fn, err.value)) == "node lacks c, which fn requires"
    with pytest.raises(TypeError) as err:
        fn(1, 2, a=1, c=3)  # not about a key the node holds
    assert checks.keyword_error("node", fn, err.value) is None
    assert (
        checks.keyword_error("node", fn, TypeError("unsupported operand type(s) for +: 'int' and 'str'"))
        is None
    )


def test_nested_builds_the_part_or_names_its_refusal_below_the_node_s_key():
    part = checks.nested("env.obs", Strict, 3, clip=0.5)
    assert isinstance(part, Strict) and (part.dim, part.clip) == (3, 0.5)
    assert refusal(lambda: checks.nested("env.obs", Strict, 3, clip=0)) == (
        "env.obs.clip=0 is not allowed; it must be a finite number > 0"
    )
    assert refusal(lambda: checks.nested("env.obs", Strict, 3, mode="other")) == (
        "env.obs.mode='other' is not allowed; it must be one of ['raw', 'ranks']"
    )
    assert refusal(lambda: checks.nested("env.obs", Strict, 3, clp=1.0)) == (
        "unknown config key env.obs.clp; Strict takes ['clip', 'mode']"  # dim: the building code's own
    )
    assert refusal(lambda: checks.nested("env.obs", Strict)) == "env.obs lacks dim, which Strict requires"


def test_nested_leaves_a_type_error_raised_deeper_as_it_is():
    class Deeper:
        def __init__(self, size=1):
            self.size = len(size)

    with pytest.raises(TypeError, match=r"^object of type 'int' has no len\(\)$"):
        checks.nested("node", Deeper, size=3)


def test_numpy_integers_are_integers():
    assert checks.integer("population", np.int64(10), low=2) == 10
    assert checks.real("sigma", np.int64(1), low=0.0) == 1.0
    assert checks.real("sigma", np.float32(0.5), low=0.0) == 0.5  # numpy floats are numbers too
    assert refusal(lambda: checks.real("sigma", np.bool_(True))).startswith("sigma=")  # but not its bools


def test_an_int_too_large_for_a_float_is_refused_in_one_line():
    assert refusal(lambda: checks.real("sigma", 10**400)).startswith("sigma=1000")


def test_an_unknown_key_of_a_class_that_inherits_its_init_is_named():
    class Child(Strict):
        pass

    assert refusal(lambda: checks.nested("env.obs", Child, 3, clp=1.0)) == (
        "unknown config key env.obs.clp; Child takes ['clip', 'mode']"
    )
