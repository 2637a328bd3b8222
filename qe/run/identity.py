"""What defines a run, so that a run directory holds one run.

A run's identity is its resolved config minus what may change when it is continued (``RESUMABLE``): how
long it runs, where and how fast it runs, and what it reports. Everything else (seed, method, task,
population, σ, noise table, optimizer, observation statistics, ...) decides its results, and a resume
that differs in any of it would mix two runs in one directory.

Beside the config, the code decides the results too: ``code_identity`` is the version and a digest of the
sources this process runs, which the ranks of a group compare at start-up and a resume compares with the
checkpoint's.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from qe import __version__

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
    "objective.label",
    "objective.color",
    "output",
    "env.task.batch_size",
    "env.task.auto_sizes",
    "env.task.calibration_steps",
    "env.task.calibration_rounds",
    "env.task.calibration_tolerance",
)


# What the ranks of one process group must agree on beside the identity: every rank runs the same loop.
SHARED_BY_RANKS = ("generations",)


def flatten(node: Any, prefix: str = "") -> dict[str, Any]:
    """{"a.b.c": value} for every leaf of nested dicts (lists are leaves).

    Args:
        node: A plain value; a dict is walked.
        prefix: The key of ``node`` itself.

    Returns:
        {dotted key: leaf value}.
    """
    if not isinstance(node, dict):
        return {prefix: node}
    out: dict[str, Any] = {}
    for key, value in node.items():
        out.update(flatten(value, f"{prefix}.{key}" if prefix else str(key)))
    return out


def resumable(key: str) -> bool:
    """Whether ``key`` is one a resume may change (``RESUMABLE``, or below one of them).

    Args:
        key: A dotted key of the config.

    Returns:
        True for a resumable key.
    """
    return any(key == r or key.startswith(r + ".") for r in RESUMABLE)


def references(cfg: DictConfig) -> list[str]:
    """The keys whose value is another key's, by interpolation (``strategy.population: ${population}``):
    each is that key's value again, so the identity names only the key it refers to.

    Args:
        cfg: The composed config, unresolved.

    Returns:
        The dotted keys.
    """
    return [k for k, v in flatten(OmegaConf.to_container(cfg, resolve=False)).items() if is_reference(v)]


def is_reference(value: Any) -> bool:
    """Whether a config value is an interpolation of another key (``${population}``, ``${..seed}``).

    Args:
        value: A leaf of the unresolved config.

    Returns:
        True for such a reference.
    """
    return isinstance(value, str) and re.fullmatch(r"\$\{\.*[\w.]+\}", value) is not None


def run_identity(cfg: DictConfig) -> dict[str, Any]:
    """The resolved config's leaves that define the run, as {dotted key: value} (references to other
    keys left out: the key they refer to is there).

    Args:
        cfg: The composed config.

    Returns:
        {dotted key: value}, sorted by key.
    """
    leaves = flatten(OmegaConf.to_container(cfg, resolve=True))
    refs = references(cfg)
    kept = {k: v for k, v in leaves.items() if not any(k == r or k.startswith(r + ".") for r in refs)}
    return {k: v for k, v in sorted(kept.items()) if not resumable(k)}


def rank_identity(cfg: DictConfig) -> dict[str, Any]:
    """What every rank of a run must hold alike: the identity and ``SHARED_BY_RANKS``.

    Args:
        cfg: The composed config.

    Returns:
        {dotted key: value}.
    """
    return {**run_identity(cfg), **{k: OmegaConf.select(cfg, k) for k in SHARED_BY_RANKS}}


# The packages whose sources are a run's code: qe, with qe.objectives and qe.envs inside it (in a checkout,
# links to the top-level objectives/ and envs/, followed). conf/'s YAML is left out: what it sets reaches the
# run as its config, which ``run_identity`` compares already.
CODE_PACKAGES = ("qe",)
DISTRIBUTION = "qe-es"  # the name the version is published under (pyproject.toml)
SOURCE_DIGEST_CHARS = 12  # hex digits of the sources' sha256 that the identity keeps


def sources_digest(roots: Iterable[Path]) -> str:
    """A short sha256 over the Python sources under the package directories ``roots``: each importable
    ``.py`` file's path relative to its package's parent and its bytes, in order of path. Files Python
    would not import (a name that is no identifier, as an editor's ``.#name.py``) are left out.

    Args:
        roots: Package directories (``.../qe``); their parents are where the paths start from.

    Returns:
        The digest's first ``SOURCE_DIGEST_CHARS`` hex digits.
    """
    files = {}
    for root in roots:
        for folder, _, names in os.walk(root, followlinks=True):  # qe/objectives, qe/envs: links, followed
            for name in names:
                path = Path(folder) / name
                rel = path.relative_to(root.parent)
                if (
                    path.suffix == ".py"
                    and path.is_file()
                    and all(part.isidentifier() for part in (*rel.parts[:-1], rel.stem))
                ):
                    files[rel.as_posix()] = path
    digest = hashlib.sha256()
    for rel in sorted(files):
        data = files[rel].read_bytes()
        digest.update(f"{rel}\0{len(data)}\0".encode())
        digest.update(data)
    return digest.hexdigest()[:SOURCE_DIGEST_CHARS]


@functools.cache
def code_identity() -> dict[str, str]:
    """The code this process runs: ``{"version": qe.__version__, "sources": ...}``, the sources being
    ``sources_digest`` of ``CODE_PACKAGES`` where this process imports them from. Computed once per
    process (the first call, at the run's start). Two checkouts that differ in any line of those
    packages, a docstring included, differ here.

    Returns:
        The version and the sources' digest, as the checkpoint keeps them (``Trainer.state_dict``).
    """
    roots = []
    for name in CODE_PACKAGES:
        spec = importlib.util.find_spec(name)
        roots += [Path(p) for p in (spec.submodule_search_locations or [])] if spec is not None else []
    return {"version": __version__, "sources": sources_digest(roots)}


def code_words(code: dict[str, Any]) -> str:
    """A ``code_identity`` in words: "qe-es 0.2.0, sources 1a2b3c4d5e6f".

    Args:
        code: A ``code_identity``, or what a checkpoint records of one (``code_of``): a key it lacks
            reads "unrecorded".

    Returns:
        The phrase.
    """
    version, sources = code.get("version") or "unrecorded", code.get("sources") or "unrecorded"
    return f"{DISTRIBUTION} {version}, sources {sources}"


def code_of(state: dict[str, Any]) -> dict[str, Any]:
    """The ``code_identity`` that a checkpoint records.

    Args:
        state: A checkpoint (``Trainer.state_dict``).

    Returns:
        Its ``version`` and ``sources``, those it has.
    """
    return {key: state[key] for key in ("version", "sources") if key in state}


def code_mismatch(codes: list[dict[str, Any]]) -> str | None:
    """The first rank whose ``code_identity`` differs from rank 0's, in words, or None.

    Args:
        codes: Every rank's ``code_identity``, in rank order.

    Returns:
        The refusal's line, naming both ranks' code, or None where every rank runs rank 0's.
    """
    for rank, theirs in enumerate(codes[1:], start=1):
        if theirs != codes[0]:
            return (
                f"rank {rank} runs other code ({code_words(codes[0])} on rank 0; {code_words(theirs)} on "
                f"rank {rank}): install the same checkout on every node"
            )
    return None


def rank_mismatch(identities: list[dict[str, Any]]) -> str | None:
    """The first rank whose ``rank_identity`` differs from rank 0's, in words, or None.

    Args:
        identities: Every rank's ``rank_identity``, in rank order.

    Returns:
        The refusal's line, naming the differing keys, or None where every rank holds rank 0's.
    """
    for rank, theirs in enumerate(identities[1:], start=1):
        differ = differences(identities[0], theirs, sides=("on rank 0", f"on rank {rank}"))
        if differ:
            return (
                f"the ranks were started with different configs ({'; '.join(differ)}): start every node "
                "with the same config and overrides"
            )
    return None


class _Unset:
    def __repr__(self) -> str:
        return "unset"


UNSET = _Unset()

# How many differences the refusal names before it counts the rest, and how long a value's repr may be:
# another env or objective differs in dozens of leaves, and the refusal is one line.
NAMED_DIFFERENCES = 6
VALUE_CHARS = 40


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= VALUE_CHARS else text[: VALUE_CHARS - 3] + "..."


def _subtree(leaves: dict[str, Any], key: str) -> dict[str, Any] | _Unset:
    """The leaves under ``key`` as one nested value, or UNSET where there are none."""
    nested: dict[str, Any] = {}
    for k, v in leaves.items():
        if k.startswith(key + "."):
            *groups, leaf = k[len(key) + 1 :].split(".")
            node = nested
            for group in groups:
                node = node.setdefault(group, {})
            node[leaf] = v
    return nested or UNSET


def _value(leaves: dict[str, Any], key: str) -> Any:
    """``key``'s leaf, else the group under it, else UNSET."""
    return leaves[key] if key in leaves else _subtree(leaves, key)


def _group_key(key: str, leaves: dict[str, Any]) -> str:
    """Where a key that ``leaves`` lack is reported: the shortest dotted prefix of ``key`` under which
    ``leaves`` hold nothing, or ``key`` itself where they hold a group under it."""
    parts = key.split(".")
    prefixes = (".".join(parts[:i]) for i in range(1, len(parts) + 1))
    return next((p for p in prefixes if _value(leaves, p) is UNSET), key)


def differences(
    theirs: dict[str, Any],
    ours: dict[str, Any],
    named: int = NAMED_DIFFERENCES,
    sides: tuple[str, str] = ("there", "here"),
) -> list[str]:
    """One phrase per differing key ("population 100 there, 200 here", ``sides`` naming the two), the
    first ``named`` of them and a count of the rest. A group that one side lacks, or holds as one leaf
    (``trap: null`` against a trap's fields), is one difference, named at the group's key.

    Args:
        theirs: One side's {dotted key: value}.
        ours: The other side's.
        named: How many differences to name.
        sides: The words for the two sides, in that order.

    Returns:
        The phrases, in order of key; empty where the two agree.
    """
    phrases: list[str] = []
    covered = None
    for key in sorted(set(theirs) | set(ours)):
        if covered is not None and key.startswith(covered + "."):
            continue
        if (key in theirs) != (key in ours):
            covered = key = _group_key(key, ours if key in theirs else theirs)
        a, b = _value(theirs, key), _value(ours, key)
        if a != b:
            phrases.append(f"{key} {_short(a)} {sides[0]}, {_short(b)} {sides[1]}")
    if len(phrases) > named:
        phrases[named:] = [f"and {len(phrases) - named} more keys"]
    return phrases
