"""Run outputs in the run directory: metrics.jsonl, population/*.npz, checkpoint.pt (atomic).

Every file is written to a temporary name and renamed, so a process killed while writing leaves the
previous version; metrics.jsonl is appended a line at a time, and a line cut short by a kill is ignored
on reading; the checkpoint carries the rows it covers, and a resume rewrites metrics.jsonl from them, so
no row is lost or doubled whatever was cut short. The last few checkpoints are kept as hard links under
``checkpoints/`` (no extra bytes), and loading falls back to them if the newest cannot be read. A live
run holds ``run.lock`` (an OS lock, released however the process ends), so a second run in the same
directory is refused and a killed run's lock is taken over.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import math
import os
import shutil
from pathlib import Path

import numpy as np
import torch

METRICS = "metrics.jsonl"
CHECKPOINT = "checkpoint.pt"
LOCK = "run.lock"
GEOMETRY = "geometry.json"  # what the task draws on its plots (``Task.geometry``), as plain data
FORMAT = 3  # of the checkpoint: a checkpoint of another format is refused, naming the one it holds


def check_format(state: dict) -> None:
    """``ValueError`` for a checkpoint of another format (an earlier version of this framework's)."""
    if state.get("format") != FORMAT:
        raise ValueError(
            f"the checkpoint is of format {state.get('format', 1)}, written by an earlier version of this "
            f"framework; this one reads format {FORMAT}"
        )


class DirectoryInUse(RuntimeError):
    """Another live process holds the run directory's lock."""

    def __init__(self, directory: Path, pid: str) -> None:
        self.directory, self.pid = directory, pid
        super().__init__(f"{directory} is in use by a live run (pid {pid})")


class RunLock:
    """The run directory's lock, held until ``release`` or the end of the process."""

    def __init__(self, path: Path) -> None:
        self.file = open(path, "a+")  # noqa: SIM115 (held open: the OS lock lives as long as the file)
        try:
            fcntl.flock(self.file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.file.seek(0)
            pid = self.file.read().strip() or "unknown"
            self.file.close()
            raise DirectoryInUse(path.parent, pid) from None
        self.file.seek(0)
        self.file.truncate()
        self.file.write(f"{os.getpid()}\n")
        self.file.flush()

    def release(self) -> None:
        if not self.file.closed:
            fcntl.flock(self.file.fileno(), fcntl.LOCK_UN)
            self.file.close()


def finite_or_null(value):
    """A metrics value as strict JSON: a non-finite float (NaN, ±inf: a fitness of ±1e308 overflows its
    mean) becomes null, which ``read_rows`` reads back as NaN."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite_or_null(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite_or_null(v) for v in value]
    return value


def metrics_line(row: dict) -> str:
    return json.dumps(finite_or_null(row), allow_nan=False) + "\n"


def _null_as_nan(value):
    if value is None:
        return math.nan
    if isinstance(value, list):
        return [_null_as_nan(v) for v in value]
    return value


def read_rows(path: Path) -> tuple[list[dict], list[int]]:
    """The metrics rows of a metrics.jsonl, and the numbers (from 1) of the lines that are not a JSON
    object, left out: a last line cut short by a kill, or a damaged one. null values read as NaN."""
    rows, skipped = [], []
    if not path.exists():
        return rows, skipped
    for number, line in enumerate(path.read_text(errors="replace").split("\n"), start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            row = None
        if isinstance(row, dict):
            rows.append({k: _null_as_nan(v) for k, v in row.items()})
        else:
            skipped.append(number)
    return rows, skipped


class OutputError(RuntimeError):
    """A run output could not be written (a full disk, a read-only one); the message says which and why."""


FULL = (errno.ENOSPC, errno.EDQUOT)
NEARLY_FULL = 1 << 20  # bytes free below which a failed write is put down to a full disk


def output_error(path: Path, err: BaseException) -> OutputError:
    """``err``, raised while writing ``path``, in words: a full disk is named as one even where the
    writer hides it (torch's zip writer reports "unexpected pos")."""
    try:
        free = shutil.disk_usage(path.parent).free
    except OSError:
        free = None
    code = getattr(err, "errno", None)
    if code in FULL or (free is not None and free < NEARLY_FULL):
        left = f"{free:,} bytes free" if free is not None else "no space left"
        return OutputError(f"cannot write {path}: the disk holding it is full ({left})")
    reason = os.strerror(code) if code else f"{type(err).__name__}: {err}".splitlines()[0]
    return OutputError(f"cannot write {path}: {reason}")


def read_geometry(run_dir: Path) -> dict | None:
    """A run's geometry file (``save_geometry``), or None without one."""
    path = Path(run_dir) / GEOMETRY
    return json.loads(path.read_text()) if path.exists() else None


def atomic_write(path: Path, write) -> None:
    """Write through ``write(tmp_path)`` then rename, so a reader never sees a partial file. A write
    that fails (or is interrupted) removes its temporary file and leaves ``path`` as it was; an OS fault
    is an ``OutputError`` naming the file."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.unlink(missing_ok=True)  # left by a process killed while writing
        write(tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as err:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        if isinstance(err, OSError | RuntimeError):
            raise output_error(path, err) from err
        raise


class RunOutputs:
    """Everything a run writes, relative to its (Hydra) run directory."""

    def __init__(self, run_dir: str | Path, keep_checkpoints: int | None = None) -> None:
        """``keep_checkpoints``: how many past checkpoints ``save_checkpoint`` keeps (the run's
        ``output.keep_checkpoints``); None for a reader, which saves none."""
        self.dir = Path(run_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.population_dir = self.dir / "population"
        self.metrics_path = self.dir / METRICS
        self.checkpoint_path = self.dir / CHECKPOINT
        self.checkpoints_dir = self.dir / "checkpoints"
        self.keep_checkpoints = keep_checkpoints or 0
        self.loaded_from: Path | None = None  # the file ``load_checkpoint`` read

    def lock(self) -> RunLock:
        """Take the directory for this process (``DirectoryInUse`` if a live run holds it)."""
        return RunLock(self.dir / LOCK)

    def holds_metrics(self) -> bool:
        return self.metrics_path.exists() and self.metrics_path.stat().st_size > 0

    def append_metrics(self, row: dict) -> None:
        try:
            with open(self.metrics_path, "a") as f:
                f.write(metrics_line(row))
                f.flush()
                os.fsync(f.fileno())
        except OSError as err:  # a line cut short is left out on reading, and rewritten on resume
            raise output_error(self.metrics_path, err) from err

    def read_metrics(self) -> list[dict]:
        """The rows written so far; a last line cut short (a kill while appending) is left out."""
        return read_rows(self.metrics_path)[0]

    def write_metrics(self, rows: list[dict]) -> None:
        """metrics.jsonl holding exactly ``rows`` (on resume: the rows the checkpoint covers)."""
        atomic_write(self.metrics_path, lambda p: p.write_text("".join(map(metrics_line, rows))))

    def save_population(self, generation: int, arrays: dict[str, torch.Tensor]) -> Path:
        self.population_dir.mkdir(exist_ok=True)
        path = self.population_dir / f"gen_{generation:05d}.npz"
        data = {k: v.detach().cpu().numpy() for k, v in arrays.items()}

        def write(tmp: Path) -> None:
            with open(tmp, "wb") as f:
                np.savez(f, **data)

        atomic_write(path, write)
        return path

    def save_geometry(self, geometry: dict | None) -> None:
        """The task's geometry, for the run's figures and for reading the run later."""
        if geometry is not None:
            atomic_write(self.dir / GEOMETRY, lambda p: p.write_text(json.dumps(geometry)))

    def save_checkpoint(self, state: dict) -> None:
        """checkpoint.pt (atomically), also kept as ``checkpoints/gen_NNNNN.pt`` with the last few."""
        atomic_write(self.checkpoint_path, lambda p: torch.save(state, p))
        if self.keep_checkpoints < 1:
            return
        self.checkpoints_dir.mkdir(exist_ok=True)
        kept = self.checkpoints_dir / f"gen_{state['generation']:05d}.pt"
        atomic_write(kept, lambda tmp: os.link(self.checkpoint_path, tmp))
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
                    state = torch.load(path, weights_only=True)  # tensors and plain containers only
                except Exception:  # noqa: BLE001  (a damaged file: try the one before)
                    continue
                self.loaded_from = path
                return state
        return None
