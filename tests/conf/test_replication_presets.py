"""The replication's presets (``docs/studies/replication.md``): each grid is the pre-registered one, and
each job composes with the robot, population, budget and trap the page states."""

import itertools

import pytest
from hydra import compose, initialize_config_module

from qe.run.build import settings
from qe.run.config import check_group_choices
from tests.conf.test_presets import sweep_jobs

PAPER_TRAP = (0.0857143, 0.0857143, 0.0714286)  # width, depth, opening (fractions of the reach)
SOFT = "soft_reversing_unicycle"
#: preset: (methods, robots, widths, seeds, population)
GRIDS = {
    "replication_main": (
        {"es", "quality_evolvability", "evolvability", "novelty"},
        {SOFT},
        {PAPER_TRAP[0]},
        range(1000, 1030),
        1000,
    ),
    "replication_paper_population": (
        {"es", "quality_evolvability"},
        {SOFT},
        {PAPER_TRAP[0]},
        range(1000, 1010),
        10_000,
    ),
    "replication_variants": (
        {"es", "quality_evolvability"},
        {"clamped_unicycle", "unicycle", "reversing_unicycle", "velocity"},
        {PAPER_TRAP[0]},
        range(1000, 1010),
        1000,
    ),
    "replication_trap": ({"quality_evolvability"}, {SOFT}, {0.2, 0.4, 0.7}, range(1000, 1020), 1000),
}


def composed(preset: str, job: dict) -> object:
    overrides = [f"{key}={value}" for key, value in job.items()]
    check_group_choices(overrides)
    with initialize_config_module("qe.conf", version_base="1.3"):
        cfg = compose("config", overrides=[f"+experiment={preset}", *overrides])
    settings(cfg)
    return cfg


@pytest.mark.parametrize("preset", sorted(GRIDS))
def test_each_replication_preset_sweeps_its_pre_registered_grid(preset):
    methods, robots, widths, seeds, population = GRIDS[preset]
    jobs = [dict(arg.split("=", 1) for arg in job) for job in sweep_jobs(preset)]
    grid = set()
    for job in jobs:
        cfg = composed(preset, job) if job["seed"] == str(seeds[0]) else None
        robot = job.get("env.task.make_env.dynamics", SOFT)
        width = float(job.get("env.task.make_env.trap.width", PAPER_TRAP[0]))
        grid.add((job["objective"], robot, width, int(job["seed"])))
        if cfg is None:
            continue  # the seed changes nothing else: one job per (method, robot, width) is composed
        make_env = cfg.env.task.make_env
        assert (cfg.objective.name, make_env.dynamics, make_env.trap.width) == (
            job["objective"],
            robot,
            width,
        )
        assert (make_env.trap.depth, make_env.trap.opening) == PAPER_TRAP[1:]
        assert (cfg.env.name, cfg.population, cfg.generations, cfg.sigma) == (
            "deceptive_point",
            population,
            200,
            0.02,
        )
        assert (
            cfg.env.task.max_steps == 350
            and cfg.logger._target_.endswith("LocalLogger")
            and cfg.progress is False
        )
    assert len(jobs) == len(grid) == len(methods) * len(robots) * len(widths) * len(seeds)
    assert grid == set(itertools.product(methods, robots, widths, seeds))


def test_the_trap_presets_other_arms_are_overrides_of_it():
    depth = {"objective": "quality_evolvability", "env.task.make_env.trap.width": "0.2",
             "env.task.make_env.trap.depth": "0.1714286", "seed": "1000"}  # fmt: skip
    cfg = composed("replication_trap", depth)
    trap = cfg.env.task.make_env.trap
    assert (trap.width, trap.depth, trap.opening) == (0.2, 0.1714286, PAPER_TRAP[2])
    assert cfg.env.task.make_env.dynamics == SOFT
