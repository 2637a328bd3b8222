"""Launching a run: its processes, its directory, and one rank's training.

With ``workers=N`` (default: every core) the run is a gloo process group of N ranks on this machine, this
process being rank 0; under ``torchrun`` the group is torchrun's. Every rank runs the same loop on the
same jobs and applies the same update; rank 0 alone writes the outputs. Rank 0 claims the run directory
first (``check_resume``, then the lock), so a refused run has changed nothing.
"""

from __future__ import annotations

import logging
import os
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from qe import stopping

from . import budget, portable
from .build import RunParts, build, sampling_values, settings
from .config import ConfigError
from .distributed import (
    DistContext,
    close_group,
    init_group,
    main_store,
    report_failure,
    single_thread_per_worker,
    torchrun_store,
    under_torchrun,
    wait_for_workers,
    worker_store,
)
from .evaluator import EvaluationError
from .identity import (
    code_identity,
    code_mismatch,
    code_of,
    code_words,
    differences,
    rank_identity,
    rank_mismatch,
    run_identity,
)
from .outputs import CheckpointFormat, DirectoryInUse, RunLock, RunOutputs
from .settings import world_for
from .trainer import Trainer
from .workers import context as worker_context
from .workers import is_stopped, resolve_workers

LOG = "cli.log"  # Hydra's job log in the run directory (the app's module is qe/run/cli.py)


def make_trainer(cfg: DictConfig, run_dir: str, parts: RunParts, context: DistContext | None) -> Trainer:
    """This rank's trainer of the run: the logger on the main rank alone, the run directory's writer, the
    run's identity and resolved config.

    Args:
        cfg: the composed config.
        run_dir: the run directory.
        parts: the run's parts (``build``).
        context: the process group; None: this process alone.

    Returns:
        The trainer, not started.
    """
    main = context is None or context.is_main
    return Trainer(
        strategy=parts.strategy,
        task=parts.task,
        selection=parts.selection,
        qd=parts.qd,
        generations=cfg.generations,
        population_every=parts.output.population_every,
        progress=cfg.progress,
        logger=parts.logger if main else None,
        outputs=RunOutputs(run_dir, parts.output.keep_checkpoints),
        context=context,
        worker_timeout_s=parts.launch.worker_timeout_s,
        identity=run_identity(cfg),
        config=OmegaConf.to_container(cfg, resolve=True),
    )


def run_rank(
    cfg: DictConfig, run_dir: str, parts: RunParts, context: DistContext | None, state: dict | None = None
) -> Trainer:
    """Train this rank's copy of the run; only the main rank writes to ``run_dir``. On resume the main
    rank's checkpoint ``state`` (read by ``check_resume``) is sent to every other rank (they need not
    share its disk).

    Args:
        cfg: the composed config.
        run_dir: the run directory.
        parts: the run's parts.
        context: the process group; None: this process alone.
        state: the checkpoint to resume from, on the main rank; None: a fresh run (or another rank).

    Returns:
        The trainer, finished.
    """
    trainer = make_trainer(cfg, run_dir, parts, context)
    if context is not None:
        state = context.broadcast(state)
    if state is not None:
        trainer.load_state_dict(state)
        if trainer.is_main:  # the rows it covers, whatever the file lost or holds past them
            trainer.outputs.write_metrics(trainer.rows)
    trainer.start()
    if context is not None:
        context.barrier()
    title = f"{parts.method.label} on {cfg.env.name}"
    try:
        with stopping.stop_on_signals():
            if trainer.is_main and state is None:
                trainer.outputs.save_checkpoint(trainer.state_dict())  # generation 0: a stop can resume
            trainer.run()
    except BaseException:
        trainer.finish(1, parts.output.histogram, title)
        raise
    trainer.finish(0, parts.output.histogram, f"{title}, generation {trainer.generation - 1}")
    return trainer


