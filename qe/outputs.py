"""Run outputs in the run directory: metrics.jsonl, population/*.npz, checkpoint.pt (atomic)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import torch

METRICS = "metrics.jsonl"
CHECKPOINT = "checkpoint.pt"


def atomic_write(path: Path, write) -> None:
    """Write through ``write(tmp_path)`` then rename, so a reader never sees a partial file."""
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)


class RunOutputs:
    """Everything a run writes, relative to its (Hydra) run directory."""

    def __init__(self, run_dir: str | Path) -> None:
        self.dir = Path(run_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.population_dir = self.dir / "population"
        self.metrics_path = self.dir / METRICS
        self.checkpoint_path = self.dir / CHECKPOINT

    def append_metrics(self, row: dict) -> None:
        with open(self.metrics_path, "a") as f:
            f.write(json.dumps(row) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def read_metrics(self) -> list[dict]:
        if not self.metrics_path.exists():
            return []
        return [json.loads(line) for line in self.metrics_path.read_text().splitlines() if line.strip()]

    def truncate_metrics(self, generations: int) -> None:
        """Keep the rows of generations < ``generations`` (on resume, drop rows past the checkpoint)."""
        rows = [r for r in self.read_metrics() if r["generation"] < generations]
        atomic_write(self.metrics_path, lambda p: p.write_text("".join(json.dumps(r) + "\n" for r in rows)))

    def save_population(self, generation: int, arrays: dict[str, torch.Tensor]) -> Path:
        self.population_dir.mkdir(exist_ok=True)
        path = self.population_dir / f"gen_{generation:05d}.npz"
        data = {k: v.detach().cpu().numpy() for k, v in arrays.items()}

        def write(tmp: Path) -> None:
            with open(tmp, "wb") as f:
                np.savez(f, **data)

        atomic_write(path, write)
        return path

    def save_checkpoint(self, state: dict) -> None:
        atomic_write(self.checkpoint_path, lambda p: torch.save(state, p))

    def load_checkpoint(self) -> dict | None:
        if not self.checkpoint_path.exists():
            return None
        return torch.load(self.checkpoint_path, weights_only=False)
