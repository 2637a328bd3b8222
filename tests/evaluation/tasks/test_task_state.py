"""Tasks own their state: an env task its observation statistics, which episodes record them, and how a
generation's sums are folded in; a function task keeps none."""

import functools

import pytest
import torch

from qe.envs import PointEnv
from qe.evaluation.records import Jobs, assemble
from qe.evaluation.tasks import FunctionTask
from qe.evaluation.work import LocalWork
from tests.builders import env_task, point_robot
from tests.generations import generation


def point_task(prob=0.5):
    return env_task(
        functools.partial(PointEnv, **point_robot(max_steps=20)), {"hidden": [8]}, 20, 4, obs_record_prob=prob
    )


def test_record_mask_is_a_pure_function_of_seed_and_generation_at_the_configured_rate():
    task = point_task(0.3)
    mask = task.record_mask(0, 5, 10_000)
    assert torch.equal(mask, point_task(0.3).record_mask(0, 5, 10_000))
    assert not torch.equal(mask, task.record_mask(0, 6, 10_000))
    assert abs(float(mask.double().mean()) - 0.3) < 0.02


def test_update_folds_the_recorded_sums_in_and_the_state_round_trips():
    task = point_task()
    params = torch.stack([task.init_params(torch.Generator().manual_seed(i)) * 10 for i in range(6)])
    record = task.record_mask(0, 0, 6)
    jobs = Jobs(6, lambda idx: params[idx], torch.arange(6), record)
    ev = assemble([task.evaluate(jobs, LocalWork(6))], 6)
    total, total_sq, count = ev.obs_totals()
    before = task.obs_norm.state_dict()
    task.update(generation(ev))
    assert float(task.obs_norm.count - before["count"]) == count == 20 * int(record.sum())
    assert torch.allclose(task.obs_norm.sum - before["sum"], total.double())
    other = point_task()
    other.load_state_dict(task.state_dict())
    for mine, theirs in zip(other.obs_norm.frozen(), task.obs_norm.frozen(), strict=True):
        assert torch.equal(mine, theirs)


def test_function_task_keeps_no_state():
    task = FunctionTask("qe.envs.functions:sphere", dim=3, init_std=1.0)
    assert task.state_dict() == {} and not task.record_mask(0, 0, 5).any()
    with pytest.raises(ValueError, match="keeps no state"):
        task.load_state_dict({"obs_norm": {}})
