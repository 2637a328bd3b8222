"""What a run will cost, estimated before it starts: memory per process and the size of a generation.

A config that cannot fit in memory (a noise table or a policy far larger than intended) is refused with
the figures, before anything is allocated, instead of failing minutes later; a generation so large that
it would run for hours without a row is announced with its size (and, where the task measured its speed
at start-up, its duration).
"""

from __future__ import annotations

import logging
import os

log = logging.getLogger("qe")

GB = 1e9
FLOAT32 = 4
PER_OFFSPRING = 64  # bytes a generation keeps per offspring: noise index and sign, seeds, results, utility
WARN_STEPS = 1e9  # env steps per worker in one generation above which the run says so
WARN_SECONDS = 3600.0  # an estimated generation above this is announced too


def available_memory() -> int | None:
    """Bytes this machine can still give (``MemAvailable``, capped by a cgroup's limit), None if unknown.

    Returns:
        The bytes, or None.
    """
    found = []
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    found.append(int(line.split()[1]) * 1024)
    except OSError:
        pass
    try:
        with open("/sys/fs/cgroup/memory.max") as f:
            limit = f.read().strip()
        with open("/sys/fs/cgroup/memory.current") as f:
            used = int(f.read().strip())
        if limit != "max":
            found.append(int(limit) - used)
    except (OSError, ValueError):
        pass
    return min(found) if found else None


def refuse_if_too_large(items: dict[str, tuple[float, str]], processes: int) -> None:
    """``ValueError`` naming the items (name: bytes per process, the config keys that set it) when
    ``processes`` of them exceed what this machine has available.

    Args:
        items: {name: (bytes per process, the config keys that set it)}.
        processes: how many processes share this machine's memory.

    Raises:
        ValueError: more than is available, naming the largest items and what to lower.
    """
    available = available_memory()
    per_process = sum(size for size, _ in items.values())
    if available is None or per_process * processes <= available:
        return
    parts = ", ".join(f"{name} {size / GB:.2f} GB" for name, (size, _) in items.items() if size >= 0.005 * GB)
    largest = max(items.values())[1]
    if processes > 1:
        need = (
            f"a generation needs about {per_process / GB:.1f} GB per process ({parts}); {processes} "
            f"processes need {per_process * processes / GB:.1f} GB"
        )
    else:
        need = f"a generation needs about {per_process / GB:.1f} GB ({parts})"
    raise ValueError(f"{need}, and this machine has {available / GB:.1f} GB available: lower {largest}")


def check_generation(
    task, population: int, params: int, agents: int, noise_size: int, processes: int
) -> None:
    """Every process's working memory for a generation, against what is available: the noise table,
    the task's own (``Task.memory_bytes``), the agents' centres and optimizer states, and what is kept
    per offspring.

    Args:
        task (Task): the run's task (``Task.memory_bytes``).
        population: the number of offspring P.
        params: the policy's number of parameters D.
        agents: how many centres the strategy keeps.
        noise_size: the noise table's number of values.
        processes: how many processes share this machine's memory.

    Raises:
        ValueError: more than is available (``refuse_if_too_large``).
    """
    items = {
        "the noise table": (noise_size * FLOAT32, "noise.size"),
        task.memory_items[0]: (task.memory_bytes(), task.memory_items[1]),
        "centres and optimizer states": (agents * 4 * params * FLOAT32, "the policy's size"),
        "per-offspring results": (population * PER_OFFSPRING, "population"),
    }
    refuse_if_too_large(items, processes)


def announce_size(task, jobs: int, workers: int) -> None:
    """A generation of more than ``WARN_STEPS`` env steps per worker, or estimated at more than
    ``WARN_SECONDS``, is announced with its figures (a long first generation then says why it is long).

    Args:
        task (Task): the run's task (its ``episode_steps`` and ``steps_per_s``).
        jobs: the episodes of a generation (the population).
        workers: the processes that share them.
    """
    most = task.episode_steps
    if most is None:
        return
    steps = jobs * most / workers
    rate = task.steps_per_s
    seconds = steps / rate if rate else None
    if steps <= WARN_STEPS and (seconds is None or seconds <= WARN_SECONDS):
        return
    speed = (
        f"; at the {rate:,.0f} env steps/s measured at start-up, about {seconds / 60:,.0f} min"
        if rate
        else ""
    )
    log.warning(
        f"a generation is up to {jobs:,} episodes of {most:,} steps, {steps:,.0f} env steps per worker on "
        f"{workers} worker{'s' if workers > 1 else ''}{speed}"
    )


def processes_here(workers: int) -> int:
    """How many processes of the run share this machine's memory (torchrun: its local world).

    Args:
        workers: the run's processes, where torchrun does not say.

    Returns:
        ``LOCAL_WORLD_SIZE``, or ``workers``.
    """
    return int(os.environ.get("LOCAL_WORLD_SIZE", workers))
