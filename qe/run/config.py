"""What the config tree (``conf/``) holds, read from its files rather than listed again here: the groups
and their options, the top-level keys, the ``_target_``s of each group, and how a failure to build a node
is put in one line naming the key the user set.
"""

from __future__ import annotations

import importlib
import re
import types
from collections.abc import Iterable, Iterator
from functools import cache
from importlib.resources import files
from pathlib import Path
from typing import Any

from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import InterpolationKeyError

from qe import checks


class ConfigError(ValueError):
    """A configuration that cannot run; the message names the bad value and what is allowed."""


@cache
def primary() -> dict:
    """``conf/config.yaml`` as written (its defaults list and its own keys).

    Returns:
        The file's content as a plain dict.
    """
    return OmegaConf.to_container(OmegaConf.create(files("qe.conf").joinpath("config.yaml").read_text()))


@cache
def groups() -> tuple[str, ...]:
    """The config groups a command line chooses from: the primary defaults list's, and ``experiment``.

    Returns:
        The groups' names.
    """
    chosen = [next(iter(d)) for d in primary()["defaults"] if isinstance(d, dict)]
    return (*chosen, "experiment")


def group_folders(group: str, searchpath: Iterable[str] = ()) -> list:
    """Where a config group's options are: ``conf/<group>/``, and ``<dir>/<group>/`` of each
    ``file://<dir>`` or ``pkg://<package>`` of ``searchpath``.

    Args:
        group: the group's name (``env``, ``objective``).
        searchpath: the ``hydra.searchpath`` entries (``file://``, ``pkg://``).

    Returns:
        The folders (paths or importlib resources), the project's first.
    """
    folders = [files("qe.conf").joinpath(group)]
    for entry in searchpath:
        scheme, _, where = entry.partition("://")
        if scheme == "file":
            folders.append(Path(where) / group)
        elif scheme == "pkg":
            folders.append(files(where.replace("/", ".")).joinpath(group))
    return folders


def group_options(group: str, searchpath: Iterable[str] = ()) -> list[str]:
    """The options of a config group: the YAML files in its folders (``group_folders``: the project's and
    those of ``hydra.searchpath``, configs of the user's own).

    Args:
        group: the group's name (``env``, ``objective``).
        searchpath: the ``hydra.searchpath`` entries (``file://``, ``pkg://``).

    Returns:
        The options' names, sorted.
    """
    folders = group_folders(group, searchpath)
    names = {p.name[:-5] for f in folders if f.is_dir() for p in f.iterdir() if p.name.endswith(".yaml")}
    return sorted(names)


def searchpath(overrides: Iterable[str]) -> list[str]:
    """The ``hydra.searchpath`` a command line gives (its ``file://`` and ``pkg://`` entries).

    Args:
        overrides: the command line's Hydra overrides.

    Returns:
        The entries; empty where it gives none.
    """
    for arg in overrides:
        key, sep, value = arg.lstrip("+").partition("=")
        if sep and key == "hydra.searchpath":
            return [v.strip().strip("'\"") for v in value.strip("[]").split(",") if v.strip()]
    return []


CONFIG_DIR_FLAGS = {"--config-dir", "-cd", "--config-path", "-cp"}  # configs this check cannot see


def check_group_choices(overrides: Iterable[str]) -> None:
    """``objective=foo`` (or a sweep ``objective=a,foo``) naming no option of the group: a one-line error
    listing the options, before Hydra composes anything.

    Args:
        overrides: the command line's Hydra overrides.

    Raises:
        ConfigError: a choice that is no option of its group.
    """
    overrides = list(overrides)
    extra = searchpath(overrides)
    elsewhere = any(arg.split("=")[0] in CONFIG_DIR_FLAGS for arg in overrides)
    for arg in overrides:
        key, sep, value = arg.lstrip("+").partition("=")
        if not sep or key not in groups() or "(" in value or elsewhere:
            continue
        options = group_options(key, extra)
        for choice in value.split(","):
            if choice.strip() not in options:
                raise ConfigError(f"unknown {key} {choice.strip()!r}; choose one of {options}")


