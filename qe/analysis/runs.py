"""Finished (or stopped) runs read back from their directories, as plain values only.

A run is a directory with a ``metrics.jsonl`` beside Hydra's ``.hydra/config.yaml``. Its method, task,
seed and any swept key are read from that config without resolving anything but references to its own
keys (a ``${oc.env:...}`` or another resolver is left as written), and nothing it names is built here.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from qe.run.outputs import METRICS, read_geometry, read_rows

REFERENCE = re.compile(r"\$\{([\w.]+)\}")
#: keys added to a part's config after runs were made without them: (the part's dotted key, its
#: ``_target_``, the key, the value that gives what such a run did), filled into an older run's config
ADDED = (
    ("objective.ranker", "qe.algorithm.rankers.NSGA2Ranker", "crowding", True),
    ("env.task.make_env", "envs.PointEnv", "diagnostics", True),
)


def plain_value(config: dict, key: str, depth: int = 0) -> Any:
    """The value at dotted ``key`` of a config read without resolving it: a reference to another key
    (``${population}``) is followed, anything else with ``${`` is returned as written."""
    node: Any = config
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    found = REFERENCE.fullmatch(node) if isinstance(node, str) else None
    if found is not None and depth < 8:
        return plain_value(config, found.group(1), depth + 1)
    return node


@dataclass
class Run:
    """One run: its directory, its config (plain, unresolved), its metrics rows."""

    path: Path
    config: dict
    rows: list[dict]
    seed: int = field(init=False)
    method: str = field(init=False)
    label: str = field(init=False)
    color: str | None = field(init=False)
    task: str = field(init=False)

    def __post_init__(self) -> None:
        self.seed = int(self.value("seed"))
        self.method = str(self.value("objective.name"))
        self.label = str(self.value("objective.label") or self.method)
        self.color = self.value("objective.color")
        self.task = str(self.value("env.name"))

    def value(self, key: str) -> Any:
        return plain_value(self.config, key)

    @property
    def final(self) -> dict:
        return self.rows[-1]

    @property
    def generations(self) -> int:
        return int(self.final["generation"]) + 1

    def outcomes(self) -> list[str]:
        """The per-episode flags this run's task reported, by name (``escaped`` for ``escaped_frac``)."""
        return [k[: -len("_frac")] for k in self.final if k.endswith("_frac")]

    def geometry(self) -> dict | None:
        return read_geometry(self.path)

    def populations(self) -> list[tuple[int, dict[str, np.ndarray]]]:
        """Every saved population snapshot, (generation, arrays), in generation order."""
        out = []
        for snap in sorted((self.path / "population").glob("gen_*.npz")):
            with np.load(snap) as data:
                out.append((int(snap.stem.split("_")[1]), {k: data[k] for k in data.files}))
        return out

    def last_population(self) -> dict[str, np.ndarray] | None:
        snaps = sorted((self.path / "population").glob("gen_*.npz"))
        if not snaps:
            return None
        with np.load(snaps[-1]) as data:
            return {k: data[k] for k in data.files}


def with_added_keys(config: dict) -> dict:
    """``config`` with every key of ``ADDED`` that its part lacks, so that a run made before the key
    existed is rebuilt as it ran."""
    for part_key, target, key, value in ADDED:
        node = plain_value(config, part_key)
        if isinstance(node, dict) and node.get("_target_") == target:
            node.setdefault(key, value)
    return config


class NoRuns(ValueError):
    """No run directory under the directories given."""

    def __init__(self, dirs: list[Path]) -> None:
        names = ", ".join(map(str, dirs))
        super().__init__(f"no runs (a metrics.jsonl beside .hydra/config.yaml) under {names}")


def natural(path: Path) -> list:
    """A sort key that puts ``2_es`` before ``10_es`` (a sweep's job numbers in order)."""
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(path))]


def find_runs(dirs: list[Path]) -> list[Run]:
    """Every run under ``dirs``, in the order of the directories given and, within each, of the sweep's
    job numbers. A line of metrics.jsonl that is not a row (cut short by a kill, or damaged) is left out,
    and named on stderr."""
    runs, seen = [], set()
    for d in dirs:
        for metrics in sorted(Path(d).rglob(METRICS), key=natural):
            path = metrics.parent
            config = path / ".hydra" / "config.yaml"
            if path in seen or not config.exists():
                continue
            seen.add(path)
            rows, skipped = read_rows(metrics)
            if skipped:
                lines = ", ".join(map(str, skipped))
                print(f"warning: {metrics}: left out line {lines} (not a metrics row: cut short or damaged)",
                      file=sys.stderr)  # fmt: skip
            if rows:
                raw = OmegaConf.to_container(OmegaConf.load(config), resolve=False)
                runs.append(Run(path, with_added_keys(raw), rows))
    return runs


def in_order(runs: list[Run], key) -> list:
    """The distinct ``key(run)`` values in the order the runs first show them."""
    return list(dict.fromkeys(key(r) for r in runs))
