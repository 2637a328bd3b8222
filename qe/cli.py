"""``python train.py`` / ``qe-train``: a Hydra app that composes a run and trains it.

With ``workers=N`` (default: every core) the run is a gloo process group of N ranks on this machine,
this process being rank 0; under ``torchrun`` the group is torchrun's. Every rank runs the same loop on
the same jobs and applies the same update; rank 0 alone writes the outputs.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.errors import InstantiationException
from omegaconf import DictConfig, OmegaConf

from .build import ConfigError, RunParts, build
from .distributed import (
    DistContext,
    close_group,
    free_address,
    init_group,
    resolve_workers,
    single_thread_per_worker,
    under_torchrun,
)
from .outputs import RunOutputs
from .plots import final_position_histogram
from .trainer import Trainer

log = logging.getLogger("qe")


def run_rank(cfg: DictConfig, run_dir: str, parts: RunParts, context: DistContext | None) -> Trainer:
    """Train this rank's copy of the run; only the main rank writes to ``run_dir``."""
    outputs = RunOutputs(run_dir)
    trainer = Trainer(
        task=parts.task,
        objectives=parts.objectives,
        ranker=parts.ranker,
        es=parts.es,
        make_optimizer=parts.make_optimizer,
        outputs=outputs,
        seed=cfg.seed,
        generations=cfg.generations,
        center_episodes=cfg.center_episodes,
        population_every=cfg.output.population_every,
        obs_norm=dict(cfg.obs_norm),
        progress=cfg.progress,
        context=context,
    )
    main = context is None or context.is_main
    state = outputs.load_checkpoint() if cfg.resume else None
    if state is not None:
        trainer.load_state_dict(state)
        if main:
            outputs.truncate_metrics(trainer.generation)
            log.info("resumed from %s at generation %d", outputs.checkpoint_path, trainer.generation)
    elif main and outputs.metrics_path.exists():
        outputs.metrics_path.unlink()
    if context is not None:
        context.barrier()
    trainer.run()
    if main and cfg.output.histogram and trainer.last is not None:
        walls = trainer.task.walls
        path = final_position_histogram(
            trainer.last.bc.numpy(),
            outputs.dir / "final_positions.png",
            walls=walls.numpy() if walls is not None and len(walls) else None,
            title=f"{cfg.objective.name} on {cfg.env.name}, generation {trainer.generation - 1}",
        )
        log.info("wrote %s", path)
    return trainer


def _worker(rank: int, world: int, address: str, cfg: dict, run_dir: str) -> None:
    """Entry point of a worker process started by ``train``."""
    single_thread_per_worker(world)
    config = OmegaConf.create(cfg)
    parts = build(config)
    context = init_group(rank, world, address)
    try:
        run_rank(config, run_dir, parts, context)
    finally:
        close_group()


def train(cfg: DictConfig, run_dir: str) -> Trainer:
    """Build the run described by ``cfg`` (checking it first) and train it on ``cfg.workers`` ranks."""
    parts = build(cfg)
    if under_torchrun():
        context = init_group()
        single_thread_per_worker(context.world)
        try:
            return run_rank(cfg, run_dir, parts, context)
        finally:
            close_group()
    world = resolve_workers(cfg.workers)
    if world > cfg.population:
        raise ConfigError(f"workers={world} is more than the population of {cfg.population}")
    if world == 1:
        return run_rank(cfg, run_dir, parts, None)
    single_thread_per_worker(world)
    address = free_address()
    container = OmegaConf.to_container(cfg, resolve=True)
    spawn = mp.get_context("spawn")
    procs = [
        spawn.Process(target=_worker, args=(r, world, address, container, run_dir)) for r in range(1, world)
    ]
    for p in procs:
        p.start()
    try:
        context = init_group(0, world, address)
        trainer = run_rank(cfg, run_dir, parts, context)
    finally:
        close_group()
        for p in procs:
            p.join(timeout=60)
    failed = [p.exitcode for p in procs if p.exitcode]
    if failed:
        raise RuntimeError(f"worker processes exited with codes {failed}")
    return trainer


@hydra.main(config_path="pkg://conf", config_name="config", version_base="1.3")
def _app(cfg: DictConfig) -> None:
    try:
        train(cfg, HydraConfig.get().runtime.output_dir)
    except (ConfigError, InstantiationException) as err:
        cause = err.__cause__ if isinstance(err, InstantiationException) and err.__cause__ else err
        print(f"error: {cause}", file=sys.stderr)
        sys.exit(2)


def main() -> None:
    _app()
