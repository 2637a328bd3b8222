"""``python train.py`` / ``qe-train``: a Hydra app that composes a run and trains it.

With ``workers=N`` (default: every core) the run is a gloo process group of N ranks on this machine,
this process being rank 0; under ``torchrun`` the group is torchrun's. Every rank runs the same loop on
the same jobs and applies the same update; rank 0 alone writes the outputs.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import os
import re
import shlex
import sys
import traceback
from collections.abc import Callable
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import InstantiationException
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from . import budget, portable, stopping
from .build import ConfigError, RunParts, build, check_config, check_group_choices
from .distributed import (
    DistContext,
    close_group,
    init_group,
    main_store,
    report_failure,
    resolve_workers,
    single_thread_per_worker,
    under_torchrun,
    wait_for_workers,
    worker_store,
)
from .evaluator import EvaluationError
from .identity import differences, rank_identity, rank_mismatch, run_identity
from .loggers import LoggerError
from .outputs import DirectoryInUse, OutputError, RunLock, RunOutputs, atomic_write
from .plots import final_position_histogram
from .trainer import Trainer

log = logging.getLogger("qe")
LOG = "cli.log"  # Hydra's job log in the run directory (the app's module is qe/cli.py)
LOOPBACK = "lo0" if sys.platform == "darwin" else "lo"  # the loopback interface's name


def run_rank(
    cfg: DictConfig, run_dir: str, parts: RunParts, context: DistContext | None, state: dict | None = None
) -> Trainer:
    """Train this rank's copy of the run; only the main rank writes to ``run_dir``. On resume the main
    rank's checkpoint ``state`` (read by ``check_resume``) is sent to every other rank (they need not
    share its disk)."""
    outputs = RunOutputs(run_dir, cfg.output.keep_checkpoints)
    main = context is None or context.is_main
    trainer = Trainer(
        task=parts.task,
        selection=parts.selection,
        es=parts.es,
        make_optimizer=parts.make_optimizer,
        outputs=outputs,
        seed=cfg.seed,
        generations=cfg.generations,
        center_episodes=cfg.center_episodes,
        population_every=cfg.output.population_every,
        progress=cfg.progress,
        logger=parts.logger if main else None,
        context=context,
        agents=parts.agents,
        identity=run_identity(cfg),
        worker_timeout_s=cfg.worker_timeout_s,
    )
    if context is not None:
        state = context.broadcast(state)
    if state is not None:
        trainer.load_state_dict(state)
        if main:
            if "metrics" in state:  # the rows it covers, whatever the file lost or holds past them
                outputs.write_metrics(trainer.rows)
            else:  # a checkpoint from before checkpoints carried their rows
                outputs.truncate_metrics(trainer.generation)
                trainer.rows = outputs.read_metrics()
    if main:
        config = OmegaConf.to_container(cfg, resolve=True)
        trainer.logger.start(config, outputs.dir, state.get("logger") if state else None)
    if context is not None:
        context.barrier()
    try:
        with stopping.stop_on_signals():
            if main and state is None:
                outputs.save_checkpoint(trainer.state_dict())  # generation 0: a stop can always resume
            trainer.run()
        if main:
            finish_run(cfg, trainer)
    except BaseException:
        trainer.logger.finish(exit_code=1)
        raise
    trainer.logger.finish()
    return trainer


def check_resume(cfg: DictConfig, outputs: RunOutputs, parts: RunParts) -> dict | None:
    """``resume``: ``auto`` continues a run whose directory holds a checkpoint, ``true`` requires one,
    ``false`` starts afresh and refuses a directory that already holds a run. Nothing already written is
    deleted: a directory holding metrics or checkpoint files but no readable checkpoint is refused, and so
    is a checkpoint of another run (its identity, ``qe.identity``, differs from this config's: the message
    names the keys). Reads only. Returns the checkpoint to resume from."""
    mode, found, rows = str(cfg.resume).lower(), outputs.has_checkpoint(), outputs.holds_metrics()
    if mode == "false" and (found or rows):
        raise ConfigError(
            f"{outputs.dir} already holds a run; continue it with resume=auto or resume=true, "
            "or start elsewhere (hydra.run.dir=...)"
        )
    if not (found or rows):
        if mode == "true":
            raise ConfigError(f"resume=true but {outputs.dir} holds no checkpoint")
        return None
    state = outputs.load_checkpoint()
    if state is None:
        held = "checkpoint files that cannot be read" if found else "metrics.jsonl but no checkpoint"
        raise ConfigError(
            f"{outputs.dir} holds {held}, so it cannot be resumed, and nothing there is changed; "
            "start the run elsewhere (hydra.run.dir=...)"
        )
    if "config" in state:
        differ = differences(state["config"], run_identity(cfg))
    else:  # a checkpoint from before checkpoints carried the run's identity: its seed and method
        ours = {"seed": int(cfg.seed), "method": parts.selection.describe()}
        held = {k: state[k] for k in ours if k in state}
        differ = differences(held, {k: ours[k] for k in held})
    if differ:
        raise ConfigError(
            f"{outputs.dir} holds another run ({'; '.join(differ)}); resume it with its own config, "
            "or start elsewhere (hydra.run.dir=...)"
        )
    done = int(state["generation"])
    if cfg.generations < done:
        raise ConfigError(
            f"generations={cfg.generations} is below the {done} generations the checkpoint in {outputs.dir} "
            f"holds; ask for generations >= {done} to continue it, or start elsewhere (hydra.run.dir=...)"
        )
    if cfg.generations == done:
        log.info("the run in %s is complete: its checkpoint holds all %d generations", outputs.dir, done)
    return state


def finish_run(cfg: DictConfig, trainer: Trainer) -> None:
    """The main rank's last outputs: the final-position histogram, and the checkpoint to the tracker."""
    g = trainer.generation - 1
    if cfg.output.histogram and trainer.last is not None and trainer.last.bc.shape[-1] == 2:
        path = final_position_histogram(
            trainer.last.bc.numpy(),
            trainer.outputs.dir / "final_positions.png",
            walls=trainer.walls(),
            title=f"{cfg.objective.name} on {cfg.env.name}, generation {g}",
        )
        trainer.logger.log_image("final_positions_last", path, g)
        log.info("wrote %s", path)
    if trainer.outputs.checkpoint_path.exists():
        trainer.logger.log_checkpoint(trainer.outputs.checkpoint_path)


