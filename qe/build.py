"""From a composed Hydra config to the parts of a run, checking the config before any work."""

from __future__ import annotations

from dataclasses import dataclass

from hydra.utils import instantiate
from omegaconf import DictConfig

from objectives import Objective

from .es import MirroredES
from .loggers import Logger
from .rankers import NSGA2Ranker, Ranker
from .tasks import Task


class ConfigError(ValueError):
    """A configuration that cannot run; the message names the bad value and what is allowed."""


@dataclass
class RunParts:
    task: Task
    objectives: dict[str, Objective]
    ranker: Ranker
    es: MirroredES
    make_optimizer: object
    logger: Logger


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
    if not cfg.objective.get("objectives"):
        raise ConfigError("objective.objectives is empty: name at least one objective")


def build(cfg: DictConfig) -> RunParts:
    """Instantiate task, objectives, ranker, ES and optimizer factory from the config."""
    check_config(cfg)
    objectives = {name: instantiate(node) for name, node in cfg.objective.objectives.items()}
    for name, obj in objectives.items():
        if not isinstance(obj, Objective):
            raise ConfigError(f"objective {name!r} is a {type(obj).__name__}, not an objectives.Objective")
    ranker = instantiate(cfg.objective.ranker)
    if not isinstance(ranker, Ranker):
        raise ConfigError(f"objective.ranker is a {type(ranker).__name__}, not a qe.rankers.Ranker")
    if isinstance(ranker, NSGA2Ranker) and len(objectives) < 2:
        raise ConfigError(f"NSGA2Ranker needs at least 2 objectives, got {list(objectives)}")
    if not isinstance(ranker, NSGA2Ranker) and len(objectives) != 1:
        raise ConfigError(
            f"{type(ranker).__name__} ranks one objective, got {list(objectives)}; use NSGA2Ranker"
        )
    noise = instantiate(cfg.noise)
    es = MirroredES(noise, cfg.population, cfg.sigma, cfg.mirrored)
    task = instantiate(cfg.env.task)
    make_optimizer = instantiate(cfg.optimizer)
    logger = instantiate(cfg.logger)
    if not isinstance(logger, Logger):
        raise ConfigError(f"logger is a {type(logger).__name__}, not a qe.loggers.Logger")
    return RunParts(task, objectives, ranker, es, make_optimizer, logger)
