"""torch.distributed (gloo, CPU) process groups: from torchrun's environment, or started here.

``python train.py workers=N`` starts N − 1 worker processes beside this one on loopback; under
``torchrun`` (one machine or several) the group comes from the environment it sets.
"""

from __future__ import annotations

import os
import socket
from dataclasses import dataclass

import torch
import torch.distributed as dist


@dataclass
class DistContext:
    """This process's place in the group and the group's key-value store."""

    rank: int
    world: int
    store: object

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    def all_gather(self, obj) -> list:
        out = [None] * self.world
        dist.all_gather_object(out, obj)
        return out

    def barrier(self) -> None:
        dist.barrier()


def under_torchrun() -> bool:
    return "WORLD_SIZE" in os.environ and "RANK" in os.environ


def init_group(rank: int | None = None, world: int | None = None, address: str | None = None) -> DistContext:
    """Join a gloo group: from torchrun's environment, or at ``address`` (tcp://host:port) as ``rank``."""
    if not dist.is_initialized():
        if address is None:
            dist.init_process_group("gloo")
        else:
            dist.init_process_group("gloo", init_method=address, rank=rank, world_size=world)
    store = dist.distributed_c10d._get_default_store()
    return DistContext(dist.get_rank(), dist.get_world_size(), store)


def close_group() -> None:
    if dist.is_initialized():
        dist.destroy_process_group()


def free_address() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp://127.0.0.1:{s.getsockname()[1]}"


def resolve_workers(workers: int | str) -> int:
    """``auto`` = the cores this process may use; otherwise the number given (>= 1)."""
    if workers == "auto":
        return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    n = int(workers)
    if n < 1:
        raise ValueError(f"workers must be >= 1 or 'auto', got {workers}")
    return n


def single_thread_per_worker(world: int) -> None:
    """With one worker per core, each process computes on one thread."""
    if world > 1:
        torch.set_num_threads(1)
