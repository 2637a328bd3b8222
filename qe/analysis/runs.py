"""Finished (or stopped) runs read back from their directories, as plain values only.

A run is a directory with a ``metrics.jsonl`` beside Hydra's ``.hydra/config.yaml``. Its method, task,
seed and any swept key are read from that config without resolving anything but references to its own
keys (a ``${oc.env:...}`` or another resolver is left as written), and nothing it names is built here.
A run directory may come from elsewhere, so each of its files is read as untrusted data
(``qe.run.files``: regular files only, never through a link, of bounded size, a config without YAML
aliases, snapshots with stored records) and each value the readers use is checked: a value of the wrong
kind is a one-line ``BadRun`` naming the file and the key, and a metrics line that is not a row is left
out and named, as a line cut short by a kill is.
"""

from __future__ import annotations

import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from qe.run.files import check_zip, read_text, read_yaml, safe_name
from qe.run.outputs import GEOMETRY, METRICS, parse_rows

REFERENCE = re.compile(r"\$\{([\w.]+)\}")
#: keys added to a part's config after runs were made without them: (the part's dotted key, its
#: ``_target_``, the key, the value that gives what such a run did), filled into an older run's config
ADDED = (
    ("objective.ranker", "qe.algorithm.rankers.NSGA2Ranker", "crowding", True),
    ("env.task.make_env", "qe.envs.PointEnv", "diagnostics", True),
)


def plain_value(config: dict, key: str, depth: int = 0) -> Any:
    """The value at dotted ``key`` of a config read without resolving it: a reference to another key
    (``${population}``) is followed, anything else with ``${`` is returned as written.

    Args:
        config: a run's plain config, unresolved.
        key: a dotted key (``env.task.make_env.trap.width``).
        depth: how many references were followed so far (at most 8 are).

    Returns:
        The value; None where the config lacks the key.
    """
    node: Any = config
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    found = REFERENCE.fullmatch(node) if isinstance(node, str) else None
    if found is not None and depth < 8:
        return plain_value(config, found.group(1), depth + 1)
    return node


class BadRun(ValueError):
    """A run directory's file that cannot be read as a run; the message names the file, the key and
    what is wrong."""


#: the metrics a reader uses as numbers; a row whose value for one of them (or for an outcome's
#: ``<name>_frac``) is not a number is left out as damaged
NUMERIC = ("fitness_mean", "evolvability", "env_steps", "coverage", "qd_score", "best_fitness")
SNAPSHOT = re.compile(r"gen_(\d+)\.npz")
MAX_BOXES = 10_000


def is_number(value: Any) -> bool:
    """Whether ``value`` is an int or a float, not a bool.

    Args:
        value: any value.

    Returns:
        True for a number.
    """
    return isinstance(value, int | float) and not isinstance(value, bool)


def usable_row(row: dict) -> bool:
    """Whether a metrics row holds what the readers use: an integer ``generation`` and numbers for
    ``NUMERIC`` and every ``*_frac`` it has.

    Args:
        row: a metrics row, as parsed.

    Returns:
        True for a usable row.
    """
    generation = row.get("generation")
    if not (isinstance(generation, int) and not isinstance(generation, bool) and generation >= 0):
        return False
    if not is_number(row.get("fitness_mean")):
        return False
    return all(is_number(v) for k, v in row.items() if k in NUMERIC or k.endswith("_frac"))


def config_text(value: Any, key: str, path: Path) -> str:
    """A config value read as a name: a string or a number, refused (``BadRun``) otherwise.

    Args:
        value: the config's value.
        key: its dotted key, for the message.
        path: the config file, for the message.

    Returns:
        ``str(value)``.

    Raises:
        BadRun: another kind of value.
    """
    if value is None or isinstance(value, str) or is_number(value):
        return str(value)
    raise BadRun(f"{path}: {key} is a {type(value).__name__}; a run's {key} is a name")


