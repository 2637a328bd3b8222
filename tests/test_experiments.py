"""The experiment presets: each grid expanded by Hydra's own sweeper, and its jobs composed and checked."""

import itertools

import pytest
from hydra import compose, initialize_config_module
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser

from qe.build import check_config, check_group_choices, group_options

METHODS = {"es", "evolvability", "quality_evolvability"}
ANT = {"ant", "directional_ant", "deceptive_ant"}
HUMANOID = {"humanoid", "directional_humanoid", "deceptive_humanoid"}
POINT = {"point", "directional_point", "deceptive_point"}
#: preset: (envs, seeds, population, generations per env, episode steps)
PRESETS = {
    "paper_ant": (ANT, 10, 10_000, 200, 1000),
    "paper_humanoid": (HUMANOID, 10, 10_000, 800, 1000),
    "study_point": (POINT, 5, 1000, 200, 100),
    "study_ant": (ANT, 5, 100, 40, 200),
}


def sweep_jobs(preset: str) -> list[list[str]]:
    """The job overrides ``python train.py -m +experiment=<preset>`` launches."""
    with initialize_config_module("conf", version_base="1.3"):
        cfg = compose("config", overrides=[f"+experiment={preset}"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    parsed = OverridesParser.create().parse_overrides([f"{k}={v}" for k, v in params.items()])
    return [job for batch in BasicSweeper.split_arguments(parsed, None) for job in batch]


def test_every_preset_is_tested():
    assert set(group_options("experiment")) == set(PRESETS)


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_preset_grid_and_budget(preset):
    envs, seeds, population, generations, steps = PRESETS[preset]
    jobs = [dict(arg.split("=", 1) for arg in job) for job in sweep_jobs(preset)]
    grid = {(job["objective"], job["env"], int(job["seed"])) for job in jobs}
    assert len(jobs) == len(grid) == len(METHODS) * len(envs) * seeds
    assert grid == set(itertools.product(METHODS, envs, range(seeds)))
    with initialize_config_module("conf", version_base="1.3"):
        for job in jobs:
            if job["seed"] != "0":
                continue  # the seed changes nothing else; one job per (method, env) is composed
            overrides = [f"{key}={value}" for key, value in job.items()]
            check_group_choices(overrides)
            cfg = compose("config", overrides=[f"+experiment={preset}", *overrides])
            check_config(cfg)
            assert (cfg.objective.name, cfg.env.name) == (job["objective"], job["env"])
            assert (cfg.population, cfg.generations) == (population, generations)
            assert cfg.sigma == 0.02 and cfg.mirrored
            assert (cfg.optimizer.lr, cfg.optimizer.weight_decay) == (0.01, 0.005)
            assert cfg.env.task.max_steps == steps
