"""From a composed Hydra config to the parts of a run, checking the config before any work."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from importlib.resources import files

from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig

from objectives import Objective

from .es import MirroredES
from .loggers import Logger
from .meta import check_agents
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
    """``instantiate(node)``, with a failure named by the config key and the classes it may use."""
    try:
        return instantiate(node)
    except InstantiationException as err:
        cause = err.__cause__ if err.__cause__ is not None else err
        if isinstance(cause, ValueError | TypeError) and "Error locating target" not in str(err):
            raise ConfigError(f"{what}: {cause}") from err
        target = node.get("_target_")
        raise ConfigError(
            f"{what}._target_={target!r} cannot be built ({str(cause).splitlines()[0]}); "
            f"{kind} classes here: {KNOWN[kind]}"
        ) from err


def check_config(cfg: DictConfig) -> None:
    """Cheap checks on the numbers, before anything is built."""
    if cfg.sigma <= 0:
        raise ConfigError(f"sigma must be > 0, got {cfg.sigma}")
    if cfg.population < 2:
        raise ConfigError(f"population must be >= 2, got {cfg.population}")
    if cfg.mirrored and cfg.population % 2:
        raise ConfigError(
            f"population must be even with mirrored sampling, got {cfg.population} "
            "(use an even number or mirrored=false)"
        )
    if cfg.generations < 0:
        raise ConfigError(f"generations must be >= 0, got {cfg.generations}")
    if cfg.optimizer.get("lr", 1.0) <= 0:
        raise ConfigError(f"optimizer.lr must be > 0, got {cfg.optimizer.lr}")
    if cfg.center_episodes < 1:
        raise ConfigError(f"center_episodes must be >= 1, got {cfg.center_episodes}")
    if not cfg.objective.get("objectives"):
        raise ConfigError("objective.objectives is empty: name at least one objective")


def build(cfg: DictConfig) -> RunParts:
    """Instantiate task, objectives, ranker, ES and optimizer factory from the config."""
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
    noise = instantiate(cfg.noise)
    es = MirroredES(noise, cfg.population, cfg.sigma, cfg.mirrored)
    task = build_node(cfg.env.task, "env.task", "env.task")
    make_optimizer = instantiate(cfg.optimizer)
    logger = build_node(cfg.logger, "logger", "logger")
    if not isinstance(logger, Logger):
        raise ConfigError(f"logger is a {type(logger).__name__}, not a qe.loggers.Logger")
    return RunParts(task, selection, es, make_optimizer, logger, int(cfg.objective.agents))
