"""One generation's evaluations on this process (``qe.run.evaluator``), with real tasks and requests.

Tested without a run (``tests/run/test_evaluator.py`` goes through ``train``): the offspring's episodes
are P rows in offspring order, equal to the function of ``Offspring.params``, whatever the chunk; the
centre's ``center_episodes`` episodes run beside them and are rows of the centre's outcome; a request
that holds its centre's episodes gets none; balance is 1 alone; episodes are seeded from (seed,
generation) on their streams, so ``measure`` is deterministic and the centre's episodes of a generation
are what ``measure`` gives for it; ``check_parts``'s refusals; an episode's error names the offspring or
centre episode and the generation; a stall is an error naming ``worker_timeout_s``; a stop signal
passes through.
"""

import functools
import os
import signal
import threading
import time

import pytest
import torch

from qe import stopping
from qe.algorithm.es import Measurement, Request, Sampling
from qe.algorithm.noise import NoiseTable
from qe.envs import PointEnv
from qe.envs.functions import sphere
from qe.evaluation.records import EMPTY, Evaluation, Jobs, assemble
from qe.evaluation.tasks import FunctionTask
from qe.evaluation.work import LocalWork
from qe.run.evaluator import Evaluated, EvaluationError, Evaluator, check_parts
from qe.seeding import CENTER_STREAM, episode_seeds
from tests.builders import env_task, point_robot

HERE = "tests.run.test_evaluator_units"
P, C, GENERATION = 8, 3, 2


def boom(params):
    """Sphere, but raises for a row whose first coordinate is below 0.9 (some offspring of a centre of ones;
    the start-up probe is zeros)."""
    if ((params[:, 0] < 0.9) & (params[:, 0] != 0)).any():
        raise ZeroDivisionError("boom")
    return sphere(params)


def boom_at_centre(params):
    """Sphere, but raises for a row of ones (the centre itself; the start-up probe is zeros)."""
    if (params == 1.0).all(dim=1).any():
        raise ZeroDivisionError("the centre")
    return sphere(params)


def hangs(params):
    """Answers the start-up probe (zeros), then hangs."""
    if params.abs().sum() > 0:
        time.sleep(10)
    return sphere(params)


def signals_stop(params):
    """Sphere, sending SIGTERM to this process once given offspring (used inside ``stop_on_signals``)."""
    if params.abs().sum() > 0:
        os.kill(os.getpid(), signal.SIGTERM)
    return sphere(params)


def sampling(**settings) -> Sampling:
    return Sampling(
        **{
            "population": P,
            "sigma": 0.1,
            "center_episodes": C,
            "seed": 7,
            "noise": NoiseTable(1000),
            **settings,
        }
    )


CENTRE = torch.linspace(-1.0, 1.0, 6)


@pytest.mark.parametrize("chunk", [3, 4096])
def test_the_offspring_s_episodes_are_p_rows_in_order_equal_to_the_function_of_their_params(chunk):
    offspring = sampling().sample(CENTRE, GENERATION)
    done = Evaluator(FunctionTask("qe.envs.functions:sphere", dim=6, chunk=chunk)).generation(
        Request(offspring, center_episodes=C)
    )
    assert isinstance(done, Evaluated) and done.balance == 1.0
    ev, direct = done.offspring, sphere(offspring.params())
    assert torch.equal(ev.indices, torch.arange(P))
    assert ev.fitness.dtype == torch.float64 and torch.equal(ev.fitness, direct["fitness"].double())
    assert torch.equal(ev.bc, direct["bc"].double())
    assert torch.equal(ev.extras["invalid"], torch.zeros(P, dtype=torch.bool))
    assert len(set(ev.fitness.tolist())) == P  # P different offspring, not the centre P times


def test_the_centre_s_episodes_are_center_episodes_rows_of_the_centre_s_outcome():
    done = Evaluator(FunctionTask("qe.envs.functions:sphere", dim=6)).generation(
        Request(sampling().sample(CENTRE, GENERATION), center_episodes=C)
    )
    own = sphere(CENTRE[None])
    assert torch.equal(done.center.indices, torch.arange(C))
    assert torch.equal(done.center.fitness, own["fitness"].double().expand(C))
    assert torch.equal(done.center.bc, own["bc"].double().expand(C, -1))
    assert done.center.fitness[0] == -((CENTRE - 1) ** 2).sum()


