"""Weights & Biases: metrics per generation, the resolved config, histogram images, the checkpoint.

Offline by default (``mode: offline``): the run is written under ``<run dir>/wandb/`` and can be uploaded
later with ``wandb sync``; ``logger.mode=online`` logs live for users with an account, and falls back to
offline, with a warning, where W&B cannot be reached or no API key is set. W&B's own data and cache
directories (artifact staging, its logs) follow the run directory too, unless the environment sets them
(``WANDB_DATA_DIR``, ``WANDB_CACHE_DIR``), so a read-only home directory does not fail a run. The W&B run
id is kept in the checkpoint, so a resumed run continues the same W&B run.

On a full disk W&B stops, in one warning that names the disk: its own log file (``debug.log``) drops what
it cannot write instead of printing Python's ``--- Logging error ---`` traceback for each record
(``qe.run.log_files``), and the run goes on (its directory holds every output, ``GuardedLogger``).
"""

from __future__ import annotations

import logging
import os
import shutil
from collections.abc import Sequence
from pathlib import Path

from qe import checks
from qe.parts import Generation, Run, RunEnd

from ..figures import final_position_histogram
from ..log_files import LogFiles
from ..outputs import FULL, NEARLY_FULL
from .base import Logger, LoggerStopped

MODES = ("offline", "online", "disabled")
# W&B's directories outside its run directory, and where they go below ``<dir>/wandb/`` unless the
# environment this process started with sets them.
OWN_DIRS = {"WANDB_DATA_DIR": ".data", "WANDB_CACHE_DIR": ".cache"}
_USER_DIRS = {key: os.environ.get(key) for key in OWN_DIRS}
log = logging.getLogger("qe")


def flatten(row: dict) -> dict:
    """Lists become one scalar per entry (``bc_mean`` → ``bc_mean/0``, ``bc_mean/1``) for W&B charts.

    Args:
        row: A metrics row.

    Returns:
        The row with each list or tuple spread over ``key/i`` keys.
    """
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
    last histogram and the checkpoint as an artifact.

    Args:
        project: The W&B project.
        entity: The W&B entity (user or team); None: the account's default.
        group: The W&B group (a sweep's runs together); None: none.
        name: The W&B run's name; None: W&B's.
        tags: The W&B run's tags.
        mode: ``offline``, ``online`` or ``disabled``.
        log_checkpoint: Whether a finished run's checkpoint is uploaded as an artifact.
        dir: Where W&B writes (its ``wandb/`` folder goes below it); None: the run directory.
        init_timeout_s: How long ``wandb.init`` may take, in seconds, above 0.
    """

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
        init_timeout_s: float = 30,
    ) -> None:
        self.mode = checks.choice("mode", mode, MODES)
        self.init_timeout_s = checks.real("init_timeout_s", init_timeout_s, low=0.0, strict=True)
        self.upload_checkpoint = checks.boolean("log_checkpoint", log_checkpoint)
        self.project, self.entity, self.group, self.name = project, entity, group, name
        self.tags, self.base_dir = list(tags), dir
        self.run = None
        self.run_id: str | None = None  # of the W&B run to continue (a resumed run's)
        self.dir: Path | None = None
        self.wandb_dir: Path | None = None  # <base>/wandb/, where W&B writes
        self.geometry: dict | None = None
        self.log_file = LogFiles()  # W&B's own debug.log

    def start(self, run: Run) -> None:
        """Open the W&B run below ``dir`` (default: the run directory); online, fall back to offline
        where W&B cannot be reached or no API key is set.

        Args:
            run: The run, whose directory, config and geometry W&B takes.
        """
        import wandb

        self.dir, self.geometry = Path(run.dir), run.geometry
        base = Path(self.base_dir) if self.base_dir else self.dir
        self.wandb_dir = base / "wandb"
        self.log_file.watch(logging.getLogger("wandb"))  # before wandb.init: its log may be on a full disk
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

    def stopped(self, generation: int, error: OSError | None) -> LoggerStopped | None:
        """The ``LoggerStopped`` naming the disk where ``error`` (or a write W&B's log file could not
        make) is one of a full disk; None for any other.

        Args:
            generation: The generation W&B was recording.
            error: What a W&B call raised, or None.

        Returns:
            The ``LoggerStopped``, or None.
        """
        error = error or self.log_file.error
        if error is None or self.wandb_dir is None:
            return None
        try:
            free = shutil.disk_usage(self.wandb_dir).free
        except OSError:
            free = None
        if getattr(error, "errno", None) not in FULL and (free is None or free >= NEARLY_FULL):
            return None
        left = f"{free:,} bytes free" if free is not None else "no space left"
        where = f"the disk holding {self.wandb_dir} is full ({left})"
        return LoggerStopped(f"W&B logging stopped at generation {generation}: {where}")

    def update(self, gen: Generation) -> None:
        """The generation's row, the images its parts drew (an archive's heatmap) and, at a population
        snapshot, the histogram of its final positions; a ``LoggerStopped`` once W&B's disk is full.

        Args:
            gen: The generation.

        Raises:
            LoggerStopped: W&B's disk is full.
        """
        try:
            if self.log_file.error is not None:  # a write W&B made since the last generation failed
                raise self.log_file.error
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
        except OSError as err:
            raise self.stopped(gen.index, err) or err from None

    def _image(self, key: str, path: Path, step: int) -> None:
        import wandb

        self.run.log({key: wandb.Image(str(path))}, step=step)

    def finish(self, end: RunEnd) -> None:
        """The run's last images and (if it finished) its checkpoint, then the W&B run is closed; an exit
        code other than 0 marks it failed or interrupted. A ``LoggerStopped`` where W&B's disk was full.

        Args:
            end: How the run ended.

        Raises:
            LoggerStopped: W&B's disk is full.
        """
        import wandb

        if self.run is None:
            return
        try:
            for key, path in end.images.items():
                self._image(key, path, end.generation)
            if end.exit_code == 0 and end.checkpoint is not None and self.upload_checkpoint:
                artifact = wandb.Artifact(f"checkpoint-{self.run.id}", type="model")
                artifact.add_file(str(end.checkpoint))
                self.run.log_artifact(artifact)
        except OSError as err:
            raise self.stopped(end.generation, err) or err from None
        self.run.finish(exit_code=end.exit_code)
        self.run = None
        stopped = self.stopped(end.generation, None)  # what W&B's log file could not write as it closed
        if stopped is not None:
            raise stopped

    def state_dict(self) -> dict:
        """The W&B run's id, so that a resume continues it.

        Returns:
            ``{"run_id": id}``, or ``{}`` before any W&B run.
        """
        run_id = self.run.id if self.run is not None else self.run_id
        return {"run_id": run_id} if run_id else {}

    def load_state_dict(self, state: dict) -> None:
        """The W&B run to continue.

        Args:
            state: What ``state_dict`` returned.
        """
        self.run_id = state.get("run_id")
