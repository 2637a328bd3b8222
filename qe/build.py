"""From a composed Hydra config to the parts of a run, checking the config before any work."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from importlib.resources import files
from typing import Any

from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from objectives import Objective

from . import budget
from .es import MirroredES
from .loggers import GuardedLogger, Logger
from .meta import check_agents
from .noise import check_table_size
from .rankers import Ranker
from .selection import Selection
from .tasks import Task


class ConfigError(ValueError):
    """A configuration that cannot run; the message names the bad value and what is allowed."""


@dataclass
class RunParts:
    task: Task
    selection: Selection
    es: MirroredES
    make_optimizer: object
    logger: Logger
    agents: int


GROUPS = ("objective", "env", "optimizer", "scale", "logger", "experiment")
KNOWN = {  # what a `_target_` may name, for the error message
    "objective": [
        "objectives.Fitness",
        "objectives.VarianceEvolvability",
        "objectives.EntropyEvolvability",
        "objectives.Novelty",
    ],
    "ranker": [
        "qe.rankers.ScalarRanker",
        "qe.rankers.NSGA2Ranker",
        "qe.rankers.WeightedRanker",
        "qe.rankers.AdaptiveWeightedRanker",
    ],
    "logger": ["qe.loggers.WandbLogger", "qe.loggers.LocalLogger"],
    "env.task": ["qe.tasks.EnvTask", "qe.tasks.FunctionTask"],
}


def group_options(group: str) -> list[str]:
    """The options of a config group: the YAML files in ``conf/<group>/``."""
    return sorted(p.name[:-5] for p in files("conf").joinpath(group).iterdir() if p.name.endswith(".yaml"))


def check_group_choices(overrides: Iterable[str]) -> None:
    """``objective=foo`` (or a sweep ``objective=a,foo``) naming no option of the group: a one-line error
    listing the options, before Hydra composes anything."""
    for arg in overrides:
        key, sep, value = arg.lstrip("+").partition("=")
        if not sep or key not in GROUPS or "(" in value:
            continue
        options = group_options(key)
        for choice in value.split(","):
            if choice.strip() not in options:
                raise ConfigError(f"unknown {key} {choice.strip()!r}; choose one of {options}")


def build_node(node: DictConfig, what: str, kind: str):
    """``instantiate(node)``, with a failure named by the config key: a class that cannot be found lists
    the ones that can; one that was found but raised while being built (a bad argument, a function task
    failing its start-up probe) says what it raised."""
    try:
        return instantiate(node)
    except InstantiationException as err:
        cause = err.__cause__ if err.__cause__ is not None else err
        target = node.get("_target_")
        if "Error locating target" in str(err):
            raise ConfigError(
                f"{what}._target_={target!r} cannot be built ({str(cause).splitlines()[0]}); "
                f"{kind} classes here: {KNOWN[kind]}"
            ) from err
        if isinstance(cause, ValueError | TypeError):
            raise ConfigError(f"{what}: {cause}") from err
        first = str(cause).splitlines()[0] if str(cause) else ""
        raise ConfigError(f"{what}: building {target} raised {type(cause).__name__}: {first}") from err


def is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def is_real(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def at_least(low: float, real: bool = False) -> Callable[[Any], bool]:
    return lambda v: (is_real(v) if real else is_int(v)) and v >= low


def positive(v: Any) -> bool:
    return is_real(v) and v > 0


# Each plain value of the config: (key, test, what is allowed). Nodes with a `_target_` are checked by
# the class they build.
VALUES: list[tuple[str, Callable[[Any], bool], str]] = [
    ("seed", is_int, "an integer"),
    ("population", at_least(2), "an integer >= 2"),
    ("sigma", positive, "a finite number > 0"),
    ("generations", at_least(0), "an integer >= 0"),
    ("mirrored", lambda v: isinstance(v, bool), "true or false"),
    ("progress", lambda v: isinstance(v, bool), "true or false"),
    ("portable", lambda v: isinstance(v, bool), "true or false"),
    ("center_episodes", at_least(1), "an integer >= 1 (the centre's episodes give center_fitness)"),
    ("workers", lambda v: v == "auto" or at_least(1)(v), "auto or an integer >= 1"),
    ("worker_timeout_s", positive, "a finite number of seconds > 0"),
    ("resume", lambda v: v == "auto" or isinstance(v, bool), "auto, true or false"),
    ("noise.size", at_least(1), "an integer >= 1"),
    ("noise.seed", is_int, "an integer"),
    ("obs_norm.clip", positive, "a finite number > 0"),
    ("obs_norm.min_var", positive, "a finite number > 0"),
    ("output.population_every", at_least(1), "an integer >= 1 (generations between snapshots)"),
    ("output.histogram", lambda v: isinstance(v, bool), "true or false"),
    ("output.keep_checkpoints", at_least(0), "an integer >= 0"),
    ("optimizer.lr", positive, "a finite number > 0"),
    ("optimizer.weight_decay", at_least(0, real=True), "a finite number >= 0"),
    ("objective.agents", at_least(1), "an integer >= 1"),
]
MISSING_KEY = object()
GROUP_NODES = ("objective", "env", "optimizer", "logger")
PLAIN_NODES = ("noise", "obs_norm", "output")  # nodes whose keys are all known here (and `_target_`)
OBJECTIVE_KEYS = ("name", "agents", "objectives", "ranker")


def check_keys(cfg: DictConfig) -> None:
    """A key no part reads (a typo, or ``+foo=1``) is refused rather than ignored."""
    known = {k.split(".")[0] for k, _, _ in VALUES} | set(GROUP_NODES) | set(PLAIN_NODES)
    for key in cfg:
        if key not in known:
            raise ConfigError(f"unknown config key {key!r}; the keys here: {sorted(known)}")
    for node in PLAIN_NODES:
        ours = {k.split(".")[1] for k, _, _ in VALUES if k.startswith(node + ".")} | {"_target_"}
        for key in cfg[node]:
            if key not in ours:
                raise ConfigError(
                    f"unknown config key {node}.{key}; {node} has {sorted(ours - {'_target_'})}"
                )
    for key in cfg.objective:
        if key not in OBJECTIVE_KEYS:
            raise ConfigError(f"unknown config key objective.{key}; objective has {list(OBJECTIVE_KEYS)}")


def check_config(cfg: DictConfig) -> None:
    """Cheap checks of every plain value (type, range, finiteness) and of the keys, before anything is
    built: one line naming the bad value and what is allowed."""
    check_keys(cfg)
    for key, ok, allowed in VALUES:
        value = OmegaConf.select(cfg, key, default=MISSING_KEY)
        if value is MISSING_KEY:
            if key.startswith("optimizer."):
                continue  # an optimizer without that hyperparameter
            raise ConfigError(f"{key} is missing; it must be {allowed}")
        if not ok(value):
            raise ConfigError(f"{key}={value!r} is not allowed; it must be {allowed}")
    if cfg.mirrored and cfg.population % 2:
        raise ConfigError(
            f"population must be even with mirrored sampling, got {cfg.population} "
            "(use an even number or mirrored=false)"
        )
    if not cfg.objective.get("objectives"):
        raise ConfigError("objective.objectives is empty: name at least one objective")


def build(cfg: DictConfig, processes: int = 1) -> RunParts:
    """Instantiate task, objectives, ranker, ES and optimizer factory from the config, refusing one whose
    ``processes`` on this machine would not fit in its memory (``qe.budget``)."""
    check_config(cfg)
    objectives = {
        name: build_node(node, f"objective.objectives.{name}", "objective")
        for name, node in cfg.objective.objectives.items()
    }
    for name, obj in objectives.items():
        if not isinstance(obj, Objective):
            raise ConfigError(f"objective {name!r} is a {type(obj).__name__}, not an objectives.Objective")
    ranker = build_node(cfg.objective.ranker, "objective.ranker", "ranker")
    if not isinstance(ranker, Ranker):
        raise ConfigError(f"objective.ranker is a {type(ranker).__name__}, not a qe.rankers.Ranker")
    try:
        selection = Selection(objectives, ranker)
        check_agents(cfg.objective.agents, objectives)
    except ValueError as err:
        raise ConfigError(f"objective: {err}") from err
    task = build_node(cfg.env.task, "env.task", "env.task")
    try:
        check_table_size(cfg.noise.size, task.num_params)
    except ValueError as err:
        raise ConfigError(f"noise.size={cfg.noise.size}: {err}") from err
    try:  # before the noise table is built: it may be the part that does not fit
        budget.check_generation(
            task, cfg.population, task.num_params, cfg.objective.agents, cfg.noise.size, processes
        )
    except ValueError as err:
        raise ConfigError(str(err)) from err
    noise = instantiate(cfg.noise)
    es = MirroredES(noise, cfg.population, cfg.sigma, cfg.mirrored)
    make_optimizer = instantiate(cfg.optimizer)
    logger = build_node(cfg.logger, "logger", "logger")
    if not isinstance(logger, Logger):
        raise ConfigError(f"logger is a {type(logger).__name__}, not a qe.loggers.Logger")
    return RunParts(task, selection, es, make_optimizer, GuardedLogger(logger), int(cfg.objective.agents))
