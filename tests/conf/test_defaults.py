"""One source of truth for every default: the signature. Each YAML node that builds a class or calls a
function names only arguments its target takes, and a value it restates is the signature's own, unless
the config chooses otherwise for a reason written beside it (``CHOICES``)."""

import importlib
import inspect
from pathlib import Path

import pytest
import yaml

CONF = Path(__file__).resolve().parents[2] / "conf"
EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples" / "conf"

#: (file, key) → why the config chooses another value than the signature's default.
CHOICES = {
    ("point.yaml", "task.batch_size"): "P = 1,000 and the centre episodes in one wave on 2 workers",
    ("mujoco.yaml", "task.batch_size"): "the robots' K is timed on the machine at start-up (auto)",
    ("walker.yaml", "task.batch_size"): "the robots' K is timed on the machine at start-up (auto)",
    ("gym.yaml", "task.batch_size"): "any gymnasium env's K is timed on the machine at start-up (auto)",
    ("warp.yaml", "task.batch_size"): "the CPU device's worlds (the configs' device): few, for checks",
    ("raw.yaml", "mode"): "the raw-weights ranker, E-ES (entropy)'s, is this file's choice",
}


def target_nodes(node, where=""):
    """Every mapping with a literal ``_target_`` in a YAML document, with its dotted location."""
    if isinstance(node, dict):
        if isinstance(node.get("_target_"), str) and "${" not in node["_target_"]:
            yield where, node
        for key, value in node.items():
            yield from target_nodes(value, f"{where}.{key}" if where else str(key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from target_nodes(value, f"{where}[{i}]")


def resolve(target: str):
    module, _, name = target.rpartition(".")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):  # a nested attribute (module.Class.method)
        outer, _, attr = module.rpartition(".")
        return getattr(getattr(importlib.import_module(outer), attr), name)


def nodes():
    for root in (CONF, EXAMPLES):
        for path in sorted(root.rglob("*.yaml")):
            for doc in yaml.safe_load_all(path.read_text()):
                for where, node in target_nodes(doc or {}):
                    yield pytest.param(
                        path, where, node, id=f"{path.relative_to(root.parent)}:{where or '.'}"
                    )


def normal(value):
    return tuple(normal(v) for v in value) if isinstance(value, list | tuple) else value


@pytest.mark.parametrize("path, where, node", list(nodes()))
def test_each_key_is_an_argument_and_restates_its_default_unchanged(path, where, node):
    target = resolve(node["_target_"])
    params = inspect.signature(target).parameters
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    for key, value in node.items():
        if key.startswith("_"):
            continue
        assert key in params or takes_any, (
            f"{path.name}: {where}.{key} is not an argument of {node['_target_']}"
        )
        if key not in params or params[key].default is inspect.Parameter.empty:
            continue
        if "${" in str(value) or isinstance(value, dict):
            continue  # an interpolation or a nested node: what the run's config chooses
        if (path.name, f"{where}.{key}".lstrip(".")) in CHOICES:
            continue
        assert normal(value) == normal(params[key].default), (
            f"{path.relative_to(CONF.parent)}: {where}.{key}={value!r} restates {node['_target_']}'s default "
            f"{params[key].default!r} with another value: change the default, or name the choice in CHOICES"
        )


def test_the_paper_defaults_are_in_the_signatures():
    """The constructors build the paper's method with no argument (defaults count here, not the YAML)."""
    from qe.algorithm.es import Sampling
    from qe.algorithm.noise import NoiseTable
    from qe.algorithm.rankers import AdaptiveWeightedRanker, NSGA2Ranker, ScalarRanker
    from qe.objectives import EntropyEvolvability, Novelty, VarianceEvolvability

    assert (NSGA2Ranker().normalization, NSGA2Ranker().crowding) == ("population", True)  # the QE-ES code's
    assert ScalarRanker().mode == "centered_ranks"
    novelty = Novelty()
    assert (novelty.k, novelty.archive_add, novelty.distance) == (10, "center", "plain")
    assert VarianceEvolvability().centered_bc_ranks is False and EntropyEvolvability().bandwidth == 1.0
    ranker = AdaptiveWeightedRanker()
    assert (ranker.delta, ranker.patience) == (0.05, 10)
    s = Sampling(noise=NoiseTable(1000))
    assert (s.population, s.sigma, s.mirrored) == (10_000, 0.02, True)
