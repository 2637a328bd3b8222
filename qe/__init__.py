"""QE-ES: Evolution Strategies that select for evolvability (ES, E-ES, QE-ES).

The package is layered; a layer imports only those before it (and torch, numpy and the libraries):

- ``qe.parts``, ``qe.seeding``, ``qe.stopping``, ``qe.checks``: the protocol every part of a run follows,
  seeds as pure functions, stop signals and stalls, the constructors' value checks;
- ``qe.evaluation``: what a task is and how it runs episodes (records, tasks, policies, rollouts);
- ``qe.algorithm``: the math of one generation (strategies, noise, selection, rankers; with
  ``objectives/``);
- ``qe.run``: a run from its config (the trainer's loop, processes, outputs, loggers, the CLI);
- ``qe.analysis``: finished runs read back (the report, its figures, rendering), never running their code;
- ``qe.bench``: benchmarks of all of it.
"""

from importlib import import_module

__version__ = "0.2.0"  # the package's version (pyproject.toml reads it here); CHANGELOG.md says what changed

# The public API, imported when first used (``import qe`` stays light: a CLI's start-up imports only what
# it runs).
_EXPORTS = {
    "Part": "qe.parts", "Generation": "qe.parts", "Run": "qe.parts", "RunEnd": "qe.parts",
    "Strategy": "qe.algorithm.strategy", "OpenES": "qe.algorithm.open_es",
    "MetaPopulation": "qe.algorithm.meta",
    "Offspring": "qe.algorithm.es", "NoiseTable": "qe.algorithm.noise", "Selection": "qe.algorithm.selection",
    "centered_ranks": "qe.shaping", "Ranker": "qe.algorithm.rankers",
    "ScalarRanker": "qe.algorithm.rankers", "NSGA2Ranker": "qe.algorithm.rankers",
    "WeightedRanker": "qe.algorithm.rankers", "AdaptiveWeightedRanker": "qe.algorithm.rankers",
    "Task": "qe.evaluation.tasks", "EnvTask": "qe.evaluation.tasks", "FunctionTask": "qe.evaluation.tasks",
    "Jobs": "qe.evaluation.records", "Evaluation": "qe.evaluation.records",
    "MLPPolicy": "qe.evaluation.policy",
    "Trainer": "qe.run.trainer", "train": "qe.run.launch", "RunOutputs": "qe.run.outputs",
    "Logger": "qe.run.loggers", "LocalLogger": "qe.run.loggers", "WandbLogger": "qe.run.loggers",
}  # fmt: skip
__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'qe' has no attribute {name!r}")
