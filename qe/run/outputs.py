"""Run outputs in the run directory: metrics.jsonl, population/*.npz, checkpoint.pt (atomic).

Every file is written to a temporary name and renamed, so a process killed while writing leaves the
previous version; metrics.jsonl is appended a line at a time, and a line cut short by a kill is ignored
on reading; the checkpoint carries the rows it covers, and a resume rewrites metrics.jsonl from them, so
no row is lost or doubled whatever was cut short. The last few checkpoints are kept as hard links under
``checkpoints/`` (no extra bytes). A checkpoint holds the sha256 of its own state (``state_digest``),
written in the same file, so that a bit flipped on disk is found on reading (torch checks no CRC); it is
read only as a regular file of stored zip records (``qe.run.files.check_zip``: a deflated record would
expand in memory), then checked for its format and digest (``read_checkpoint``). Loading falls back from a
checkpoint that fails any check to the kept one before it, with a warning naming the file and why. A live
run holds ``run.lock`` (an OS lock, released however the process ends), so a second run in the same
directory is refused and a killed run's lock is taken over.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import math
import os
import shutil
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from .files import UnsafeFile, check_zip

METRICS = "metrics.jsonl"
CHECKPOINT = "checkpoint.pt"
LOCK = "run.lock"
GEOMETRY = "geometry.json"  # what the task draws on its plots (``Task.geometry``), as plain data
FORMAT = 5  # of the checkpoint: a checkpoint of another format is refused, naming the one it holds
DIGEST = "digest"  # the checkpoint's key holding ``state_digest`` of the rest of it


class CheckpointError(ValueError):
    """A checkpoint file that is not read: not a checkpoint, damaged (its digest differs) or of another
    format. The message names the file and why."""


class CheckpointFormat(CheckpointError):
    """A checkpoint of another format than ``FORMAT``: intact, but written by another version."""


def check_format(state: dict) -> None:
    """Refuse a checkpoint of another format than ``FORMAT`` (``CheckpointFormat``, a ``ValueError``).

    Args:
        state: the checkpoint's state, as ``torch.load`` gives it (format 1 held no ``format`` key).
    """
    held = state.get("format", 1)
    if held == FORMAT and type(held) is int:
        return
    if type(held) is not int:
        raise CheckpointFormat(
            f"the checkpoint's format is {held!r}, not one this framework writes; it reads format {FORMAT}"
        )
    which = "an earlier" if held < FORMAT else "a later"
    raise CheckpointFormat(
        f"the checkpoint is of format {held}, written by {which} version of this framework; this one "
        f"reads format {FORMAT}"
    )


# The digest's walk is part of the format: a change to it changes every digest, so FORMAT goes up with it.
_SCALARS = {float: "f", int: "i", str: "s", bool: "b", type(None): "n"}  # a tag each; repr delimits itself


def _walk(value, text: list[str], tensors: list[torch.Tensor]) -> None:
    """``value`` as canonical text (each item tagged with its kind, containers with their length) and its
    tensors in order, their dtype and shape in the text: no two different states give the same stream."""
    tag = _SCALARS.get(type(value))
    if tag is not None:  # the common case first: a metrics row is some 40 of them
        text.append(f"{tag}{value!r},")
    elif isinstance(value, torch.Tensor):
        text.append(f"T{value.dtype}{tuple(value.shape)},")
        tensors.append(value)
    elif isinstance(value, dict):
        text.append(f"D{len(value)}{{")
        for key in sorted(value, key=repr):
            item, key_tag = value[key], _SCALARS.get(type(key))
            item_tag = _SCALARS.get(type(item))
            if key_tag is not None and item_tag is not None:  # as _walk would, without two calls
                text.append(f"{key_tag}{key!r},{item_tag}{item!r},")
            else:
                _walk(key, text, tensors)
                _walk(item, text, tensors)
    elif isinstance(value, list | tuple):  # (a subclass, torch.Size, by its name)
        kind = {list: "L", tuple: "U"}.get(type(value)) or f"U{type(value).__qualname__}:"
        text.append(f"{kind}{len(value)}[")
        for item in value:
            item_tag = _SCALARS.get(type(item))
            if item_tag is not None:
                text.append(f"{item_tag}{item!r},")
            else:
                _walk(item, text, tensors)
    elif isinstance(value, set | frozenset):
        text.append(f"S{len(value)}[")
        for item in sorted(value, key=repr):
            _walk(item, text, tensors)
    else:  # another type torch.load admits (a dtype, bytes, a subclass of float): its name and repr
        item = f"{type(value).__module__}.{type(value).__qualname__}:{value!r}"
        text.append(f"V{len(item)}:{item},")


def _tensor_bytes(value: torch.Tensor):
    """A tensor's elements as contiguous CPU bytes (conjugate and negative views resolved)."""
    t = value.detach().cpu().resolve_conj().resolve_neg().contiguous()
    return t.as_strided((t.numel(),), (1,)).view(torch.uint8).numpy()  # one row: a size-1 dim has any stride


