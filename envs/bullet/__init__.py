"""The paper's PyBullet locomotion tasks: Ant and Humanoid, plain, directional and deceptive."""

import contextlib
import os
import sys


@contextlib.contextmanager
def c_stdout_closed():
    """The process's standard output (file descriptor 1) sent to the null device, for C code that prints
    to it: pybullet prints its build time when it is imported, one line in every run's output."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


with c_stdout_closed():
    import pybullet  # noqa: F401  (imported once here, quietly; the modules below reuse it)

from .robots import ANT, HUMANOID, ROBOTS, Box, RobotSpec  # noqa: E402
from .walker import WalkerEnv  # noqa: E402

__all__ = ["ANT", "HUMANOID", "ROBOTS", "Box", "RobotSpec", "WalkerEnv"]