def test_a_request_that_holds_its_centre_s_episodes_gets_none_and_its_offspring_alone():
    task = FunctionTask("qe.envs.functions:sphere", dim=6)
    s = sampling()
    evaluator = Evaluator(task)
    measured = evaluator.measure(s.measurement(CENTRE, GENERATION, "a0"))
    offspring = s.sample(CENTRE, GENERATION)
    done = evaluator.generation(Request(offspring, center=measured))
    assert done.center is None and done.balance == 1.0
    assert torch.equal(done.offspring.indices, torch.arange(P))
    assert torch.equal(done.offspring.fitness, sphere(offspring.params())["fitness"].double())


def test_measure_runs_the_centre_s_episodes_alone_the_same_each_time():
    evaluator = Evaluator(FunctionTask("qe.envs.functions:sphere", dim=6))
    m = Measurement(CENTRE.clone(), seed=7, generation=GENERATION, episodes=4, tag="a1")
    first, again = evaluator.measure(m), evaluator.measure(m)
    assert torch.equal(first.indices, torch.arange(4))
    assert torch.equal(first.fitness, sphere(CENTRE[None])["fitness"].double().expand(4))
    assert torch.equal(first.fitness, again.fitness) and torch.equal(first.bc, again.bc)


@pytest.fixture(scope="module")
def directional_point():
    """A point robot whose direction its episode's seed draws: an outcome that depends on the seed."""
    make = functools.partial(PointEnv, **point_robot(max_steps=20, directional=True))
    return env_task(make, {"hidden": [8]}, 20, 4, obs_record_prob=0.0)


def test_episodes_are_seeded_from_seed_and_generation_on_their_streams(directional_point):
    task = directional_point
    s = sampling(sigma=0.5)
    centre = task.init_params(torch.Generator().manual_seed(0)) * 3
    evaluator = Evaluator(task)
    offspring = s.sample(centre, GENERATION)
    done = evaluator.generation(Request(offspring, center_episodes=C))
    seeds = episode_seeds(s.seed, GENERATION, torch.arange(P))
    jobs = Jobs(P, offspring.params, seeds, torch.zeros(P, dtype=torch.bool))
    alone = assemble([task.evaluate(jobs, LocalWork(P))], P)
    assert torch.equal(done.offspring.fitness, alone.fitness) and torch.equal(done.offspring.bc, alone.bc)
    measured = evaluator.measure(s.measurement(centre, GENERATION, "a0"))  # the same generation's seeds
    assert torch.equal(done.center.fitness, measured.fitness) and torch.equal(done.center.bc, measured.bc)
    assert done.center.steps == measured.steps == C * 20
    assert len(set(measured.fitness.tolist())) == C  # each episode its own seed (and direction)
    later = evaluator.measure(s.measurement(centre, GENERATION + 1, "a0"))
    assert not torch.equal(measured.fitness, later.fitness)
    center_seeds = episode_seeds(s.seed, GENERATION, torch.arange(C), stream=CENTER_STREAM)
    row = centre.expand(C, -1).clone()
    by_hand = task.evaluate(
        Jobs(C, lambda idx: row[idx], center_seeds, torch.zeros(C, dtype=torch.bool)), LocalWork(C)
    )
    assert torch.equal(assemble([by_hand], C).fitness, measured.fitness)


def rows(n: int, width: int, dtype: torch.dtype = torch.float64) -> Evaluation:
    return Evaluation(torch.arange(n), torch.zeros(n, dtype=dtype), torch.zeros(n, width, dtype=dtype))


