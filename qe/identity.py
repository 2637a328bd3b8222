"""What defines a run, so that a run directory holds one run.

A run's identity is its resolved config minus what may change when it is continued (``RESUMABLE``): how
long it runs, where and how fast it runs, and what it reports. Everything else (seed, method, task,
population, σ, noise table, optimizer, observation statistics, ...) decides its results, and a resume
that differs in any of it would mix two runs in one directory.
"""

from __future__ import annotations

from typing import Any

from omegaconf import DictConfig, OmegaConf

# Keys (dotted prefixes) that a resume may change: none of them changes a generation's results
# (env.task.batch_size sets how many env slots a process steps at once, and auto_sizes and the
# calibration_* keys how "auto" picks it: the speed only, bit for bit).
RESUMABLE = (
    "generations",
    "workers",
    "worker_timeout_s",
    "progress",
    "resume",
    "logger",
    "output",
    "env.task.batch_size",
    "env.task.auto_sizes",
    "env.task.calibration_steps",
    "env.task.calibration_rounds",
    "env.task.calibration_tolerance",
)


def flatten(node: Any, prefix: str = "") -> dict[str, Any]:
    """{"a.b.c": value} for every leaf of nested dicts (lists are leaves)."""
    if not isinstance(node, dict):
        return {prefix: node}
    out: dict[str, Any] = {}
    for key, value in node.items():
        out.update(flatten(value, f"{prefix}.{key}" if prefix else str(key)))
    return out


def resumable(key: str) -> bool:
    return any(key == r or key.startswith(r + ".") for r in RESUMABLE)


def run_identity(cfg: DictConfig) -> dict[str, Any]:
    """The resolved config's leaves that define the run, as {dotted key: value}."""
    leaves = flatten(OmegaConf.to_container(cfg, resolve=True))
    return {k: v for k, v in sorted(leaves.items()) if not resumable(k)}


class _Unset:
    def __repr__(self) -> str:
        return "unset"


UNSET = _Unset()


def differences(theirs: dict[str, Any], ours: dict[str, Any]) -> list[str]:
    """One phrase per key whose value differs: "population 100 there, 200 here"."""
    keys = sorted(set(theirs) | set(ours))
    return [
        f"{key} {theirs.get(key, UNSET)!r} there, {ours.get(key, UNSET)!r} here"
        for key in keys
        if theirs.get(key, UNSET) != ours.get(key, UNSET)
    ]