def checked_geometry(data: Any, path: Path) -> dict:
    """A geometry file's content (``Task.geometry``), refused (``BadRun``) unless its boxes are rows of
    four finite numbers and its start and goal two.

    Args:
        data: the file's parsed JSON.
        path: the file, for the message.

    Returns:
        ``{"boxes": [[x_lo, x_hi, y_lo, y_hi], ...], "start": [x, y], "goal": [x, y]}``, those present, as
            floats.

    Raises:
        BadRun: not a mapping, a value of the wrong form, or more than ``MAX_BOXES`` boxes.
    """

    def numbers(value: Any, key: str, count: int | None) -> list[float]:
        flat = value if isinstance(value, list) else None
        if flat is not None and flat and isinstance(flat[0], list):
            flat = [v for row in flat if isinstance(row, list) for v in row] if all(
                isinstance(row, list) and len(row) == 4 for row in flat
            ) else None  # fmt: skip
        ok = flat is not None and all(is_number(v) and math.isfinite(v) for v in flat)
        if not ok or (count is not None and len(flat) != count) or (count is None and len(flat) % 4):
            raise BadRun(f"{path}: {key} is not {'rows of 4' if count is None else count} finite numbers")
        return [float(v) for v in flat]

    if not isinstance(data, dict):
        raise BadRun(f"{path} does not hold a mapping")
    out: dict[str, Any] = {}
    if "boxes" in data:
        boxes = numbers(data["boxes"], "boxes", None)
        if len(boxes) > 4 * MAX_BOXES:
            raise BadRun(f"{path}: {len(boxes) // 4} boxes; a run's geometry is read up to {MAX_BOXES}")
        out["boxes"] = [boxes[i : i + 4] for i in range(0, len(boxes), 4)]
    for key in ("start", "goal"):
        if key in data:
            out[key] = numbers(data[key], key, 2)
    return out


def read_snapshot(path: Path) -> dict[str, np.ndarray]:
    """A population snapshot (``population/gen_NNNNN.npz``, ``qe.run.trainer.snapshot``), its arrays
    checked: numbers or booleans only (no pickled objects), one row per offspring in each but the
    ``center``, and ``bc`` with one row of BC values each.

    Args:
        path: the snapshot file.

    Returns:
        {name: array}.

    Raises:
        BadRun: not a readable snapshot, or an array of the wrong kind or length.
        UnsafeFile: not a bounded regular file of stored zip records.
    """
    check_zip(path, "population")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (ValueError, OSError, EOFError) as err:
        raise BadRun(f"{path} is not a readable snapshot: {str(err).splitlines()[0]}") from None
    bc = arrays.get("bc")
    if bc is None or bc.ndim != 2:
        raise BadRun(f"{path}: bc is not a 2-D array (one row of BC values per offspring)")
    for key, values in arrays.items():
        per_offspring = key != "center"  # the centre is the one array of the policy's parameters
        if values.dtype.kind not in "biuf" or values.ndim == 0 or (per_offspring and len(values) != len(bc)):
            raise BadRun(
                f"{path}: {key} ({values.dtype}, shape {values.shape}) is not one number per offspring "
                f"of the snapshot's {len(bc)}"
            )
    return arrays


@dataclass
class Run:
    """One run: its directory, its config (plain, unresolved), its metrics rows. Its method and task
    are names that its figures' file names are made of, so each is refused (``qe.run.files.UnsafeFile``)
    where it would leave the report's folder.

    Args:
        path: the run directory.
        config: its ``.hydra/config.yaml``, plain and unresolved.
        rows: its usable metrics rows, in file order.

    Raises:
        BadRun: a seed that is not an integer, or a method, label or task that is not a name.
        UnsafeFile: a method or task name that would leave the report's folder.
    """

    path: Path
    config: dict
    rows: list[dict]
    seed: int = field(init=False)
    method: str = field(init=False)
    label: str = field(init=False)
    color: str | None = field(init=False)
    task: str = field(init=False)

    def __post_init__(self) -> None:
        config = self.path / ".hydra" / "config.yaml"
        seed = self.value("seed")
        if not (isinstance(seed, int) and not isinstance(seed, bool)):
            raise BadRun(f"{config}: seed={seed!r} is not an integer")
        self.seed = seed
        method = config_text(self.value("objective.name"), "objective.name", config)
        self.method = safe_name(method, "objective.name")
        self.label = config_text(self.value("objective.label") or self.method, "objective.label", config)
        color = self.value("objective.color")
        self.color = color if isinstance(color, str) else None
        self.task = safe_name(config_text(self.value("env.name"), "env.name", config), "env.name")

    def value(self, key: str) -> Any:
        """The value at a dotted key of the run's config (``plain_value``).

        Args:
            key: a dotted key.

        Returns:
            The value; None where the config lacks the key.
        """
        return plain_value(self.config, key)

    @property
    def final(self) -> dict:
        """The last metrics row."""
        return self.rows[-1]

    @property
    def generations(self) -> int:
        """The number of generations run: the last row's ``generation`` + 1."""
        return int(self.final["generation"]) + 1

    def outcomes(self) -> list[str]:
        """The per-episode flags this run's task reported, by name (``escaped`` for ``escaped_frac``).

        Returns:
            The flags' names.

        Raises:
            UnsafeFile: a flag whose name is not a file name.
        """
        found = [k[: -len("_frac")] for k in self.final if k.endswith("_frac")]
        return [safe_name(o, f"the metric {o}_frac in {self.path / METRICS}") for o in found]

    def geometry(self) -> dict | None:
        """What the run's task draws on its figures (its ``geometry.json``), checked; None without one.

        Returns:
            ``checked_geometry`` of the file, or None.

        Raises:
            BadRun: a file that is not JSON or not a geometry.
        """
        path = self.path / GEOMETRY
        if not (path.exists() or path.is_symlink()):
            return None
        try:
            data = json.loads(read_text(path, "geometry"))
        except json.JSONDecodeError as err:
            raise BadRun(f"{path} is not JSON: {err}") from None
        return checked_geometry(data, path)

    def snapshot_paths(self) -> list[tuple[int, Path]]:
        """(generation, path) of every population snapshot, in generation order.

        Returns:
            The snapshots' generations and paths.
        """
        found = ((SNAPSHOT.fullmatch(p.name), p) for p in (self.path / "population").glob("gen_*.npz"))
        return sorted((int(m.group(1)), p) for m, p in found if m)

    def populations(self) -> list[tuple[int, dict[str, np.ndarray]]]:
        """Every saved population snapshot, (generation, arrays), in generation order.

        Returns:
            The snapshots, each read by ``read_snapshot``.
        """
        return [(g, read_snapshot(p)) for g, p in self.snapshot_paths()]

    def last_population(self) -> dict[str, np.ndarray] | None:
        """The last population snapshot, read by ``read_snapshot``.

        Returns:
            {name: array}, or None where the run saved none.
        """
        snaps = self.snapshot_paths()
        return read_snapshot(snaps[-1][1]) if snaps else None