def _worker(rank: int, world: int, port: int, cfg: dict, run_dir: str) -> None:
    """Entry point of a worker process started by ``train``."""
    single_thread_per_worker(world)
    config = OmegaConf.create(cfg)
    parts = build(config)
    context = init_group(rank, world, worker_store(port, world), config.worker_timeout_s)
    try:
        run_rank(config, run_dir, parts, context)
    except stopping.StopRequested as stop:
        sys.exit(stop.exit_code)
    except Exception as err:  # rank 0 names this rank in one line; the traceback goes to the run's log
        report_failure(
            context, str(err) if isinstance(err, EvaluationError) else f"{type(err).__name__}: {err}"
        )
        with open(Path(run_dir) / LOG, "a") as f:
            f.write(f"worker rank {rank} failed:\n{traceback.format_exc()}")
        sys.exit(1)
    finally:
        close_group()


def train(
    cfg: DictConfig, run_dir: str, concurrent_jobs: int = 1, accepted: Callable[[], None] | None = None
) -> Trainer:
    """Build the run described by ``cfg`` (checking it first) and train it on ``cfg.workers`` ranks
    (``auto``: this machine's cores divided among ``concurrent_jobs`` runs going on beside it), or on
    torchrun's. Rank 0 checks the directory (``claim``), then holds its lock for the whole run and calls
    ``accepted`` (the Hydra app writes ``.hydra/`` there): a refused run has changed nothing."""
    try:
        torchrun = under_torchrun()
    except ValueError as err:
        raise ConfigError(str(err)) from err
    check_config(cfg)
    if cfg.portable:
        try:
            portable.check_pinned()
        except ValueError as err:
            raise ConfigError(str(err)) from err
    world = int(os.environ["WORLD_SIZE"]) if torchrun else resolve_workers(cfg.workers, concurrent_jobs)
    parts = build(cfg, budget.processes_here(world))
    if int(os.environ.get("RANK", "0")) == 0:
        budget.announce_size(parts.task, cfg.population + cfg.center_episodes, world)
    if torchrun:
        return _train_torchrun(cfg, run_dir, parts, accepted)
    state, lock = claim(cfg, run_dir, parts, accepted)
    try:
        return _train(cfg, run_dir, world, parts, state)
    finally:
        lock.release()


def claim(
    cfg: DictConfig, run_dir: str, parts: RunParts, accepted: Callable[[], None] | None
) -> tuple[dict | None, RunLock]:
    """Rank 0's hold on the run directory: the checkpoint to resume from (``check_resume``) and the
    directory's lock, then ``accepted``; a ``ConfigError`` changes nothing."""
    outputs = RunOutputs(run_dir)
    state = check_resume(cfg, outputs, parts)  # refused before any worker starts
    try:
        lock = outputs.lock()
    except DirectoryInUse as err:
        raise ConfigError(f"{err}: wait for it to end, or start elsewhere (hydra.run.dir=...)") from err
    if accepted is not None:
        accepted()
    if state is not None:
        log.info("resuming from %s at generation %d", outputs.loaded_from, state["generation"])
    return state, lock


def _train_torchrun(
    cfg: DictConfig, run_dir: str, parts: RunParts, accepted: Callable[[], None] | None
) -> Trainer:
    """Every rank joins torchrun's group first, so that a mismatch of configs between nodes, or rank 0
    refusing the directory, stops every rank with the same line."""
    context = init_group(timeout_s=cfg.worker_timeout_s)
    lock = None
    try:
        single_thread_per_worker(context.world)
        mismatch = rank_mismatch(context.all_gather(rank_identity(cfg)))
        if mismatch:
            raise ConfigError(mismatch)
        state, refusal = None, None
        if context.is_main:
            try:
                state, lock = claim(cfg, run_dir, parts, accepted)
            except ConfigError as err:
                refusal = str(err)
        refusal = context.broadcast(refusal)
        if refusal is not None:
            raise ConfigError(refusal if context.is_main else f"rank 0 refused the run: {refusal}")
        return run_rank(cfg, run_dir, parts, context, state)
    finally:
        if lock is not None:
            lock.release()
        close_group()


