"""From a composed Hydra config to the parts of a run, each checking its own values as it is made.

Every value of the config reaches a constructor that checks it (``qe.checks``): the strategy takes the
sampling settings, the task its env and policy, the trainer its loop, ``Launch`` and ``Outputs`` the rest;
a failure is one line naming the key the user set (``qe.run.config.named``). The cheap checks come first,
and the noise table, the largest allocation, is built only once the run is known to fit in memory.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from omegaconf import DictConfig, OmegaConf

from qe import checks
from qe.algorithm.es import Sampling, check_sampling
from qe.algorithm.noise import check_table_size
from qe.algorithm.selection import Selection
from qe.algorithm.strategy import Strategy
from qe.evaluation.tasks import Task

from . import budget
from .config import ConfigError, build_node, check_top_level, locate, named
from .loggers import GuardedLogger, Logger
from .qd import QDMeasures
from .settings import Launch, Method, Outputs
from .trainer import check_loop

#: The top-level keys every strategy's ``Sampling`` is built from, once.
SAMPLING_KEYS = ("population", "sigma", "mirrored", "center_episodes", "seed")


@dataclass
class RunParts:
    """The parts of a run and its own settings, as ``build`` makes them.

    Args:
        strategy: the strategy.
        task: the task.
        selection: the method's objectives and ranker.
        logger: the tracker, guarded.
        launch: how the run is launched.
        output: what the run directory holds.
        method: the method's names and nodes.
        qd: the QD measures, for a task with an archive grid (``env.archive``); None otherwise.
    """

    strategy: Strategy
    task: Task
    selection: Selection
    logger: GuardedLogger
    launch: Launch
    output: Outputs
    method: Method
    qd: QDMeasures | None  # the QD measures, for a task with an archive grid (``env.archive``)


def plain(cfg: DictConfig, path: str, cls):
    """A settings dataclass from the plain node at ``path`` (or the top-level keys it names).

    Args:
        cfg: the composed config.
        path: the node's dotted key; "" for the top-level keys.
        cls (type): the settings dataclass (``Outputs``, ``Method``).

    Returns:
        (Outputs | Method): The settings, checked.

    Raises:
        ConfigError: a value the dataclass refuses, or an unknown or missing key, named.
    """
    node = OmegaConf.select(cfg, path) if path else cfg
    try:
        return checks.nested(path, cls, **OmegaConf.to_container(node, resolve=True))
    except ValueError as err:
        raise ConfigError(str(err)) from err


def settings(cfg: DictConfig) -> tuple[Launch, Outputs, Method]:
    """The run's own settings, checked before anything is built.

    Args:
        cfg: the composed config.

    Returns:
        (launch, output, method).

    Raises:
        ConfigError: a value that is not allowed, named by its key.
    """
    check_top_level(cfg)
    output, method = plain(cfg, "output", Outputs), plain(cfg, "objective", Method)
    keys = ("workers", "worker_timeout_s", "resume", "portable")
    try:
        launch = Launch(**{k: cfg[k] for k in keys})
        check_loop(cfg.generations, output.population_every, cfg.progress)
    except ValueError as err:
        raise ConfigError(str(err)) from err
    return launch, output, method


def build(
    cfg: DictConfig, processes: int = 1, checked: tuple[Launch, Outputs, Method] | None = None
) -> RunParts:
    """The parts of the run described by ``cfg`` (its ``settings``, if not ``checked`` already), refusing
    one whose ``processes`` on this machine would not fit in its memory (``qe.run.budget``).

    Args:
        cfg: the composed config.
        processes: how many of the run's processes share this machine's memory.
        checked: what ``settings`` returned, where the caller checked them already.

    Returns:
        The run's parts.

    Raises:
        ConfigError: a value that is not allowed, a part of the wrong kind, or a run that would not fit in
            memory, in one line naming the key.
    """
    launch, output, method = checked or settings(cfg)
    objectives = {name: build_node(cfg, f"objective.objectives.{name}") for name in cfg.objective.objectives}
    ranker = build_node(cfg, "objective.ranker")
    phases = OmegaConf.select(cfg, "objective.phases", default=None)
    phases = OmegaConf.to_container(phases, resolve=True) if phases is not None else None
    try:
        selection = Selection(objectives, ranker, phases)
    except ValueError as err:  # a phase's refusal names its key (objective.phases.<phase>=...)
        raise ConfigError(
            f"objective.{err}" if str(err).startswith("phases.") else f"objective: {err}"
        ) from err
    task = build_node(cfg, "env.task")
    if not isinstance(task, Task):
        raise ConfigError(f"env.task is a {type(task).__name__}, not a qe.evaluation.tasks.Task")
    values = sampling_values(cfg)
    check_memory(cfg, task, values["population"], processes)  # before the noise table is built
    strategy = build_strategy(cfg, objectives, task, values)
    check_phases(strategy, selection)
    qd = build_qd(cfg)
    for name, archive in (
        ("env.archive", qd.archive if qd is not None else None),
        ("strategy.archive", strategy.archive),
    ):
        if archive is not None and task.bc_dim is not None and archive.measure_dim != task.bc_dim:
            raise ConfigError(
                f"{name} spans {archive.measure_dim} BC dimensions, but the task's BC has {task.bc_dim}: set "
                f"{name}'s dims (or cells) and ranges for each of its {task.bc_dim}"
            )
    logger = build_node(cfg, "logger")
    if not isinstance(logger, Logger):
        raise ConfigError(f"logger is a {type(logger).__name__}, not a qe.run.loggers.Logger")
    return RunParts(strategy, task, selection, GuardedLogger(logger), launch, output, method, qd)


def check_memory(cfg: DictConfig, task: Task, population: int, processes: int) -> None:
    """The noise table holds a policy, and a generation of ``processes`` fits in this machine's memory
    (``budget.check_generation``), checked before the noise table, which may be the part that does not
    fit, is built. A noise size that is no integer is left to the table's own check.

    Args:
        cfg: the composed config.
        task: the task.
        population: the sampling's P.
        processes: how many of the run's processes share this machine's memory.

    Raises:
        ConfigError: a table smaller than the policy, or a run that would not fit, in one line.
    """
    noise_size = cfg.noise.size
    if not checks.is_integer(noise_size):
        return
    try:
        check_table_size(noise_size, task.num_params)
    except ValueError as err:
        raise ConfigError(f"noise.size={noise_size}: {err}") from err
    cls = locate(cfg, "strategy")
    own = OmegaConf.to_container(cfg.strategy, resolve=False)
    centers = cls.centers_kept(own) if isinstance(cls, type) and issubclass(cls, Strategy) else 1
    try:
        budget.check_generation(task, population, task.num_params, centers, noise_size, processes)
    except ValueError as err:
        raise ConfigError(str(err)) from err


def build_qd(cfg: DictConfig) -> QDMeasures | None:
    """The QD measures over the task's grid, or None for a task without one (``env.archive``).

    Args:
        cfg: the composed config.

    Returns:
        The QD measures, or None.

    Raises:
        ConfigError: ``qd.heatmap_every`` is not allowed.
    """
    if OmegaConf.select(cfg, "env.archive", default=None) is None:
        return None
    archive = build_node(cfg, "env.archive")
    try:
        return QDMeasures(archive, cfg.qd.heatmap_every)
    except ValueError as err:
        raise ConfigError(str(err)) from err


def check_phases(strategy: Strategy, selection: Selection) -> None:
    """The strategy's phases are those the method ranks (both none, for most methods).

    Args:
        strategy: the strategy.
        selection: the method's selection.

    Raises:
        ConfigError: the strategy's phases and the method's differ.
    """
    ours, ranked = list(strategy.phases), list(selection.phases)
    if set(ours) != set(ranked):
        raise ConfigError(
            f"strategy.phases={ours} is not allowed with objective.phases {ranked}: the strategy must be in "
            "exactly the phases the method ranks (a method with phases needs a strategy that has them, "
            "such as strategy=map_elites)"
        )


def sampling_values(cfg: DictConfig) -> dict:
    """The run's sampling settings (``Sampling``), from the top-level keys that every strategy shares,
    checked before anything is built.

    Args:
        cfg: the composed config.

    Returns:
        ``{population, sigma, mirrored, center_episodes, seed}``.

    Raises:
        ConfigError: a value that is not allowed, named by its key.
    """
    values = {key: cfg[key] for key in SAMPLING_KEYS}
    try:
        check_sampling(**values)
    except ValueError as err:
        raise ConfigError(str(err)) from err
    return values


def build_strategy(cfg: DictConfig, objectives: dict, task: Task, values: dict) -> Strategy:
    """The strategy, given what no config holds: the ``Sampling`` (its settings and the noise table,
    built once), the optimizer factory, the task's initial parameters, and the objectives its
    ``objective_arguments`` name.

    Args:
        cfg: the composed config.
        objectives: the method's objectives, by name.
        task: the task, whose ``init_params`` the strategy draws θ0 with.
        values: the sampling settings (``sampling_values``).

    Returns:
        The strategy.

    Raises:
        ConfigError: the optimizer's or the strategy's settings are not allowed, or the strategy names an
            objective the method lacks.
    """
    sampling = Sampling(**values, noise=build_node(cfg, "noise"))
    optimizer = build_node(cfg, "optimizer")
    try:
        optimizer([torch.zeros(1, requires_grad=True)])  # its hyperparameters, checked before any work
    except (ValueError, TypeError) as err:
        raise ConfigError(f"optimizer: {err}") from err
    cls = locate(cfg, "strategy")
    runtime = {"sampling": sampling, "optimizer": optimizer, "init_params": task.init_params}
    for name in getattr(cls, "objective_arguments", ()):
        chosen = cfg.strategy.get(name)
        if chosen not in objectives:
            raise ConfigError(
                f"strategy.{name}={chosen!r} is not allowed; it must name one of the method's objectives "
                f"{list(objectives)}"
            )
        runtime[name] = objectives[chosen]
    # Built as a partial, then called: Hydra would turn the ``Sampling`` dataclass into a config node.
    make = build_node(cfg, "strategy", _partial_=True)
    try:
        strategy = make(**runtime)
    except (ValueError, TypeError) as err:
        raise named(cfg, "strategy", cls, err, runtime) from err
    if not isinstance(strategy, Strategy):
        raise ConfigError(f"strategy is a {type(strategy).__name__}, not a qe.algorithm.strategy.Strategy")
    return strategy