def with_added_keys(config: dict) -> dict:
    """``config`` with every key of ``ADDED`` that its part lacks, so that a run made before the key
    existed is rebuilt as it ran.

    Args:
        config: a run's plain config, changed in place.

    Returns:
        ``config``.
    """
    for part_key, target, key, value in ADDED:
        node = plain_value(config, part_key)
        if isinstance(node, dict) and node.get("_target_") == target:
            node.setdefault(key, value)
    return config


class NoRuns(ValueError):
    """No run directory under the directories given.

    Args:
        dirs: the directories searched.
    """

    def __init__(self, dirs: list[Path]) -> None:
        names = ", ".join(map(str, dirs))
        super().__init__(f"no runs (a metrics.jsonl beside .hydra/config.yaml) under {names}")


def natural(path: Path) -> list:
    """A sort key that puts ``2_es`` before ``10_es`` (a sweep's job numbers in order).

    Args:
        path: a run directory.

    Returns:
        The path's text split into strings and integers.
    """
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(path))]


def find_runs(dirs: list[Path]) -> list[Run]:
    """Every run under ``dirs``, in the order of the directories given and, within each, of the sweep's
    job numbers. A line of metrics.jsonl that is not a row (cut short by a kill, or damaged:
    ``usable_row``) is left out, and named on stderr.

    Args:
        dirs: the directories to search, each walked for ``metrics.jsonl`` files.

    Returns:
        The runs with at least one usable row.

    Raises:
        BadRun: a run's config that is not a mapping, or a run that ``Run`` refuses.
        UnsafeFile: a run's file that is not read (a link, too large, a YAML alias).
    """
    runs, seen = [], set()
    for d in dirs:
        for metrics in sorted(Path(d).rglob(METRICS), key=natural):
            path = metrics.parent
            config = path / ".hydra" / "config.yaml"
            if path in seen:
                continue
            seen.add(path)
            if not config.is_file() and not config.is_symlink():
                continue
            rows, skipped = parse_rows(read_text(metrics, "metrics"), usable_row)
            if skipped:
                lines = ", ".join(map(str, skipped))
                print(f"warning: {metrics}: left out line {lines} (not a metrics row: cut short or damaged)",
                      file=sys.stderr)  # fmt: skip
            if rows:
                raw = OmegaConf.to_container(OmegaConf.create(read_yaml(config)), resolve=False)
                if not isinstance(raw, dict):
                    raise BadRun(f"{config} does not hold a mapping")
                runs.append(Run(path, with_added_keys(raw), rows))
    return runs


def in_order(runs: list[Run], key) -> list:
    """The distinct ``key(run)`` values in the order the runs first show them.

    Args:
        runs: the runs.
        key (Callable[[Run], Any]): what to read of each run.

    Returns:
        The values, each once.
    """
    return list(dict.fromkeys(key(r) for r in runs))
