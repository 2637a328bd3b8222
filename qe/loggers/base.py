"""What a tracker receives from a run; the run directory (metrics.jsonl, …) is written regardless."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

log = logging.getLogger("qe")


class LoggerError(RuntimeError):
    """A tracker could not start (before any training)."""


class Logger:
    """Called on the main rank only: ``start`` once (with the state a checkpoint kept, on resume), then
    per generation ``log_metrics`` and, at population snapshots, ``log_population``; ``finish`` last.
    Every method is a no-op here, so a tracker overrides only what it records."""

    def start(self, config: dict, run_dir: Path, state: dict | None = None) -> None:
        """Open the tracker's run (continuing the one in ``state``, a checkpoint's, if given)."""

    def log_metrics(self, row: dict, step: int) -> None:
        """One generation's metrics row (as in metrics.jsonl)."""

    def log_population(self, step: int, bc: np.ndarray, walls: np.ndarray | None) -> None:
        """A population snapshot's final positions (offspring BCs); trackers that show images plot it."""

    def log_image(self, key: str, path: Path, step: int) -> None:
        """An image file the run wrote."""

    def log_checkpoint(self, path: Path) -> None:
        """The final checkpoint."""

    def finish(self, exit_code: int = 0) -> None:
        """Close the tracker's run; ``exit_code`` ≠ 0 marks it as failed or interrupted."""

    def state_dict(self) -> dict:
        """What a resumed run needs to continue the same tracker run (kept in the checkpoint)."""
        return {}


class GuardedLogger(Logger):
    """A tracker whose failures after ``start`` do not fail the run: the first is a warning, and the
    tracker records nothing more (the run directory holds everything it would have). A failure to
    ``start`` is a ``LoggerError``, before any training."""

    def __init__(self, inner: Logger) -> None:
        self.inner, self.failed = inner, False

    def start(self, config: dict, run_dir: Path, state: dict | None = None) -> None:
        try:
            self.inner.start(config, run_dir, state)
        except Exception as err:
            name = type(self.inner).__name__
            raise LoggerError(f"the logger ({name}) could not start: {type(err).__name__}: {err}") from err

    def _guard(self, what: str, call) -> None:
        if self.failed:
            return
        try:
            call()
        except Exception as err:  # noqa: BLE001 (a tracker's failure is reported, not raised)
            self.failed = True
            first = str(err).splitlines()[0] if str(err) else ""
            log.warning(
                f"the logger ({type(self.inner).__name__}) failed in {what} ({type(err).__name__}: {first}) "
                "and records nothing more; the run goes on, its directory holds every output"
            )

    def log_metrics(self, row: dict, step: int) -> None:
        self._guard("log_metrics", lambda: self.inner.log_metrics(row, step))

    def log_population(self, step: int, bc: np.ndarray, walls: np.ndarray | None) -> None:
        self._guard("log_population", lambda: self.inner.log_population(step, bc, walls))

    def log_image(self, key: str, path: Path, step: int) -> None:
        self._guard("log_image", lambda: self.inner.log_image(key, path, step))

    def log_checkpoint(self, path: Path) -> None:
        self._guard("log_checkpoint", lambda: self.inner.log_checkpoint(path))

    def finish(self, exit_code: int = 0) -> None:
        failed, self.failed = self.failed, False  # a failed tracker is still closed
        self._guard("finish", lambda: self.inner.finish(exit_code))
        self.failed = self.failed or failed

    def state_dict(self) -> dict:
        return self.inner.state_dict()