def check_top_level(cfg: DictConfig) -> None:
    """A top-level key that ``conf/config.yaml`` does not hold (``+foo=1``) is refused: no part reads it.

    Args:
        cfg: the composed config.

    Raises:
        ConfigError: an unknown top-level key.
    """
    known = ({k for k in primary() if k != "defaults"} | set(groups())) - {"experiment", "scale"}
    for key in cfg:
        if key not in known:
            raise ConfigError(f"unknown config key {key!r}; the keys here: {sorted(known)}")


def targets(node: Any, where: str = "") -> Iterator[tuple[str, str]]:
    """(dotted key, target) for every ``_target_`` in a plain config tree (dicts and lists).

    Args:
        node: a plain config tree.
        where: the dotted key of ``node`` itself.

    Yields:
        (dotted key of the ``_target_``, its value).
    """
    if isinstance(node, dict):
        for key, value in node.items():
            path = f"{where}.{key}" if where else str(key)
            if key == "_target_":
                yield path, str(value)
            else:
                yield from targets(value, path)
    elif isinstance(node, list | tuple):
        for i, value in enumerate(node):
            yield from targets(value, f"{where}[{i}]")


def _yaml_files(folder) -> Iterator:
    for entry in folder.iterdir():
        if entry.is_dir():
            yield from _yaml_files(entry)
        elif entry.name.endswith(".yaml"):
            yield entry


@cache
def conf_targets(folder: str = "") -> tuple[str, ...]:
    """Every ``_target_`` the config files under ``conf/<folder>`` name, sorted.

    Args:
        folder: a folder of ``conf/`` (``objective/ranker``); "" for all of it.

    Returns:
        The targets, sorted.
    """
    root = files("qe.conf").joinpath(folder) if folder else files("qe.conf")
    found = set()
    for path in _yaml_files(root):
        raw = OmegaConf.to_container(OmegaConf.create(path.read_text()), resolve=False)
        found.update(t for _, t in targets(raw))
    return tuple(sorted(found))


# Where each kind of node's classes are configured, for the list a failed ``_target_`` shows.
KIND_FOLDERS = {
    "objective.objectives": "objective/part",
    "objective.ranker": "objective/ranker",
    "strategy": "strategy",
    "env.task": "env",
    "logger": "logger",
    "optimizer": "optimizer",
}


def source_key(cfg: DictConfig, path: str, name: str) -> str:
    """The key a user sets for argument ``name`` of the node at ``path``: where an interpolation
    (``${population}``, ``${..fn}``) points, else ``path.name``.

    Args:
        cfg: the composed config.
        path: the node's dotted key.
        name: the argument's name.

    Returns:
        The dotted key.
    """
    node = OmegaConf.select(cfg, path)
    raw = OmegaConf.to_container(node, resolve=False).get(name) if isinstance(node, DictConfig) else None
    found = re.fullmatch(r"\$\{(\.*)([\w.]+)\}", raw) if isinstance(raw, str) else None
    if found is None:
        return f"{path}.{name}"
    dots, target = found.groups()
    if not dots:
        return target
    parent = path.split(".")[: len(path.split(".")) - len(dots) + 1]
    return ".".join([*parent, target])


def named(cfg: DictConfig, path: str, cls, error: Exception, given: Iterable[str] = ()) -> ConfigError:
    """A constructor's refusal of the node at ``path`` in one line naming the config key: a failed check
    (``name=value ...``) at the key the user sets, an unknown or missing key, or what it raised.

    Args:
        cfg: the composed config.
        path: the node's dotted key.
        cls (type | None): the class the node names; None where it names none.
        error: what building the node raised.
        given: the arguments the building code passes itself (left out of the settings named).

    Returns:
        The ``ConfigError``, for the caller to raise.
    """
    if isinstance(error, TypeError):
        keyword = checks.keyword_error(path, cls, error, given) if cls is not None else None
        if keyword is not None:
            return ConfigError(str(keyword))
    text = str(error).splitlines()[0] if str(error) else type(error).__name__
    if isinstance(error, InterpolationKeyError):  # a key the node refers to (``${env.archive}``) is absent
        missing = re.search(r"'([^']+)'", text)
        missing = missing.group(1) if missing else text
        where = f" (env={cfg.env.name} has none)" if missing.startswith("env.") and "env" in cfg else ""
        return ConfigError(f"{path} needs {missing}, which this config does not have{where}")
    found = re.match(r"(\w+)([.=])", text)
    if isinstance(error, ValueError) and found and cls is not None and found.group(1) in checks.settings(cls):
        key = source_key(cfg, path, found.group(1))
        return ConfigError(f"{key}{text[len(found.group(1)) :]}")
    if isinstance(error, ValueError | TypeError):
        return ConfigError(f"{path}: {text}")
    return ConfigError(
        f"{path}: building {getattr(cls, '__name__', cls)} raised {type(error).__name__}: {text}"
    )


