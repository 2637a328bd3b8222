import pytest

from qe.algorithm.rankers import AdaptiveWeightedRanker, NSGA2Ranker, Ranker, ScalarRanker, WeightedRanker
from qe.evaluation.tasks import Task
from qe.objectives import Objective
from qe.run.build import build
from qe.run.config import group_options
from tests.conftest import ENVS, FAST, ME_METHODS, NOVELTY_METHODS, OTHER_METHODS, run_cli

#: objective config → (ranker class, objective names in order)
METHODS = {
    "es": (ScalarRanker, ["fitness"]),
    "evolvability": (ScalarRanker, ["evolvability"]),
    "entropy_evolvability": (ScalarRanker, ["entropy_evolvability"]),
    "quality_evolvability": (NSGA2Ranker, ["fitness", "evolvability"]),
    "quality_entropy_evolvability": (NSGA2Ranker, ["fitness", "entropy_evolvability"]),
    "novelty": (ScalarRanker, ["novelty"]),
    "novelty_fitness": (WeightedRanker, ["fitness", "novelty"]),
    "novelty_fitness_adaptive": (AdaptiveWeightedRanker, ["fitness", "novelty"]),
    "quality_novelty": (NSGA2Ranker, ["fitness", "novelty"]),
    "quality_evolvability_novelty": (NSGA2Ranker, ["fitness", "evolvability", "novelty"]),
    "me_es_explore": (ScalarRanker, ["novelty"]),
    "me_es_exploit": (ScalarRanker, ["fitness", "novelty"]),
    "me_es_explore_exploit": (ScalarRanker, ["fitness", "novelty"]),
    "me_qe_es": (NSGA2Ranker, ["fitness", "evolvability", "novelty"]),
    "me_qe_es_explore_exploit": (NSGA2Ranker, ["fitness", "evolvability", "novelty"]),
}


def test_every_objective_config_is_listed():
    assert set(group_options("objective")) == set(METHODS) == {*OTHER_METHODS, *NOVELTY_METHODS, *ME_METHODS}


# every objective on one env and every env with one objective: each part is built at least once
PAIRS = sorted({(o, "deceptive_point") for o in METHODS} | {("quality_evolvability", e) for e in ENVS})


@pytest.mark.parametrize("objective, env", PAIRS)
def test_every_objective_and_env_composes_and_instantiates(compose_cfg, objective, env):
    cfg = compose_cfg(f"objective={objective}", f"env={env}", *FAST)
    parts = build(cfg)
    assert isinstance(parts.task, Task) and parts.task.num_params > 0
    assert all(isinstance(o, Objective) for o in parts.selection.objectives.values())
    ranker, names = METHODS[objective]
    assert isinstance(parts.selection.ranker, Ranker) and type(parts.selection.ranker) is ranker
    assert list(parts.selection.objectives) == names


def test_paper_scale_is_one_override(compose_cfg):
    cfg = compose_cfg("scale=paper")
    assert (cfg.population, cfg.sigma, cfg.generations) == (10_000, 0.02, cfg.env.paper_generations)
    assert (cfg.optimizer.lr, cfg.optimizer.weight_decay) == (0.01, 0.005)
    assert cfg.mirrored


def test_default_job_is_qe_es_on_deceptive_point(compose_cfg):
    cfg = compose_cfg()
    assert cfg.objective.name == "quality_evolvability" and cfg.env.name == "deceptive_point"


def test_help_lists_groups_and_options():
    out = run_cli("--help", timeout=120)
    assert out.returncode == 0, out.stderr
    for word in ["  objective ", "  env ", "  optimizer ", "  scale ", *OTHER_METHODS, "deceptive_point"]:
        assert word in out.stdout


def test_a_target_that_cannot_be_imported_is_named_with_why(tmp_path, monkeypatch):
    from qe.run.config import why_not_imported

    (tmp_path / "needs_a_missing_dep.py").write_text("import not_installed_anywhere\n")
    (tmp_path / "not_python.py").write_text("def f(:\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert why_not_imported("qe.objectives.Fitness")[1] == ""
    assert why_not_imported("my_spread.Spread") == (
        None,
        "module 'my_spread' is not on sys.path: add the folder that holds my_spread.py (or my_spread/) to "
        "PYTHONPATH",
    )
    assert why_not_imported("needs_a_missing_dep.X")[1] == (
        "importing module 'needs_a_missing_dep' raised ModuleNotFoundError: No module named "
        "'not_installed_anywhere'"
    )
    assert why_not_imported("not_python.X")[1].startswith("importing module 'not_python' raised SyntaxError")
    assert why_not_imported("qe.objectives.Nope")[1] == "module 'qe.objectives' has no 'Nope'"
    assert (
        why_not_imported("qe.objectives.Fitness.nope")[1] == "qe.objectives.Fitness has no attribute 'nope'"
    )
