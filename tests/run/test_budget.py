"""What a run will cost, estimated before it starts (``qe.run.budget``), with real tasks and this machine's
memory.

Tested: ``available_memory`` reads this machine's; ``check_generation`` accepts a generation that fits and
refuses one that does not in one line naming the largest item's config key, counting the processes that
share the machine and leaving items under 5 MB out of the figures; ``announce_size`` warns only above
``WARN_STEPS`` env steps per worker or ``WARN_SECONDS`` at the measured speed, never for a task without env
steps; ``processes_here`` reads ``LOCAL_WORLD_SIZE``.
"""

import functools
import logging
import math

import pytest

from qe.envs import PointEnv
from qe.evaluation.tasks import FunctionTask
from qe.run import budget
from qe.run.budget import GB, WARN_SECONDS, WARN_STEPS
from tests.builders import env_task, point_robot

REFUSAL = (
    r"^a generation needs about [\d.]+ GB{per} \({parts}\){total}, and this machine has [\d.]+ GB "
    r"available: lower {key}$"
)
ONE = {"per": "", "total": ""}  # one process: the generation's figure alone


@pytest.fixture(scope="module")
def sphere():
    return FunctionTask("qe.envs.functions:sphere", dim=6)


def point(batch_size=4, **settings):
    make = functools.partial(PointEnv, **point_robot(max_steps=20))
    return env_task(make, {"hidden": [8]}, 20, batch_size, **settings)


def test_available_memory_is_this_machine_s_at_most_its_total():
    with open("/proc/meminfo") as f:
        total = next(int(line.split()[1]) * 1024 for line in f if line.startswith("MemTotal:"))
    available = budget.available_memory()
    assert isinstance(available, int) and 0 < available <= total


def test_a_generation_that_fits_is_accepted(sphere):
    budget.check_generation(sphere, population=64, params=6, agents=1, noise_size=200_000, processes=1)
    budget.check_generation(sphere, population=10_000, params=6, agents=5, noise_size=10**7, processes=16)
    budget.check_generation(point(), population=64, params=82, agents=1, noise_size=200_000, processes=2)


@pytest.mark.parametrize(
    "settings, parts, key",
    [
        ({"noise_size": 10**12}, r"the noise table 4000\.00 GB", r"noise\.size"),
        ({"params": 10**11}, r"centres and optimizer states 1600\.00 GB", r"the policy's size"),
        ({"population": 10**11}, r"per-offspring results 6400\.00 GB", "population"),
    ],
)
def test_a_generation_that_does_not_fit_is_refused_naming_the_largest_item(sphere, settings, parts, key):
    given = {"population": 64, "params": 6, "agents": 1, "noise_size": 1000, "processes": 1, **settings}
    with pytest.raises(ValueError, match=REFUSAL.format(parts=parts, key=key, **ONE)):
        budget.check_generation(sphere, **given)


def test_the_task_s_own_memory_counts_and_its_keys_are_named():
    task = FunctionTask("qe.envs.functions:sphere", dim=6, chunk=10**10)  # 10¹⁰ rows a call: 480 GB
    pattern = REFUSAL.format(
        parts=r"the task's parameter rows of a call 480\.00 GB",
        key=r"env\.task\.chunk",
        **ONE,
    )
    with pytest.raises(ValueError, match=pattern):
        budget.check_generation(task, population=64, params=6, agents=1, noise_size=1000, processes=1)


def test_an_env_task_s_own_memory_names_its_slots_and_policies():
    make = functools.partial(PointEnv, **point_robot(max_steps=20))
    task = env_task(make, {"hidden": [10**5, 10**5]}, 20, 4)  # 4 slots of 10¹⁰ parameters: 480 GB
    pattern = REFUSAL.format(
        parts=r"the task's env slots and policies [\d.]+ GB",
        key=r"the policy's size or env\.task\.batch_size",
        **ONE,
    )
    with pytest.raises(ValueError, match=pattern):
        budget.check_generation(task, population=64, params=82, agents=1, noise_size=1000, processes=1)


def test_the_processes_that_share_the_machine_multiply_what_it_needs(sphere):
    size = int(0.25 * budget.available_memory() / budget.FLOAT32)  # a quarter of what is free, once
    budget.check_generation(sphere, population=64, params=6, agents=1, noise_size=size, processes=1)
    with pytest.raises(
        ValueError,
        match=REFUSAL.format(parts=".*", per=" per process", total=r"; 8 processes need [\d.]+ GB", key=".*"),
    ):
        budget.check_generation(sphere, population=64, params=6, agents=1, noise_size=size, processes=8)