def why_not_imported(target: str) -> tuple[Any, str]:
    """The object a dotted ``target`` names (``pkg.module.Class``), imported as Hydra would, or why not.

    Hydra's own lookup puts the cause on a second line and logs it; this one says it in one phrase: the
    module that is not on ``sys.path`` (a folder of one's own that ``PYTHONPATH`` does not name), the
    error its import raised (a dependency missing, a syntax error) or the name a module lacks.

    Args:
        target: A ``_target_`` as a config writes it.

    Returns:
        ``(obj, "")`` when found, else ``(None, reason)``.
    """
    parts = target.split(".")
    if not all(p.isidentifier() for p in parts):
        return None, "it is not a dotted path of Python names (pkg.module.Class)"
    try:
        obj = importlib.import_module(parts[0])
    except Exception as err:  # noqa: BLE001 (whatever the module raised is the reason)
        return None, import_failure(parts[0], err)
    for i, part in enumerate(parts[1:], start=1):
        if hasattr(obj, part):
            obj = getattr(obj, part)
            continue
        where = ".".join(parts[:i])
        if not isinstance(obj, types.ModuleType):
            return None, f"{where} has no attribute {part!r}"
        try:
            obj = importlib.import_module(f"{where}.{part}")
        except Exception as err:  # noqa: BLE001
            if isinstance(err, ModuleNotFoundError) and err.name == f"{where}.{part}":
                return None, f"module {where!r} has no {part!r}"
            return None, import_failure(f"{where}.{part}", err)
    return obj, ""


def import_failure(module: str, err: Exception) -> str:
    """Why ``module`` could not be imported, in one phrase: not on ``sys.path``, or what its code raised.

    Args:
        module: the module's dotted name.
        err: what its import raised.

    Returns:
        The phrase.
    """
    if isinstance(err, ModuleNotFoundError) and err.name == module:
        return (
            f"module {module!r} is not on sys.path: add the folder that holds {module}.py (or {module}/) "
            "to PYTHONPATH"
        )
    text = str(err).splitlines()[0] if str(err) else ""
    return f"importing module {module!r} raised {type(err).__name__}" + (f": {text}" if text else "")


def locate(cfg: DictConfig, path: str) -> Any:
    """The class (or function) the node at ``path`` names.

    Args:
        cfg: The composed config.
        path: The dotted key of a node with a ``_target_`` (``objective.ranker``).

    Returns:
        What the ``_target_`` names; None for a node without one.

    Raises:
        ConfigError: The target cannot be imported: one line naming it, why (the module not on
            ``sys.path``, the error its import raised) and the classes configured for its kind.
    """
    node = OmegaConf.select(cfg, path)
    target = node.get("_target_") if isinstance(node, DictConfig) else None
    if target is None:
        return None
    found, reason = why_not_imported(str(target))
    if reason:
        kind = next((v for k, v in KIND_FOLDERS.items() if path.startswith(k)), "")
        here = list(conf_targets(kind))
        raise ConfigError(f"{path}._target_={target!r} cannot be imported: {reason}; classes here: {here}")
    return found


def build_node(cfg: DictConfig, path: str, **runtime: Any) -> Any:
    """``instantiate`` the node at ``path`` (with ``runtime`` objects as further arguments), a failure
    named by ``named``.

    Args:
        cfg: the composed config.
        path: the node's dotted key.
        **runtime: objects no config holds (the noise table, the optimizer factory), passed as arguments.

    Returns:
        What the node builds.

    Raises:
        ConfigError: the target cannot be imported, or building the node failed, in one line naming the key.
    """
    cls = locate(cfg, path)
    node = OmegaConf.select(cfg, path)
    try:
        return instantiate(node, **runtime)
    except InstantiationException as err:
        cause = err.__cause__ if err.__cause__ is not None else err
        raise named(cfg, path, cls, cause, runtime) from err
    except (ValueError, TypeError) as err:
        raise named(cfg, path, cls, err, runtime) from err