def test_check_parts_refuses_a_complex_bc_and_bcs_of_the_wrong_width_or_rank_in_one_line():
    keep = "a task's BCs keep one width, on every rank"
    with pytest.raises(EvaluationError) as refusal:
        check_parts(
            [rows(2, 2), Evaluation(torch.arange(2), torch.zeros(2), torch.ones(2, 2) * 1j)], 2, 3, True
        )
    assert str(refusal.value) == (
        "rank 1 returned a complex bc at generation 3 (complex64, e.g. 1j): fitness and BC must be real "
        "numbers"
    )
    with pytest.raises(EvaluationError) as refusal:
        check_parts([rows(4, 2), rows(1, 3)], bc_dim=2, generation=0, ranked=True)
    assert str(refusal.value) == (
        "rank 1 returned BCs of shape (1, 3) at generation 0, but the task was built with BCs of 2 "
        f"dimensions: {keep}"
    )
    flat = Evaluation(torch.arange(3), torch.zeros(3), torch.zeros(3))
    with pytest.raises(EvaluationError) as refusal:
        check_parts([flat], bc_dim=2, generation=1, ranked=False)
    assert str(refusal.value) == (
        "the task returned BCs of shape (3,) at generation 1, but it was built with BCs of 2 dimensions: "
        f"{keep}"
    )
    with pytest.raises(
        EvaluationError, match=r"^the task returned BCs of shape \(3, 5\) at generation 1, but it was"
    ):
        check_parts([rows(3, 5)], bc_dim=2, generation=1, ranked=False)
    check_parts([EMPTY, EMPTY], bc_dim=7, generation=1, ranked=True)  # nothing returned: nothing to refuse
    check_parts([rows(3, 7)], bc_dim=7, generation=1, ranked=False)


def test_an_offspring_s_error_names_the_function_the_offspring_and_the_generation():
    task = FunctionTask(f"{HERE}:boom", dim=6, chunk=1)
    offspring = sampling().sample(torch.ones(6), GENERATION)
    first = int(torch.nonzero(offspring.params()[:, 0] < 0.9)[0])
    assert first > 0  # the error names the offspring that raised, not the first
    with pytest.raises(EvaluationError) as err:
        Evaluator(task).generation(Request(offspring, center_episodes=C))
    assert str(err.value) == (
        f"function {HERE}:boom raised ZeroDivisionError: boom at generation {GENERATION}, offspring {first} "
        "(episode seed None)"
    )


def test_a_centre_episode_s_error_is_named_so_in_a_generation_and_in_a_measurement():
    task = FunctionTask(f"{HERE}:boom_at_centre", dim=6, chunk=2)
    s = sampling()
    with pytest.raises(EvaluationError) as err:
        Evaluator(task).generation(Request(s.sample(torch.ones(6), GENERATION), center_episodes=C))
    assert str(err.value) == (
        f"function {HERE}:boom_at_centre raised ZeroDivisionError: the centre at generation {GENERATION}, "
        "centre episode 0 (episode seed None)"
    )
    with pytest.raises(EvaluationError, match=r"at generation 5, centre episode 0 \(episode seed None\)$"):
        Evaluator(task).measure(s.measurement(torch.ones(6), 5, "init"))


def test_a_task_that_stalls_is_an_error_naming_the_timeout_and_the_generation():
    task = FunctionTask(f"{HERE}:hangs", dim=6)
    request = Request(sampling().sample(CENTRE, GENERATION), center_episodes=C)
    with stopping.stop_on_signals():
        start = time.monotonic()
        with pytest.raises(EvaluationError) as err:
            Evaluator(task, timeout_s=0.3).generation(request)
        assert time.monotonic() - start < 3
    assert str(err.value) == (
        f"rank 0 made no progress for worker_timeout_s=0.3 s at generation {GENERATION}: its task hangs "
        "(no env step taken, no function call returned)"
    )


def test_a_stop_signal_during_the_episodes_passes_through_as_stop_requested():
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("off the main thread nothing would catch the signal")  # it would end the test process
    with stopping.stop_on_signals():
        task = FunctionTask(f"{HERE}:signals_stop", dim=6, chunk=2)
        with pytest.raises(stopping.StopRequested) as stop:  # not an EvaluationError: the run stops
            Evaluator(task, timeout_s=60.0).generation(
                Request(sampling().sample(CENTRE, GENERATION), center_episodes=C)
            )
        assert stop.value.signum == signal.SIGTERM
