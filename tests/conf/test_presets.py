"""The experiment presets: each grid expanded by Hydra's own sweeper, and its jobs composed and checked."""

import itertools

import pytest
from hydra import compose, initialize_config_module
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser

from qe.run.build import settings
from qe.run.config import check_group_choices, group_options

METHODS = {"es", "evolvability", "quality_evolvability"}
ANT = {"ant", "directional_ant", "deceptive_ant"}
HUMANOID = {"humanoid", "directional_humanoid", "deceptive_humanoid"}
POINT = {"point", "directional_point", "deceptive_point"}
#: preset: (envs, seeds, population, generations per env, episode steps)
PRESETS = {
    "paper_ant": (ANT, 10, 10_000, 200, 1000),
    "paper_humanoid": (HUMANOID, 10, 10_000, 800, 1000),
    "study_point": (POINT, 10, 1000, 200, 350),
    "study_ant": (ANT, 5, 100, 40, 200),
}


def sweep_jobs(preset: str) -> list[list[str]]:
    """The job overrides ``python train.py -m +experiment=<preset>`` launches."""
    with initialize_config_module("qe.conf", version_base="1.3"):
        cfg = compose("config", overrides=[f"+experiment={preset}"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    parsed = OverridesParser.create().parse_overrides([f"{k}={v}" for k, v in params.items()])
    return [job for batch in BasicSweeper.split_arguments(parsed, None) for job in batch]


#: grids of another shape, tested on their own below
SWEEPS = {
    "trap_sweep",
    "novelty_point",
    "novelty_ant",
    "fall_back",
    "directional",
    "saturation",
    "map_elites_point",
    # the replication's, tested in tests/conf/test_replication_presets.py
    "replication_main",
    "replication_paper_population",
    "replication_variants",
    "replication_trap",
}


def test_every_preset_is_tested():
    assert set(group_options("experiment")) == set(PRESETS) | SWEEPS


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_preset_grid_and_budget(preset):
    envs, seeds, population, generations, steps = PRESETS[preset]
    jobs = [dict(arg.split("=", 1) for arg in job) for job in sweep_jobs(preset)]
    grid = {(job["objective"], job["env"], int(job["seed"])) for job in jobs}
    assert len(jobs) == len(grid) == len(METHODS) * len(envs) * seeds
    assert grid == set(itertools.product(METHODS, envs, range(seeds)))
    with initialize_config_module("qe.conf", version_base="1.3"):
        for job in jobs:
            if job["seed"] != "0":
                continue  # the seed changes nothing else; one job per (method, env) is composed
            overrides = [f"{key}={value}" for key, value in job.items()]
            check_group_choices(overrides)
            cfg = compose("config", overrides=[f"+experiment={preset}", *overrides])
            settings(cfg)
            assert (cfg.objective.name, cfg.env.name) == (job["objective"], job["env"])
            assert (cfg.population, cfg.generations) == (population, generations)
            assert cfg.sigma == 0.02 and cfg.mirrored
            assert (cfg.optimizer.lr, cfg.optimizer.weight_decay) == (0.01, 0.005)
            assert cfg.env.task.max_steps == steps


def test_the_fall_back_preset_keeps_every_generation_of_es_and_qe_es_with_the_robots_measures():
    jobs = [dict(arg.split("=", 1) for arg in job) for job in sweep_jobs("fall_back")]
    grid = {(j["objective"], int(j["seed"])) for j in jobs}
    assert len(jobs) == len(grid) == 2 * 10
    assert grid == set(itertools.product({"es", "quality_evolvability"}, range(10)))
    with initialize_config_module("qe.conf", version_base="1.3"):
        cfg = compose("config", overrides=["+experiment=fall_back", "objective=quality_evolvability"])
        settings(cfg)
        assert (cfg.env.name, cfg.population, cfg.generations) == ("deceptive_point", 1000, 200)
        assert cfg.output.population_every == 1
        assert cfg.env.task.make_env.dynamics == "soft_reversing_unicycle"
        assert set(cfg.env.task.extra_keys) == {"escaped", "outside", "distance", "throttle_saturated",
                                                "steer_saturated", "at_rest"}  # fmt: skip


def test_the_saturation_preset_runs_es_and_qe_es_on_the_deceptive_walkers_with_their_diagnostics():
    jobs = [dict(arg.split("=", 1) for arg in job) for job in sweep_jobs("saturation")]
    assert {(j["objective"], j["env"], int(j["seed"])) for j in jobs} == set(
        itertools.product({"es", "quality_evolvability"}, {"deceptive_ant", "deceptive_humanoid"}, range(3))
    )
    with initialize_config_module("qe.conf", version_base="1.3"):
        cfg = compose("config", overrides=["+experiment=saturation", "env=deceptive_humanoid"])
        settings(cfg)
        assert (cfg.population, cfg.generations, cfg.env.task.max_steps) == (100, 40, 200)
        assert cfg.env.task.make_env.diagnostics is True
        assert (
            set(cfg.env.task.extra_keys)
            == {"escaped", "all_saturated", "saturated"}
            <= set(cfg.env.info_keys)
        )


def test_the_directional_preset_runs_es_and_qe_es_on_the_configs_robot():
    jobs = [dict(arg.split("=", 1) for arg in job) for job in sweep_jobs("directional")]
    assert {(j["objective"], int(j["seed"])) for j in jobs} == set(
        itertools.product({"es", "quality_evolvability"}, range(10))
    )
    with initialize_config_module("qe.conf", version_base="1.3"):
        cfg = compose("config", overrides=["+experiment=directional", "objective=quality_evolvability"])
        settings(cfg)
        assert (cfg.env.name, cfg.population, cfg.generations) == ("directional_point", 1000, 200)
        make_env = cfg.env.task.make_env
        assert make_env.directional and make_env.dynamics == "soft_reversing_unicycle"


def test_trap_sweep_grid_spans_the_paper_trap_to_the_wide_one():
    jobs = [dict(arg.split("=", 1) for arg in job) for job in sweep_jobs("trap_sweep")]
    methods = {"es", "quality_evolvability", "evolvability", "quality_entropy_evolvability"}
    widths = {"0.0857143", "0.2", "0.4", "0.7"}
    grid = {(j["objective"], j["env.task.make_env.trap.width"], int(j["seed"])) for j in jobs}
    assert len(jobs) == len(grid) == 4 * 4 * 10
    assert grid == set(itertools.product(methods, widths, range(10)))
    with initialize_config_module("qe.conf", version_base="1.3"):
        for width in sorted(widths):
            overrides = ["objective=quality_evolvability", f"env.task.make_env.trap.width={width}", "seed=0"]
            cfg = compose("config", overrides=["+experiment=trap_sweep", *overrides])
            settings(cfg)
            assert cfg.env.name == "deceptive_point" and cfg.env.task.make_env.trap.width == float(width)
            assert (cfg.population, cfg.generations, cfg.sigma) == (1000, 200, 0.02)
            assert cfg.env.task.max_steps == 350


NOVELTY_METHODS = {"es", "quality_evolvability", "novelty", "novelty_fitness", "novelty_fitness_adaptive"}
#: novelty preset: (env, seeds, population, generations, episode steps, slots, population_every)
NOVELTY_PRESETS = {
    "novelty_point": ("deceptive_point", 10, 1000, 200, 350, 1005, 10),
    "novelty_ant": ("deceptive_ant", 3, 100, 30, 400, "auto", 1),
}


@pytest.mark.parametrize("preset", sorted(NOVELTY_PRESETS))
def test_novelty_presets_compare_conti_et_als_methods_with_es_and_qe_es(preset):
    env, seeds, population, generations, steps, slots, every = NOVELTY_PRESETS[preset]
    jobs = [dict(arg.split("=", 1) for arg in job) for job in sweep_jobs(preset)]
    grid = {(j["objective"], int(j["seed"])) for j in jobs}
    assert len(jobs) == len(grid) == 5 * seeds
    assert grid == set(itertools.product(NOVELTY_METHODS, range(seeds)))
    with initialize_config_module("qe.conf", version_base="1.3"):
        for method in sorted(NOVELTY_METHODS):
            cfg = compose("config", overrides=[f"+experiment={preset}", f"objective={method}", "seed=0"])
            settings(cfg)
            assert (cfg.env.name, cfg.env.task.max_steps, cfg.env.task.batch_size) == (env, steps, slots)
            assert (cfg.population, cfg.generations, cfg.sigma) == (population, generations, 0.02)
            assert cfg.output.population_every == every
            assert cfg.strategy.get("agents", 1) == (5 if method.startswith("novelty") else 1)  # Conti's M


@pytest.mark.parametrize("preset", ["study_point", "trap_sweep", "novelty_point"])
def test_the_earlier_point_studies_keep_the_robot_they_were_measured_on(preset):
    with initialize_config_module("qe.conf", version_base="1.3"):
        assert compose("config").env.task.make_env.dynamics == "soft_reversing_unicycle"
        cfg = compose("config", overrides=[f"+experiment={preset}"])
        assert cfg.env.task.make_env.dynamics == "clamped_unicycle"


ARCHIVE_METHODS = {"es", "quality_evolvability", "novelty", "me_es_explore", "me_es_exploit",
                   "me_es_explore_exploit", "me_qe_es"}  # fmt: skip


def test_the_map_elites_preset_sets_the_archive_methods_beside_es_qe_es_and_ns_es_at_two_traps():
    jobs = [dict(arg.split("=", 1) for arg in job) for job in sweep_jobs("map_elites_point")]
    widths = {"0.0857143", "0.7"}  # the paper's trap and the trap sweep's widest
    grid = {(job["objective"], job["env.task.make_env.trap.width"], int(job["seed"])) for job in jobs}
    assert len(jobs) == len(grid) == 7 * 2 * 10
    assert grid == set(itertools.product(ARCHIVE_METHODS, widths, range(10)))
    with initialize_config_module("qe.conf", version_base="1.3"):
        cfg = compose("config", overrides=["+experiment=map_elites_point", "objective=me_es_explore_exploit"])
    settings(cfg)
    assert (cfg.population, cfg.generations, cfg.center_episodes) == (1000, 200, 30)
    assert cfg.env.name == "deceptive_point" and cfg.env.task.make_env.dynamics == "soft_reversing_unicycle"
    assert cfg.env.task.batch_size == 1000 + 30  # a generation's episodes in one wave
    assert cfg.strategy.steps_per_parent == 10 and list(cfg.strategy.phases) == ["exploit", "explore"]