def test_the_refusal_s_figures_leave_out_items_under_5_mb(monkeypatch):
    """This machine's free memory changes from call to call; fixed here, the line's figures are exact."""
    monkeypatch.setattr(budget, "available_memory", lambda: 10 * GB)
    items = {"a": (6e9, "a.size"), "b": (4.99e6, "b.size"), "c": (1.5e9, "c.size")}
    with pytest.raises(ValueError) as refusal:
        budget.refuse_if_too_large(items, processes=2)
    assert str(refusal.value) == (
        "a generation needs about 7.5 GB per process (a 6.00 GB, c 1.50 GB); 2 processes need 15.0 GB, and "
        "this machine has 10.0 GB available: lower a.size"
    )
    budget.refuse_if_too_large(items, processes=1)  # 7.5 GB of 10
    budget.refuse_if_too_large({"a": (5e9, "a.size")}, processes=2)  # exactly what is available


def test_nothing_is_refused_where_the_machine_s_memory_is_unknown(monkeypatch, sphere):
    monkeypatch.setattr(budget, "available_memory", lambda: None)
    budget.check_generation(sphere, population=64, params=6, agents=1, noise_size=10**15, processes=64)


def warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == "qe" and r.levelno == logging.WARNING]


def test_a_generation_is_announced_only_above_warn_steps_per_worker(caplog):
    task = point()
    assert task.episode_steps == 20 and task.steps_per_s is None
    at = int(WARN_STEPS // 20)  # exactly WARN_STEPS on one worker
    with caplog.at_level(logging.WARNING, logger="qe"):
        budget.announce_size(task, jobs=at, workers=1)
        budget.announce_size(task, jobs=2 * at, workers=2)
        assert warnings(caplog) == []
        budget.announce_size(task, jobs=at + 1, workers=1)
        budget.announce_size(task, jobs=2 * at + 2, workers=2)
    per_worker = "episodes of 20 steps, 1,000,000,020 env steps per worker on"
    assert warnings(caplog) == [
        f"a generation is up to 50,000,001 {per_worker} 1 worker",
        f"a generation is up to 100,000,002 {per_worker} 2 workers",
    ]


def test_at_the_measured_speed_a_generation_is_announced_only_above_warn_seconds(caplog):
    task = point("auto", auto_sizes=(1, 2), calibration_steps=40, calibration_rounds=1)
    rate = task.steps_per_s  # what this core measured at start-up
    assert rate > 0 and rate * WARN_SECONDS < WARN_STEPS  # an hour's steps: fewer than WARN_STEPS
    hour = WARN_SECONDS * rate / 20  # episodes of 20 steps in an hour
    with caplog.at_level(logging.WARNING, logger="qe"):
        budget.announce_size(task, jobs=math.floor(hour) - 1, workers=1)
        budget.announce_size(task, jobs=math.ceil(2 * hour) + 2, workers=3)  # 40 min a worker
        assert warnings(caplog) == []
        jobs = math.ceil(hour) + 1
        budget.announce_size(task, jobs=jobs, workers=1)
    minutes = jobs * 20 / rate / 60
    assert warnings(caplog) == [
        f"a generation is up to {jobs:,} episodes of 20 steps, {jobs * 20:,} env steps per worker on 1 "
        f"worker; at the {rate:,.0f} env steps/s measured at start-up, about {minutes:,.0f} min"
    ]


def test_a_task_without_env_steps_is_never_announced(caplog, sphere):
    assert sphere.episode_steps is None
    with caplog.at_level(logging.WARNING, logger="qe"):
        budget.announce_size(sphere, jobs=10**15, workers=1)
    assert warnings(caplog) == []


def test_the_processes_here_are_torchrun_s_local_world_or_the_workers(monkeypatch):
    monkeypatch.delenv("LOCAL_WORLD_SIZE", raising=False)
    assert budget.processes_here(3) == 3
    monkeypatch.setenv("LOCAL_WORLD_SIZE", "8")
    assert budget.processes_here(3) == 8
    assert budget.processes_here(1) == 8