def _train(cfg: DictConfig, run_dir: str, world: int, parts: RunParts, state: dict | None) -> Trainer:
    """The run on this machine: in this process alone, or as rank 0 of ``world`` started here."""
    if world > cfg.population:
        raise ConfigError(f"workers={world} is more than the population of {cfg.population}")
    if world == 1:
        return run_rank(cfg, run_dir, parts, None, state)
    single_thread_per_worker(world)
    os.environ.setdefault("GLOO_SOCKET_IFNAME", LOOPBACK)  # gloo's own sockets on loopback too
    if mp.get_start_method(allow_none=True) not in (None, "spawn", "fork", "forkserver"):
        mp.set_start_method("spawn", force=True)  # a joblib (loky) job: its children cannot use "loky"
    store = main_store(world)
    container = OmegaConf.to_container(cfg, resolve=True)
    spawn = mp.get_context("spawn")
    procs = [
        spawn.Process(target=_worker, args=(r, world, store.port, container, run_dir))
        for r in range(1, world)
    ]
    for p in procs:
        p.start()
    ok = False
    try:
        wait_for_workers(store, procs)
        context = init_group(0, world, store, cfg.worker_timeout_s)
        context.exit_codes = lambda: {rank: p.exitcode for rank, p in enumerate(procs, start=1)}
        trainer = run_rank(cfg, run_dir, parts, context, state)
        ok = True
    finally:
        close_group()
        for p in procs:  # after a failure or a stop, workers may wait on rank 0: do not wait long
            p.join(timeout=60 if ok else 5)
            if p.exitcode is None:
                p.kill()
    failed = [p.exitcode for p in procs if p.exitcode]
    if failed:
        raise RuntimeError(f"worker processes exited with codes {failed}")
    return trainer


def jobs_at_once(n_jobs: int | None, cores: int) -> int:
    """joblib's ``n_jobs`` as a count: None → 1, n > 0 → n, n < 0 → cores + 1 + n (−1: every core)."""
    if n_jobs is None:
        return 1
    n = int(n_jobs)
    return n if n > 0 else max(1, cores + 1 + n)


def concurrent_jobs() -> int:
    """How many jobs of this Hydra sweep run at once on this machine: the joblib launcher's ``n_jobs``;
    1 for a single run and for launchers that give each job its own allocation."""
    hydra_cfg = HydraConfig.get()
    n_jobs = hydra_cfg.launcher.get("n_jobs") if hydra_cfg.mode == RunMode.MULTIRUN else None
    return jobs_at_once(n_jobs, os.cpu_count() or 1)


@hydra.main(config_path="pkg://conf", config_name="config", version_base="1.3")
def _app(cfg: DictConfig) -> None:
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
    except MemoryError as err:  # beyond qe.budget's estimate
        what = str(err).splitlines()[0] if str(err) else "an allocation failed"
        print(f"error: out of memory ({what}): lower population, the policy's size or env.task.batch_size; "
              f"{checkpoint_note(run_dir)}", file=sys.stderr)  # fmt: skip
        sys.exit(1)


def save_run_config(cfg: DictConfig, run_dir: str) -> None:
    """``.hydra/config.yaml``, ``hydra.yaml`` and ``overrides.yaml``, as Hydra writes them, once the run is
    accepted (the config sets ``hydra.output_subdir: null``, so Hydra writes none of them before the app
    runs and a refused command leaves the run directory as it was)."""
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
    """Where the run stands and the command that continues it."""
    state = RunOutputs(run_dir).load_checkpoint()
    done = state["generation"] if state else 0
    overrides = [
        o for o in HydraConfig.get().overrides.task if not o.startswith(("resume=", "hydra.run.dir="))
    ]
    words = ["python", "train.py", *overrides, f"hydra.run.dir={hydra_quoted(run_dir)}", "resume=true"]
    command = " ".join(shlex.quote(w) for w in words)
    return f"the checkpoint in {run_dir} holds {done} completed generations; continue with: {command}"


def hydra_quoted(value: str) -> str:
    """``value`` as a Hydra override's value: as it is where Hydra reads it so, else quoted (a comma
    would make a sweep, a quote or ``=`` would not parse)."""
    if re.fullmatch(r"[\w./~+@:% -]*", value):
        return value
    inner = re.sub(r"(\\*)'", lambda m: m.group(1) * 2 + "\\'", value)  # Hydra: \ before ' is doubled
    return "'" + re.sub(r"(\\+)$", lambda m: m.group(1) * 2, inner) + "'"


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
    a ``ConfigError`` naming it otherwise, before Hydra creates anything there."""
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


def main() -> None:
    try:
        check_group_choices(sys.argv[1:])
        check_output_dirs(sys.argv[1:])
        portable.reexec(sys.argv[1:])
    except (ConfigError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    _app()
