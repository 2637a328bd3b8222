"""Weights & Biases: metrics per generation, the resolved config, histogram images, the checkpoint.

Offline by default (``mode: offline``): the run is written under ``<run dir>/wandb/`` and can be uploaded
later with ``wandb sync``; ``logger.mode=online`` logs live for users with an account, and falls back to
offline, with a warning, where W&B cannot be reached or no API key is set. W&B's own data and cache
directories (artifact staging, its logs) follow the run directory too, unless the environment sets them
(``WANDB_DATA_DIR``, ``WANDB_CACHE_DIR``), so a read-only home directory does not fail a run. The W&B run
id is kept in the checkpoint, so a resumed run continues the same W&B run.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from qe.plots import final_position_histogram

from .base import Logger

MODES = ("offline", "online", "disabled")
# W&B's directories outside its run directory, and where they go below ``<dir>/wandb/`` unless the
# environment this process started with sets them.
OWN_DIRS = {"WANDB_DATA_DIR": ".data", "WANDB_CACHE_DIR": ".cache"}
_USER_DIRS = {key: os.environ.get(key) for key in OWN_DIRS}
log = logging.getLogger("qe")


def flatten(row: dict) -> dict:
    """Lists become one scalar per entry (``bc_mean`` → ``bc_mean/0``, ``bc_mean/1``) for W&B charts."""
    out = {}
    for key, value in row.items():
        if isinstance(value, list | tuple):
            out.update({f"{key}/{i}": v for i, v in enumerate(value)})
        else:
            out[key] = value
    return out


class WandbLogger(Logger):
    def __init__(
        self,
        project: str = "qe-es",
        entity: str | None = None,
        group: str | None = None,
        name: str | None = None,
        tags: Sequence[str] = (),
        mode: str = "offline",
        log_checkpoint: bool = True,
        dir: str | None = None,
        init_timeout_s: float = 30.0,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"logger.mode={mode!r} is not one of {list(MODES)}")
        if not init_timeout_s > 0:
            raise ValueError(f"logger.init_timeout_s must be > 0 seconds, got {init_timeout_s!r}")
        self.project, self.entity, self.group, self.name = project, entity, group, name
        self.tags, self.mode, self.upload_checkpoint = list(tags), mode, log_checkpoint
        self.base_dir, self.init_timeout_s = dir, float(init_timeout_s)
        self.run = None
        self.dir: Path | None = None

    def start(self, config: dict, run_dir: Path, state: dict | None = None) -> None:
        """Open the W&B run below ``dir`` (default: the run directory); online, fall back to offline
        where W&B cannot be reached or no API key is set."""
        import wandb

        self.dir = Path(run_dir)
        base = Path(self.base_dir) if self.base_dir else self.dir
        for key, sub in OWN_DIRS.items():
            os.environ[key] = _USER_DIRS[key] or str(base / "wandb" / sub)
        run_id = (state or {}).get("run_id")
        try:
            self.run = self._init(wandb, base, config, run_id, self.mode)
        except wandb.errors.Error as err:
            if self.mode != "online":
                raise
            reason = str(err).splitlines()[0]
            log.warning(
                f"W&B online could not start ({reason}); logging offline to {base / 'wandb'} instead: "
                "upload it later with `wandb sync`"
            )
            self.run = self._init(wandb, base, config, run_id, "offline")

    def _init(self, wandb, base: Path, config: dict, run_id: str | None, mode: str):
        return wandb.init(
            project=self.project,
            entity=self.entity,
            group=self.group,
            name=self.name,
            tags=self.tags,
            mode=mode,
            dir=str(base),
            config=config,
            id=run_id,
            resume="allow" if run_id else None,
            settings=wandb.Settings(console="off", silent=True, init_timeout=self.init_timeout_s),
        )

    def log_metrics(self, row: dict, step: int) -> None:
        self.run.log(flatten(row), step=step)

    def log_population(self, step: int, bc: np.ndarray, walls: np.ndarray | None) -> None:
        if bc.ndim != 2 or bc.shape[1] != 2:
            return
        path = self.dir / "histograms" / f"gen_{step:05d}.png"
        final_position_histogram(bc, path, walls, title=f"{self.name or ''}, generation {step}")
        self.log_image("final_positions", path, step)

    def log_image(self, key: str, path: Path, step: int) -> None:
        import wandb

        self.run.log({key: wandb.Image(str(path))}, step=step)

    def log_checkpoint(self, path: Path) -> None:
        import wandb

        if not self.upload_checkpoint:
            return
        artifact = wandb.Artifact(f"checkpoint-{self.run.id}", type="model")
        artifact.add_file(str(path))
        self.run.log_artifact(artifact)

    def finish(self, exit_code: int = 0) -> None:
        if self.run is not None:
            self.run.finish(exit_code=exit_code)
            self.run = None

    def state_dict(self) -> dict:
        return {"run_id": self.run.id} if self.run is not None else {}
