"""``python train.py`` / ``qe-train``: a Hydra app that composes a run and trains it."""

from __future__ import annotations

import logging
import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.errors import InstantiationException
from omegaconf import DictConfig

from .build import ConfigError, build
from .outputs import RunOutputs
from .plots import final_position_histogram
from .trainer import Trainer

log = logging.getLogger("qe")


def train(cfg: DictConfig, run_dir: str) -> Trainer:
    """Build the run described by ``cfg`` and train it, writing outputs to ``run_dir``."""
    parts = build(cfg)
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
    )
    state = outputs.load_checkpoint() if cfg.resume else None
    if state is not None:
        trainer.load_state_dict(state)
        outputs.truncate_metrics(trainer.generation)
        log.info("resumed from %s at generation %d", outputs.checkpoint_path, trainer.generation)
    elif outputs.metrics_path.exists():
        outputs.metrics_path.unlink()
    trainer.run()
    if cfg.output.histogram and trainer.last is not None:
        walls = trainer.task.walls
        path = final_position_histogram(
            trainer.last.bc.numpy(),
            outputs.dir / "final_positions.png",
            walls=walls.numpy() if walls is not None and len(walls) else None,
            title=f"{cfg.objective.name} on {cfg.env.name}, generation {trainer.generation - 1}",
        )
        log.info("wrote %s", path)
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
