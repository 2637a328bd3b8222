"""The run's own settings dataclasses (``qe.run.settings``): ``Launch``, ``Outputs`` and ``Method``.

Tested without a run (``tests/run/test_settings.py`` covers ``world_for`` and its place among a run's
refusals): every valid value is accepted, edge values included; each bad value is refused in one line
naming its key, the first bad key first; the settings are frozen; built as ``qe.run.build`` builds them
(``checks.nested`` below the node's key), an unknown or missing key is named; ``Method`` keeps what the
config names, its phases None by default.
"""

import dataclasses
import math

import pytest

from qe import checks
from qe.run.settings import Launch, Method, Outputs

LAUNCH = {"workers": "auto", "worker_timeout_s": 600.0, "resume": "auto", "portable": False}  # conf's
OUTPUTS = {"population_every": 10, "histogram": True, "keep_checkpoints": 2}


def refusal(cls, **settings) -> str:
    with pytest.raises(ValueError) as err:
        cls(**settings)
    line = str(err.value)
    assert "\n" not in line
    return line


@pytest.mark.parametrize(
    "key, values",
    [
        ("workers", ["auto", 1, 2, 64, 10**6]),
        ("worker_timeout_s", [1e-300, 0.5, 1, 600, 600.0, 1e300]),
        ("resume", ["auto", "other_code", True, False]),
        ("portable", [True, False]),
    ],
)
def test_launch_accepts_every_valid_value(key, values):
    for value in values:
        assert getattr(Launch(**{**LAUNCH, key: value}), key) == value


@pytest.mark.parametrize(
    "key, value, allowed",
    [
        ("workers", 0, "auto or an integer >= 1"),
        ("workers", -2, "auto or an integer >= 1"),
        ("workers", True, "auto or an integer >= 1"),  # a bool is no count
        ("workers", 2.0, "auto or an integer >= 1"),
        ("workers", "Auto", "auto or an integer >= 1"),
        ("workers", None, "auto or an integer >= 1"),
        ("worker_timeout_s", 0, "a finite number > 0"),
        ("worker_timeout_s", -1.0, "a finite number > 0"),
        ("worker_timeout_s", math.inf, "a finite number > 0"),
        ("worker_timeout_s", math.nan, "a finite number > 0"),
        ("worker_timeout_s", True, "a finite number > 0"),
        ("worker_timeout_s", "600", "a finite number > 0"),
        ("resume", "yes", "auto, true, false or other_code"),
        ("resume", "true", "auto, true, false or other_code"),
        ("resume", 1, "auto, true, false or other_code"),  # an int is no bool
        ("resume", 0, "auto, true, false or other_code"),
        ("resume", None, "auto, true, false or other_code"),
        ("portable", 1, "true or false"),
        ("portable", "false", "true or false"),
        ("portable", None, "true or false"),
    ],
)
def test_launch_refuses_each_bad_value_in_one_line_naming_its_key(key, value, allowed):
    assert (
        refusal(Launch, **{**LAUNCH, key: value}) == f"{key}={value!r} is not allowed; it must be {allowed}"
    )


def test_launch_names_its_first_bad_key_first():
    line = refusal(Launch, workers=0, worker_timeout_s=0, resume="x", portable=2)
    assert line.startswith("workers=0 is not allowed")
    line = refusal(Launch, **{**LAUNCH, "worker_timeout_s": 0, "portable": 2})
    assert line.startswith("worker_timeout_s=0 is not allowed")


@pytest.mark.parametrize(
    "key, values",
    [
        ("population_every", [1, 2, 10**9]),
        ("histogram", [True, False]),
        ("keep_checkpoints", [0, 1, 100]),
    ],
)
def test_outputs_accept_every_valid_value(key, values):
    for value in values:
        assert getattr(Outputs(**{**OUTPUTS, key: value}), key) == value


@pytest.mark.parametrize(
    "key, value, allowed",
    [
        ("population_every", 0, "an integer >= 1"),
        ("population_every", True, "an integer >= 1"),
        ("population_every", 2.0, "an integer >= 1"),
        ("population_every", "10", "an integer >= 1"),
        ("histogram", 1, "true or false"),
        ("histogram", "yes", "true or false"),
        ("keep_checkpoints", -1, "an integer >= 0"),
        ("keep_checkpoints", False, "an integer >= 0"),  # a bool is no count, though it is >= 0
        ("keep_checkpoints", 2.5, "an integer >= 0"),
        ("keep_checkpoints", None, "an integer >= 0"),
    ],
)
def test_outputs_refuse_each_bad_value_in_one_line_naming_its_key(key, value, allowed):
    assert (
        refusal(Outputs, **{**OUTPUTS, key: value}) == f"{key}={value!r} is not allowed; it must be {allowed}"
    )


def test_the_settings_are_frozen():
    launch, outputs = Launch(**LAUNCH), Outputs(**OUTPUTS)
    method = Method("es", "ES", None, {"fitness": {}}, {"_target_": "x"})
    for settings, key in ((launch, "workers"), (outputs, "histogram"), (method, "label")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(settings, key, 3)
    assert launch == Launch(**LAUNCH) and outputs == Outputs(**OUTPUTS)


def test_built_below_their_node_a_bad_value_or_key_is_named_there():
    assert checks.nested("output", Outputs, **OUTPUTS) == Outputs(**OUTPUTS)
    with pytest.raises(ValueError) as err:
        checks.nested("output", Outputs, **{**OUTPUTS, "keep_checkpoints": -1})
    assert str(err.value) == "output.keep_checkpoints=-1 is not allowed; it must be an integer >= 0"
    with pytest.raises(ValueError) as err:
        checks.nested("output", Outputs, **OUTPUTS, histogramm=True)
    assert str(err.value) == (
        "unknown config key output.histogramm; Outputs takes "
        "['population_every', 'histogram', 'keep_checkpoints']"
    )
    with pytest.raises(ValueError) as err:
        checks.nested("objective", Method, name="es")
    assert str(err.value) == "objective lacks label, color, objectives, ranker, which Method requires"


def test_method_keeps_what_the_config_names_its_phases_none_by_default():
    objectives, ranker = {"fitness": {"_target_": "qe.objectives.Fitness"}}, {"_target_": "ranker"}
    method = Method("es", "ES", None, objectives, ranker)
    assert (method.name, method.label, method.color, method.phases) == ("es", "ES", None, None)
    assert method.objectives is objectives and method.ranker is ranker
    phases = {"explore": ["novelty"], "exploit": ["fitness"]}
    assert Method("me_es", "ME-ES", "#1f77b4", objectives, ranker, phases).phases == phases
    assert [f.name for f in dataclasses.fields(Method)] == checks.settings(Method)
