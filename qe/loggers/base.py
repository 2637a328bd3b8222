"""What a tracker receives from a run; the run directory (metrics.jsonl, …) is written regardless."""

from __future__ import annotations

from pathlib import Path

import numpy as np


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