def state_digest(state: dict) -> str:
    """The sha256 of a checkpoint's state (its ``digest`` key left out): dict keys in order of their
    repr, plain values by their type and repr, lists and tuples in order, then each tensor's contiguous
    CPU bytes (its dtype and shape among the text). Equal states give equal digests, and a changed tensor
    byte or value a different one.

    Args:
        state: the checkpoint's state (a dict of tensors and plain containers and values).

    Returns:
        ``"sha256:"`` and the hex digest.
    """
    text: list[str] = []
    tensors: list[torch.Tensor] = []
    _walk({k: v for k, v in state.items() if k != DIGEST}, text, tensors)
    h = hashlib.sha256("".join(text).encode())
    for tensor in tensors:
        if tensor.numel():
            h.update(_tensor_bytes(tensor))
    return f"sha256:{h.hexdigest()}"


def read_checkpoint(path: Path) -> dict:
    """One checkpoint file's state, checked: a bounded regular file (not a link) of stored zip records
    (``check_zip``), read by ``torch.load`` with tensors and plain containers only, of this ``FORMAT``, and
    whose digest matches its state. A checkpoint of another format is a ``CheckpointFormat``; any other
    refusal an ``UnsafeFile`` or ``CheckpointError`` (both ``ValueError``), in one line naming the file.

    Args:
        path: the checkpoint file (``checkpoint.pt`` or a kept ``checkpoints/gen_NNNNN.pt``).

    Returns:
        The state, without changes (its ``digest`` key included).

    Raises:
        CheckpointFormat: a checkpoint of another format.
        CheckpointError: not a checkpoint, or damaged.
        UnsafeFile: not a bounded regular file of stored zip records.
    """
    check_zip(path, "checkpoint")
    try:
        state = torch.load(path, weights_only=True)
    except Exception as err:  # noqa: BLE001  (torch's reader and unpickler raise many kinds)
        first = str(err).strip().splitlines()[0] if str(err).strip() else ""
        raise CheckpointError(
            f"{path} cannot be read as a checkpoint ({type(err).__name__}: {first})"
        ) from None
    if not isinstance(state, dict):
        raise CheckpointError(f"{path} holds a {type(state).__name__}, not a checkpoint's state (a dict)")
    try:
        check_format(state)
    except CheckpointFormat as err:
        raise CheckpointFormat(f"{path}: {err}") from None
    held = state.get(DIGEST)
    if not isinstance(held, str):
        raise CheckpointError(f"{path} holds no digest of its state, so it cannot be checked")
    if held != state_digest(state):
        raise CheckpointError(f"{path} is damaged: its state does not match the digest written with it")
    return state


class DirectoryInUse(RuntimeError):
    """Another live process holds the run directory's lock.

    Args:
        directory: the run directory.
        pid: the process id the lock file names ("unknown" where it names none).
    """

    def __init__(self, directory: Path, pid: str) -> None:
        self.directory, self.pid = directory, pid
        super().__init__(f"{directory} is in use by a live run (pid {pid})")


