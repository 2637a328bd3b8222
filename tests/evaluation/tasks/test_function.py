"""Function tasks: θ0 ~ N(0, init_std²), init_std = 0 (θ0 = 0) included, in real runs; a function's
BC width and real outputs."""

import math

import pytest
import torch

from qe.evaluation.tasks import FunctionTask
from qe.run.config import ConfigError
from qe.run.launch import train
from tests.conftest import FAST


def test_init_std_zero_starts_at_the_origin_and_trains(compose_cfg, tmp_path):
    cfg = compose_cfg(*FAST, "objective=es", "env=function", "env.dim=4", "env.init_std=0")
    trainer = train(cfg, str(tmp_path))
    assert torch.equal(trainer.task.init_params(torch.Generator().manual_seed(5)), torch.zeros(4))
    rows = trainer.outputs.read_metrics()
    assert [r["generation"] for r in rows] == [0, 1, 2]
    assert all(math.isfinite(v) for r in rows for v in r.values() if isinstance(v, float))
    assert rows[0]["center_fitness"] == -4.0  # the sphere −‖θ − 1‖² at θ0 = 0
    center = trainer.strategy.center
    assert torch.isfinite(center).all() and float(((center - 1) ** 2).sum()) < 4.0  # it moved towards 1


@pytest.mark.parametrize("bad", ["-0.5", "nan", "inf"])
def test_a_negative_or_non_finite_init_std_is_refused(compose_cfg, tmp_path, bad):
    cfg = compose_cfg(*FAST, "env=function", "env.dim=4", f"env.init_std={bad}")
    with pytest.raises(
        ConfigError, match=r"^env.init_std=.* is not allowed; it must be a finite number >= 0$"
    ):
        train(cfg, str(tmp_path / "run"))
    assert not (tmp_path / "run").exists()


def test_the_task_takes_zero_in_plain_python():
    task = FunctionTask("qe.envs.functions:sphere", dim=3, init_std=0.0)
    assert torch.equal(task.init_params(torch.Generator().manual_seed(0)), torch.zeros(3))


def test_the_task_keeps_its_bc_width_and_refuses_a_complex_fitness_whose_cast_would_drop_a_part():
    assert FunctionTask("qe.envs.functions:sphere", dim=3, init_std=1.0).bc_dim == 2  # from the probe
    with pytest.raises(ValueError) as refusal:
        FunctionTask("tests.faulty_functions:complex_fitness", dim=4, init_std=1.0)
    assert str(refusal.value) == (
        "function tests.faulty_functions:complex_fitness returned a complex fitness (complex64, e.g. 0j): "
        "fitness and bc must be real numbers"
    )