def check_resume(cfg: DictConfig, outputs: RunOutputs) -> dict | None:
    """``resume``: ``auto`` continues a run whose directory holds a checkpoint, ``true`` requires one,
    ``false`` starts afresh and refuses a directory that already holds a run. Nothing already written is
    deleted: a directory holding metrics or checkpoint files but no readable checkpoint is refused, and so
    are a checkpoint of another format, one of another run (its identity, ``qe.run.identity``, differs
    from this config's: the message names the keys) and one written by other code (``code_identity``:
    the message names both), unless ``resume=other_code``, which requires a checkpoint and continues it
    with this code. Reads only. Returns the checkpoint to resume from.

    Args:
        cfg: the composed config (its ``resume`` and ``generations``).
        outputs: the run directory's reader.

    Returns:
        The checkpoint's state, or None for a fresh run.

    Raises:
        ConfigError: a directory or a checkpoint this ``resume`` does not continue, in one line saying why and
            what to do.
    """
    mode, found, rows = str(cfg.resume).lower(), outputs.has_checkpoint(), outputs.holds_metrics()
    if mode == "false" and (found or rows):
        raise ConfigError(
            f"{outputs.dir} already holds a run; continue it with resume=auto or resume=true, "
            "or start elsewhere (hydra.run.dir=...)"
        )
    if not (found or rows):
        if mode in ("true", "other_code"):
            raise ConfigError(f"resume={mode} but {outputs.dir} holds no checkpoint")
        return None
    try:
        state = outputs.load_checkpoint()  # one that fails its checks falls back to the one before
    except CheckpointFormat as err:
        raise ConfigError(f"{err}: start the run elsewhere (hydra.run.dir=...)") from err
    if state is None:
        held = (
            f"checkpoint files that cannot be read ({'; '.join(outputs.refused)})"
            if found
            else "metrics.jsonl but no checkpoint"
        )
        raise ConfigError(
            f"{outputs.dir} holds {held}, so it cannot be resumed, and nothing there is changed; "
            "start the run elsewhere (hydra.run.dir=...)"
        )
    differ = differences(state["config"], run_identity(cfg))
    if differ:
        raise ConfigError(
            f"{outputs.dir} holds another run ({'; '.join(differ)}); resume it with its own config, "
            "or start elsewhere (hydra.run.dir=...)"
        )
    if mode != "other_code":
        check_code(outputs, state)
    done = int(state["generation"])
    if cfg.generations < done:
        raise ConfigError(
            f"generations={cfg.generations} is below the {done} generations the checkpoint in {outputs.dir} "
            f"holds; ask for generations >= {done} to continue it, or start elsewhere (hydra.run.dir=...)"
        )
    return state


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
    ``accepted`` (the Hydra app writes ``.hydra/`` there): a refused run has changed nothing.

    Args:
        cfg: the composed config.
        run_dir: the run directory.
        concurrent_jobs: how many runs this machine's cores are shared among (a parallel sweep's).
        accepted: called once rank 0 holds the directory; None: nothing.

    Returns:
        Rank 0's trainer, finished.

    Raises:
        ConfigError: a setting, a directory or a checkpoint that is refused, before anything is written.
        RuntimeError: a worker process failed.
    """
    try:
        torchrun = under_torchrun()
        if torchrun:
            torchrun_store()  # answers as a store, before anything is built (the group joins it later)
    except ValueError as err:
        raise ConfigError(str(err)) from err
    checked = settings(cfg)
    launch = checked[0]
    if launch.portable:
        try:
            portable.check_pinned()
        except ValueError as err:
            raise ConfigError(str(err)) from err
    world = int(os.environ["WORLD_SIZE"]) if torchrun else resolve_workers(launch.workers, concurrent_jobs)
    if not torchrun:  # before the memory estimate: 500 workers for 100 offspring is the cause, not memory
        try:
            world = world_for(launch.workers, world, sampling_values(cfg)["population"])
        except ValueError as err:
            raise ConfigError(str(err)) from err
    parts = build(cfg, budget.processes_here(world), checked)
    if int(os.environ.get("RANK", "0")) == 0:
        budget.announce_size(parts.task, parts.strategy.sampling.population, world)
    if torchrun:
        return _train_torchrun(cfg, run_dir, parts, accepted)
    state, lock = claim(cfg, run_dir, accepted, parts)
    try:
        return _train(cfg, run_dir, world, parts, state)
    finally:
        lock.release()


def check_code(outputs: RunOutputs, state: dict) -> None:
    """Refuse (``ConfigError``) a checkpoint written by other code than this process runs
    (``code_identity``), naming both.

    Args:
        outputs: the run directory's outputs, for the message.
        state: the checkpoint.
    """
    written = code_of(state)
    if written != code_identity():
        raise ConfigError(
            f"{outputs.dir} holds a checkpoint written by other code ({code_words(written)} there; "
            f"{code_words(code_identity())} here): resume it with the code that wrote it, or continue it "
            "with this code with resume=other_code"
        )


def claim(
    cfg: DictConfig, run_dir: str, accepted: Callable[[], None] | None, parts: RunParts | None = None
) -> tuple[dict | None, RunLock]:
    """Rank 0's hold on the run directory: the checkpoint to resume from (``check_resume``, and
    ``check_loads`` into ``parts``) and the directory's lock, then ``accepted``; a ``ConfigError`` changes
    nothing.

    Args:
        cfg: the composed config.
        run_dir: the run directory.
        accepted: called once the directory is held; None: nothing.
        parts: the run's parts, into which the checkpoint's states are test-loaded; None: not checked.

    Returns:
        (the checkpoint's state or None, the held lock).

    Raises:
        ConfigError: the directory or its checkpoint is refused, or a live run holds it.
    """
    outputs = RunOutputs(run_dir)
    state = check_resume(cfg, outputs)  # refused before any worker starts
    if state is not None and parts is not None:
        check_loads(parts, state, outputs.loaded_from)
    try:
        lock = outputs.lock()
    except DirectoryInUse as err:
        raise ConfigError(f"{err}: wait for it to end, or start elsewhere (hydra.run.dir=...)") from err
    if accepted is not None:
        accepted()
    if state is not None:
        log_resume(outputs, state, cfg.generations)
    return state, lock


def check_loads(parts: RunParts, state: dict, path: Path) -> None:
    """The checkpoint's strategy and QD states loaded into ``parts`` before anything is written, so that
    a state they could not have saved (an edited archive, ``qe.algorithm.archive.check_state``) is a
    ``ConfigError`` naming the file and the field; ``run_rank`` loads them again with the rest.

    Args:
        parts: the run's parts, built from its config.
        state: the checkpoint ``check_resume`` read.
        path: the file it was read from.
    """
    try:
        parts.strategy.load_state_dict(state["strategy"])
        if parts.qd is not None:
            parts.qd.load_state_dict(state["qd"])
    except (ValueError, KeyError, TypeError, IndexError) as err:
        what = str(err) if isinstance(err, ValueError) else f"{type(err).__name__}: {err}"
        raise ConfigError(
            f"{path} cannot be resumed: {what.splitlines()[0] if what else type(err).__name__}; "
            "start the run elsewhere (hydra.run.dir=...)"
        ) from err


def log_resume(outputs: RunOutputs, state: dict, generations: int) -> None:
    """Logs where the run resumes from: the checkpoint and its generation, other code where
    ``resume=other_code`` continues it, and a run that is complete already.

    Args:
        outputs: the run directory's reader, after ``load_checkpoint``.
        state: the checkpoint's state.
        generations: the config's ``generations``.
    """
    log = logging.getLogger("qe")
    log.info("resuming from %s at generation %d", outputs.loaded_from, state["generation"])
    if code_of(state) != code_identity():  # resume=other_code
        log.info(
            "the checkpoint was written by other code (%s); continuing with this code (%s)",
            code_words(code_of(state)),
            code_words(code_identity()),
        )
    if generations == state["generation"]:
        log.info(
            "the run in %s is complete: its checkpoint holds all %d generations", outputs.dir, generations
        )


def _train_torchrun(
    cfg: DictConfig, run_dir: str, parts: RunParts, accepted: Callable[[], None] | None
) -> Trainer:
    """Every rank joins torchrun's group first, so that a mismatch of code or configs between nodes, or
    rank 0 refusing the directory, stops every rank with the same line."""
    context = init_group(timeout_s=parts.launch.worker_timeout_s)
    lock = None
    try:
        single_thread_per_worker(context.world)
        codes, identities = zip(*context.all_gather((code_identity(), rank_identity(cfg))), strict=True)
        mismatch = code_mismatch(list(codes)) or rank_mismatch(list(identities))
        if mismatch:
            raise ConfigError(mismatch)
        state, refusal = None, None
        if context.is_main:
            try:
                state, lock = claim(cfg, run_dir, accepted, parts)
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
    if world == 1:
        return run_rank(cfg, run_dir, parts, None, state)
    single_thread_per_worker(world)
    start = worker_context()  # with gloo on loopback, here and in every worker (``qe.run.workers``)
    store = main_store(world)
    container = OmegaConf.to_container(cfg, resolve=True)
    procs = [
        start.Process(target=_worker, args=(r, world, store.port, container, run_dir))
        for r in range(1, world)
    ]
    started = time.monotonic()
    for p in procs:
        p.start()
    ok = False
    try:
        wait_for_workers(store, procs)
        ready_s = time.monotonic() - started  # qe.bench point reads this line
        logging.getLogger("qe").info("%d worker processes ready in %.2f s", len(procs), ready_s)
        context = init_group(0, world, store, parts.launch.worker_timeout_s)
        context.exit_codes = lambda: {rank: p.exitcode for rank, p in enumerate(procs, start=1)}
        trainer = run_rank(cfg, run_dir, parts, context, state)
        ok = True
    finally:
        close_group()
        for p in procs:  # after a failure or a stop, workers may wait on rank 0: do not wait long
            if not ok and is_stopped(p.pid):  # a frozen worker ends only when killed
                p.kill()
            p.join(timeout=60 if ok else 5)
            if p.exitcode is None:
                p.kill()
    failed = [p.exitcode for p in procs if p.exitcode]
    if failed:
        raise RuntimeError(f"worker processes exited with codes {failed}")
    return trainer