class RunLock:
    """The run directory's lock, held until ``release`` or the end of the process.

    Args:
        path: the lock file (``run.lock`` in the run directory), made if missing.

    Raises:
        DirectoryInUse: a live process holds the lock.
        OutputError: the lock file cannot be opened or written.
    """

    def __init__(self, path: Path) -> None:
        try:
            self.file = open(path, "a+")  # noqa: SIM115 (held open: the OS lock lives as long as the file)
        except OSError as err:
            raise output_error(path, err) from err
        try:
            fcntl.flock(self.file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.file.seek(0)
            pid = self.file.read().strip() or "unknown"
            self.file.close()
            raise DirectoryInUse(path.parent, pid) from None
        try:
            self.file.seek(0)
            self.file.truncate()
            self.file.write(f"{os.getpid()}\n")
            self.file.flush()
        except OSError as err:  # a disk already full: one line, as a full disk during the run is
            with contextlib.suppress(OSError):
                self.release()
            raise output_error(path, err) from err

    def release(self) -> None:
        """Releases the lock and closes the file; a second call does nothing."""
        if not self.file.closed:
            fcntl.flock(self.file.fileno(), fcntl.LOCK_UN)
            self.file.close()


def finite_or_null(value):
    """A metrics value as strict JSON: a non-finite float (NaN, ±inf: a fitness of ±1e308 overflows its
    mean) becomes null, which ``read_rows`` reads back as NaN.

    Args:
        value (Any): a row's value: a scalar, or a dict, list or tuple of them.

    Returns:
        (Any): The value with each non-finite float replaced by None (tuples become lists).
    """
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite_or_null(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite_or_null(v) for v in value]
    return value


def metrics_line(row: dict) -> str:
    """One row of metrics.jsonl: ``row`` as strict JSON (``finite_or_null``), ended by a newline.

    Args:
        row: a metrics row.

    Returns:
        The line.
    """
    return json.dumps(finite_or_null(row), allow_nan=False) + "\n"


def _null_as_nan(value):
    if value is None:
        return math.nan
    if isinstance(value, list):
        return [_null_as_nan(v) for v in value]
    return value


def read_rows(path: Path) -> tuple[list[dict], list[int]]:
    """The metrics rows of a metrics.jsonl, and the numbers (from 1) of the lines that are not a JSON
    object, left out: a last line cut short by a kill, or a damaged one. null values read as NaN.

    Args:
        path: the metrics.jsonl; a missing one holds no rows.

    Returns:
        (rows, numbers of the lines left out).
    """
    return parse_rows(path.read_text(errors="replace")) if path.exists() else ([], [])


def parse_rows(text: str, usable: Callable[[dict], bool] = lambda row: True) -> tuple[list[dict], list[int]]:
    """``read_rows`` of a metrics.jsonl's text; a JSON object that ``usable`` refuses is left out too.

    Args:
        text: a metrics.jsonl's text.
        usable: whether a row is kept.

    Returns:
        (rows, numbers of the lines left out).
    """
    rows, skipped = [], []
    for number, line in enumerate(text.split("\n"), start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            row = None
        if isinstance(row, dict) and usable(row := {k: _null_as_nan(v) for k, v in row.items()}):
            rows.append(row)
        else:
            skipped.append(number)
    return rows, skipped


class OutputError(RuntimeError):
    """A run output could not be written (a full disk, a read-only one); the message says which and why."""


FULL = (errno.ENOSPC, errno.EDQUOT)
NEARLY_FULL = 1 << 20  # bytes free below which a failed write is put down to a full disk


def output_error(path: Path, err: BaseException) -> OutputError:
    """``err``, raised while writing ``path``, in words: a full disk is named as one even where the
    writer hides it (torch's zip writer reports "unexpected pos").

    Args:
        path: the file being written.
        err: what the write raised.

    Returns:
        The ``OutputError``, for the caller to raise.
    """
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


def atomic_write(path: Path, write) -> None:
    """Write through ``write(tmp_path)`` then rename, so a reader never sees a partial file. A write
    that fails (or is interrupted) removes its temporary file and leaves ``path`` as it was; an OS fault
    is an ``OutputError`` naming the file.

    Args:
        path: the file.
        write (Callable[[Path], object]): writes the file's content to the path it is given.

    Raises:
        OutputError: the write or the rename failed with an OS fault.
    """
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
    """Everything a run writes, relative to its (Hydra) run directory.

    Args:
        run_dir: the run directory, made if missing.
        keep_checkpoints: how many past checkpoints ``save_checkpoint`` keeps (the run's
            ``output.keep_checkpoints``); None for a reader, which saves none.
    """

    def __init__(self, run_dir: str | Path, keep_checkpoints: int | None = None) -> None:
        self.dir = Path(run_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.population_dir = self.dir / "population"
        self.metrics_path = self.dir / METRICS
        self.checkpoint_path = self.dir / CHECKPOINT
        self.checkpoints_dir = self.dir / "checkpoints"
        self.keep_checkpoints = keep_checkpoints or 0
        self.loaded_from: Path | None = None  # the file ``load_checkpoint`` read
        self.refused: list[str] = []  # why ``load_checkpoint`` skipped each checkpoint it did not read

    def lock(self) -> RunLock:
        """Take the directory for this process (``DirectoryInUse`` if a live run holds it).

        Returns:
            The held lock.

        Raises:
            DirectoryInUse: a live run holds it.
        """
        return RunLock(self.dir / LOCK)

    def holds_metrics(self) -> bool:
        """Whether metrics.jsonl exists and is not empty.

        Returns:
            True where a row may have been written.
        """
        return self.metrics_path.exists() and self.metrics_path.stat().st_size > 0

    def append_metrics(self, row: dict) -> None:
        """One row appended to metrics.jsonl and synced to disk.

        Args:
            row: the generation's metrics row.

        Raises:
            OutputError: the write failed (a full disk).
        """
        try:
            with open(self.metrics_path, "a") as f:
                f.write(metrics_line(row))
                f.flush()
                os.fsync(f.fileno())
        except OSError as err:  # a line cut short is left out on reading, and rewritten on resume
            raise output_error(self.metrics_path, err) from err

    def read_metrics(self) -> list[dict]:
        """The rows written so far; a last line cut short (a kill while appending) is left out.

        Returns:
            The rows, in file order.
        """
        return read_rows(self.metrics_path)[0]

    def write_metrics(self, rows: list[dict]) -> None:
        """metrics.jsonl holding exactly ``rows`` (on resume: the rows the checkpoint covers).

        Args:
            rows: the rows, in order.
        """
        atomic_write(self.metrics_path, lambda p: p.write_text("".join(map(metrics_line, rows))))

    def save_population(self, generation: int, arrays: dict[str, torch.Tensor]) -> Path:
        """A population snapshot, ``population/gen_NNNNN.npz``.

        Args:
            generation: the generation's number.
            arrays: the snapshot's tensors, by name.

        Returns:
            The file's path.
        """
        self.population_dir.mkdir(exist_ok=True)
        path = self.population_dir / f"gen_{generation:05d}.npz"
        data = {k: v.detach().cpu().numpy() for k, v in arrays.items()}

        def write(tmp: Path) -> None:
            with open(tmp, "wb") as f:
                np.savez(f, **data)

        atomic_write(path, write)
        return path

    def save_geometry(self, geometry: dict | None) -> None:
        """The task's geometry, for the run's figures and for reading the run later.

        Args:
            geometry: the task's geometry (``Task.geometry``); None writes nothing.
        """
        if geometry is not None:
            atomic_write(self.dir / GEOMETRY, lambda p: p.write_text(json.dumps(geometry)))

    def save_checkpoint(self, state: dict) -> None:
        """checkpoint.pt (atomically), with the digest of ``state`` in the same file (``state_digest``),
        also kept as ``checkpoints/gen_NNNNN.pt`` with the last few.

        Args:
            state: what the run's parts hold (``Trainer.state_dict``); not changed.
        """
        signed = {**state, DIGEST: state_digest(state)}
        atomic_write(self.checkpoint_path, lambda p: torch.save(signed, p))
        if self.keep_checkpoints < 1:
            return
        self.checkpoints_dir.mkdir(exist_ok=True)
        kept = self.checkpoints_dir / f"gen_{state['generation']:05d}.pt"
        atomic_write(kept, lambda tmp: os.link(self.checkpoint_path, tmp))
        for old in sorted(self.checkpoints_dir.glob("gen_*.pt"))[: -self.keep_checkpoints]:
            old.unlink()

    def has_checkpoint(self) -> bool:
        """Whether the directory holds a checkpoint (``checkpoint.pt`` or a kept one), read or not.

        Returns:
            True where one exists.
        """
        return self.checkpoint_path.exists() or any(self.checkpoints_dir.glob("gen_*.pt"))

    def load_checkpoint(self) -> dict | None:
        """The newest checkpoint that passes ``read_checkpoint`` (checkpoint.pt, else the kept ones, newest
        first; a kept link to a file already tried is not tried again). Each one skipped is a warning line
        on stderr naming it and why, once one is found; with none, nothing is printed and ``refused``
        holds the reasons. A checkpoint of another format raises ``CheckpointFormat``: the kept ones are
        the same run's, so none before it would be read either.

        Returns:
            The state, or None if no checkpoint passes (``loaded_from`` is the file read).
        """
        candidates = [self.checkpoint_path, *sorted(self.checkpoints_dir.glob("gen_*.pt"), reverse=True)]
        self.refused, tried = [], set()
        for path in candidates:
            try:
                st = path.lstat()
            except FileNotFoundError:
                continue
            if (st.st_dev, st.st_ino) in tried:
                continue
            tried.add((st.st_dev, st.st_ino))
            try:
                state = read_checkpoint(path)
            except CheckpointFormat:
                raise
            except (CheckpointError, UnsafeFile) as err:  # the one before may be intact
                self.refused.append(str(err))
                continue
            for reason in self.refused:
                print(f"warning: {reason}; reading {path} instead", file=sys.stderr)
            self.loaded_from = path
            return state
        return None
