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

from qe import checks
from qe.parts import Generation, Run, RunEnd

from ..figures import final_position_histogram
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
    """A W&B run per training run: its config, each generation's metrics, a final-position histogram of
    each population snapshot (also kept as ``<run dir>/histograms/gen_NNNNN.png``) and, at the end, the
    last histogram and the checkpoint as an artifact."""

    def __init__(
        self,
        project: str,
        entity: str | None,
        group: str | None,
        name: str | None,
        tags: Sequence[str],
        mode: str,
        log_checkpoint: bool,
        dir: str | None,
        init_timeout_s: float,
    ) -> None:
        self.mode = checks.choice("mode", mode, MODES)
        self.init_timeout_s = checks.real("init_timeout_s", init_timeout_s, low=0.0, strict=True)
        self.upload_checkpoint = checks.boolean("log_checkpoint", log_checkpoint)
        self.project, self.entity, self.group, self.name = project, entity, group, name
        self.tags, self.base_dir = list(tags), dir
        self.run = None
        self.run_id: str | None = None  # of the W&B run to continue (a resumed run's)
        self.dir: Path | None = None
        self.geometry: dict | None = None

    def start(self, run: Run) -> None:
        """Open the W&B run below ``dir`` (default: the run directory); online, fall back to offline
        where W&B cannot be reached or no API key is set."""
        import wandb

        self.dir, self.geometry = Path(run.dir), run.geometry
        base = Path(self.base_dir) if self.base_dir else self.dir
        for key, sub in OWN_DIRS.items():
            os.environ[key] = _USER_DIRS[key] or str(base / "wandb" / sub)
        try:
            self.run = self._init(wandb, base, run.config, self.mode)
        except wandb.errors.Error as err:
            if self.mode != "online":
                raise
            reason = str(err).splitlines()[0]
            log.warning(
                f"W&B online could not start ({reason}); logging offline to {base / 'wandb'} instead: "
                "upload it later with `wandb sync`"
            )
            self.run = self._init(wandb, base, run.config, "offline")

    def _init(self, wandb, base: Path, config: dict, mode: str):
        return wandb.init(
            project=self.project,
            entity=self.entity,
            group=self.group,
            name=self.name,
            tags=self.tags,
            mode=mode,
            dir=str(base),
            config=config,
            id=self.run_id,
            resume="allow" if self.run_id else None,
            settings=wandb.Settings(console="off", silent=True, init_timeout=self.init_timeout_s),
        )

    def update(self, gen: Generation) -> None:
        """The generation's row, the images its parts drew (an archive's heatmap) and, at a population
        snapshot, the histogram of its final positions."""
        self.run.log(flatten(gen.row), step=gen.index)
        for key, path in gen.images.items():
            self._image(key, path, gen.index)
        bc = gen.evaluation.bc.numpy()
        if gen.snapshot and bc.ndim == 2 and bc.shape[1] == 2:
            path = self.dir / "histograms" / f"gen_{gen.index:05d}.png"
            final_position_histogram(
                bc, path, self.geometry, title=f"{self.name or ''}, generation {gen.index}"
            )
            self._image("final_positions", path, gen.index)

    def _image(self, key: str, path: Path, step: int) -> None:
        import wandb

        self.run.log({key: wandb.Image(str(path))}, step=step)

    def finish(self, end: RunEnd) -> None:
        """The run's last images and (if it finished) its checkpoint, then the W&B run is closed; an exit
        code other than 0 marks it failed or interrupted."""
        import wandb

        if self.run is None:
            return
        for key, path in end.images.items():
            self._image(key, path, end.generation)
        if end.exit_code == 0 and end.checkpoint is not None and self.upload_checkpoint:
            artifact = wandb.Artifact(f"checkpoint-{self.run.id}", type="model")
            artifact.add_file(str(end.checkpoint))
            self.run.log_artifact(artifact)
        self.run.finish(exit_code=end.exit_code)
        self.run = None

    def state_dict(self) -> dict:
        run_id = self.run.id if self.run is not None else self.run_id
        return {"run_id": run_id} if run_id else {}

    def load_state_dict(self, state: dict) -> None:
        self.run_id = state.get("run_id")
