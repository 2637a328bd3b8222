"""``python train.py`` / ``qe-train``: a Hydra app that composes a run and trains it (``qe.run.launch``),
putting every refusal and fault in one line: exit 2 for a config that cannot run (nothing is changed), 1
for a fault during the run and 128 + n for a stop signal, each with the command that continues the run.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import shlex
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import InstantiationException
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from qe import __version__, stopping

from . import portable, usage, workers
from .config import ConfigError, check_group_choices, check_top_level, searchpath
from .log_files import LogFiles
from .workers import resolve_workers

# --help: its header's version and its text (hydra.help in conf/config.yaml), for the command's own config
OmegaConf.register_new_resolver("qe_version", lambda: __version__, replace=True)
OmegaConf.register_new_resolver("qe_help", lambda *, _root_: usage.help_text(_root_), replace=True)


def jobs_at_once(n_jobs: int | None, cores: int) -> int:
    """joblib's ``n_jobs`` as a count: None → 1, n > 0 → n, n < 0 → cores + 1 + n (−1: every core).

    Args:
        n_jobs: Joblib's ``n_jobs``; None: a single run.
        cores: This machine's cores.

    Returns:
        The number of jobs at once, at least 1.
    """
    if n_jobs is None:
        return 1
    n = int(n_jobs)
    return n if n > 0 else max(1, cores + 1 + n)


def concurrent_jobs() -> int:
    """How many jobs of this Hydra sweep run at once on this machine: the joblib launcher's ``n_jobs``;
    1 for a single run and for launchers that give each job its own allocation.

    Returns:
        The number of jobs at once, at least 1.
    """
    hydra_cfg = HydraConfig.get()
    n_jobs = hydra_cfg.launcher.get("n_jobs") if hydra_cfg.mode == RunMode.MULTIRUN else None
    return jobs_at_once(n_jobs, os.cpu_count() or 1)


@hydra.main(config_path="pkg://qe.conf", config_name="config", version_base="1.3")
def _app(cfg: DictConfig) -> None:
    try:
        check_top_level(cfg)  # a mistyped key is refused before the run's modules load (below)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    with contextlib.suppress(ValueError, TypeError):  # a bad value: train() refuses it in one line
        if resolve_workers(cfg.workers, concurrent_jobs()) > 1 and "WORLD_SIZE" not in os.environ:
            workers.prestart()  # its workers' modules load beside this process's, on another core
    # The run's modules (torch, TorchRL and the rest) load here, once Hydra has a run to hand over:
    # --help, --cfg and a refused override never wait for them.
    from .evaluator import EvaluationError
    from .launch import train
    from .loggers import LoggerError
    from .outputs import OutputError

    log_files = LogFiles()  # cli.log on a full disk: the run's outputs say so in one line, not each record
    for handler in logging.getLogger().handlers:
        log_files.keep(handler)
    run_dir = HydraConfig.get().runtime.output_dir
    try:
        train(cfg, run_dir, concurrent_jobs(), accepted=lambda: save_run_config(cfg, run_dir))
    except (ConfigError, InstantiationException) as err:
        cause = err.__cause__ if isinstance(err, InstantiationException) and err.__cause__ else err
        print(f"error: {cause}", file=sys.stderr)
        sys.exit(2)
    except stopping.StopRequested as stop:
        print(f"{stop}; {checkpoint_note(run_dir)}", file=sys.stderr)
        sys.exit(stop.exit_code)
    except (EvaluationError, LoggerError, OutputError) as err:
        print(f"error: {err}; {checkpoint_note(run_dir)}", file=sys.stderr)
        sys.exit(1)
    except MemoryError as err:  # beyond qe.run.budget's estimate
        what = str(err).splitlines()[0] if str(err) else "an allocation failed"
        print(f"error: out of memory ({what}): lower population, the policy's size or env.task.batch_size; "
              f"{checkpoint_note(run_dir)}", file=sys.stderr)  # fmt: skip
        sys.exit(1)


def save_run_config(cfg: DictConfig, run_dir: str) -> None:
    """``.hydra/config.yaml``, ``hydra.yaml`` and ``overrides.yaml``, as Hydra writes them, once the run is
    accepted (the config sets ``hydra.output_subdir: null``, so Hydra writes none of them before the app
    runs and a refused command leaves the run directory as it was).

    Args:
        cfg: The run's composed config.
        run_dir: The run directory.
    """
    from .outputs import atomic_write

    hydra_cfg = HydraConfig.get()
    out = Path(run_dir) / ".hydra"
    out.mkdir(parents=True, exist_ok=True)
    files = {
        "config.yaml": cfg,
        "hydra.yaml": OmegaConf.create({"hydra": hydra_cfg}),
        "overrides.yaml": OmegaConf.create(list(hydra_cfg.overrides.task)),
    }
    for name, node in files.items():
        atomic_write(out / name, lambda p, node=node: OmegaConf.save(node, p))


def checkpoint_note(run_dir: str) -> str:
    """Where the run stands and the command that continues it.

    Args:
        run_dir: The run directory.

    Returns:
        The phrase, for the line the run ends with.
    """
    from .outputs import RunOutputs

    state = RunOutputs(run_dir).load_checkpoint()
    if state is None:  # stopped before its first checkpoint (a disk full from the start)
        return f"{run_dir} holds no checkpoint, so there is nothing to continue: start the run again"
    done = state["generation"]
    overrides = [
        o for o in HydraConfig.get().overrides.task if not o.startswith(("resume=", "hydra.run.dir="))
    ]
    words = ["python", "train.py", *overrides, f"hydra.run.dir={hydra_quoted(run_dir)}", "resume=true"]
    command = " ".join(shlex.quote(w) for w in words)
    return f"the checkpoint in {run_dir} holds {done} completed generations; continue with: {command}"


def hydra_quoted(value: str) -> str:
    """``value`` as a Hydra override's value that Hydra reads back exactly.

    Unquoted where it is a path of the ASCII characters Hydra reads so (a ``/`` in it: never a number,
    bool or null); else single-quoted, with what Hydra and OmegaConf would read otherwise escaped: a
    quote, the backslashes before it and at the end (Hydra), a ``${`` and the backslashes before it
    (OmegaConf's interpolation). Any other character (``ü``, a space at either end, a newline) is kept.

    Args:
        value: The value, as it should arrive (a run directory).

    Returns:
        The text to put after ``key=``; quote it for the shell too (``shlex.quote``).
    """
    if "/" in value and re.fullmatch(r"[A-Za-z0-9_./+@:%-]+", value):
        return value
    text = re.sub(r"(\\*)\$\{", lambda m: m.group(1) * 2 + "\\${", value)  # OmegaConf: a literal ${
    text = re.sub(r"(\\*)'", lambda m: m.group(1) * 2 + "\\'", text)  # Hydra: \' and a \ before it doubled
    return "'" + re.sub(r"(\\+)$", lambda m: m.group(1) * 2, text) + "'"


INFO_FLAGS = {
    "--help",
    "-h",
    "--hydra-help",
    "--cfg",
    "-c",
    "--info",
    "-i",
    "--version",
    "--shell-completion",
}


def check_output_dirs(overrides: list[str]) -> None:
    """The directory a run or sweep writes to (``hydra.run.dir`` / ``hydra.sweep.dir`` as given, else the
    working directory that holds the default ``outputs/`` and ``multirun/``) can be created and written:
    a ``ConfigError`` naming it otherwise, before Hydra creates anything there.

    Args:
        overrides: The command line's arguments.

    Raises:
        ConfigError: The directory is a file or cannot be written.
    """
    if set(overrides) & INFO_FLAGS:
        return
    given = {}
    for arg in overrides:
        key, sep, value = arg.partition("=")
        if sep and key in ("hydra.run.dir", "hydra.sweep.dir"):
            with contextlib.suppress(Exception):  # Hydra itself reports an override it cannot parse
                given[key] = str(OverridesParser.create().parse_override(arg).value())
    places = [(f"{k}={v}", v, "choose another") for k, v in given.items()] or [
        (f"the working directory {os.getcwd()}", os.getcwd(), "run from another or set hydra.run.dir=...")
    ]
    for what, value, advice in places:
        path = Path(value.split("${")[0] or ".").absolute()
        found = next(p for p in (path, *path.parents) if p.exists())
        if not found.is_dir():
            raise ConfigError(f"{what}: {found} is a file, not a directory; {advice}")
        if not os.access(found, os.W_OK | os.X_OK) or os.statvfs(found).f_flag & os.ST_RDONLY:
            raise ConfigError(f"{what}: {found} cannot be written (read-only); {advice}")


def check_searchpath(overrides: list[str]) -> None:
    """Each ``file://`` folder of ``hydra.searchpath`` exists: a ``ConfigError`` naming the one that does
    not (and, for a relative one, the working directory it is read from), where Hydra would skip it and
    the group it holds would be unknown.

    Args:
        overrides: The command line's arguments.

    Raises:
        ConfigError: A ``file://`` folder that does not exist.
    """
    for place in searchpath(overrides):
        scheme, _, where = place.partition("://")
        if scheme != "file" or Path(where).is_dir():
            continue
        whence = "" if Path(where).is_absolute() else f", relative to the working directory {os.getcwd()}"
        state = "is a file" if Path(where).exists() else "does not exist"
        raise ConfigError(
            f"hydra.searchpath: {place} is not a folder ({Path(where).absolute()} {state}{whence}); "
            "give the folder that holds your config groups, as an absolute path or from here"
        )


def group_help(args: list[str]) -> str | None:
    """What ``--help GROUP`` (``-h GROUP``) prints, or None for any other command line.

    Args:
        args: The command line's arguments.

    Returns:
        The group's help text, or None.
    """
    for i, arg in enumerate(args[:-1]):
        group = args[i + 1]
        if arg in ("--help", "-h") and "=" not in group and not group.startswith("-"):
            return usage.group_help(group, searchpath(args))
    return None


def main() -> None:
    """The ``qe-train`` command: the checks that need no composed config (``hydra.searchpath``,
    ``--help GROUP``, the groups' choices, the output folders, ``portable=true``'s
    restart), each refusal one line and exit 2, then the Hydra app."""
    try:
        check_searchpath(sys.argv[1:])
        if (text := group_help(sys.argv[1:])) is not None:
            print(text)
            return
        check_group_choices(sys.argv[1:])
        check_output_dirs(sys.argv[1:])
        portable.reexec(sys.argv[1:])
    except (ConfigError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    _app()
