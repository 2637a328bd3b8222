"""Run outputs in the run directory: metrics.jsonl, population/*.npz, checkpoint.pt (atomic).

Every file is written to a temporary name and renamed, so a process killed while writing leaves the
previous version; metrics.jsonl is appended a line at a time, and a line cut short by a kill is ignored
on reading and dropped when the run resumes. The last few checkpoints are kept as hard links under
``checkpoints/`` (no extra bytes), and loading falls back to them if the newest cannot be read.
"""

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

    def __init__(self, run_dir: str | Path, keep_checkpoints: int = 3) -> None:
        self.dir = Path(run_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.population_dir = self.dir / "population"
        self.metrics_path = self.dir / METRICS
        self.checkpoint_path = self.dir / CHECKPOINT
        self.checkpoints_dir = self.dir / "checkpoints"
        self.keep_checkpoints = int(keep_checkpoints)

    def append_metrics(self, row: dict) -> None:
        with open(self.metrics_path, "a") as f:
            f.write(json.dumps(row) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def read_metrics(self) -> list[dict]:
        """The rows written so far; a last line cut short (a kill while appending) is left out."""
        if not self.metrics_path.exists():
            return []
        lines = self.metrics_path.read_text().split("\n")
        rows = [json.loads(line) for line in lines[:-1] if line.strip()]
        if lines[-1].strip():  # no newline yet: the append did not finish
            try:
                rows.append(json.loads(lines[-1]))
            except json.JSONDecodeError:
                pass
        return rows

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
        """checkpoint.pt (atomically), also kept as ``checkpoints/gen_NNNNN.pt`` with the last few."""
        atomic_write(self.checkpoint_path, lambda p: torch.save(state, p))
        if self.keep_checkpoints < 1:
            return
        self.checkpoints_dir.mkdir(exist_ok=True)
        kept = self.checkpoints_dir / f"gen_{state['generation']:05d}.pt"
        tmp = kept.with_name(kept.name + ".tmp")
        tmp.unlink(missing_ok=True)
        os.link(self.checkpoint_path, tmp)
        os.replace(tmp, kept)
        for old in sorted(self.checkpoints_dir.glob("gen_*.pt"))[: -self.keep_checkpoints]:
            old.unlink()

    def has_checkpoint(self) -> bool:
        return self.checkpoint_path.exists() or any(self.checkpoints_dir.glob("gen_*.pt"))

    def load_checkpoint(self) -> dict | None:
        """The newest checkpoint that can be read (checkpoint.pt, else the kept ones, newest first)."""
        candidates = [self.checkpoint_path, *sorted(self.checkpoints_dir.glob("gen_*.pt"), reverse=True)]
        for path in candidates:
            if path.exists():
                try:
                    return torch.load(path, weights_only=False)
                except Exception:  # noqa: BLE001  (a damaged file: try the one before)
                    continue
        return None
