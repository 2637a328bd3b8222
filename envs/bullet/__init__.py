"""The paper's PyBullet locomotion tasks: Ant and Humanoid, plain, directional and deceptive."""

import contextlib
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def c_output_closed() -> Iterator[None]:
    """The process's standard error and output (file descriptors 2 and 1) sent to the null device, for C
    code that prints to them: pybullet prints its build time when it is imported, one line in every run's
    output. Python's own errors still reach the caller as exceptions.

    Yields:
        None: inside the block, what C code writes to either descriptor is dropped.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    try:
        with open(os.devnull, "wb") as null:
            for fd in saved:
                os.dup2(null.fileno(), fd)
        yield
    finally:
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)


with c_output_closed():
    import pybullet  # noqa: F401  (imported once here, quietly; the modules below reuse it)

from .robots import ANT, HUMANOID, ROBOTS, Box, RobotSpec  # noqa: E402
from .walker import WalkerEnv  # noqa: E402

__all__ = ["ANT", "HUMANOID", "ROBOTS", "Box", "RobotSpec", "WalkerEnv"]
