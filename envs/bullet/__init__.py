"""The paper's PyBullet locomotion tasks: Ant and Humanoid, plain, directional and deceptive."""

from .robots import ANT, HUMANOID, ROBOTS, Box, RobotSpec
from .walker import WalkerEnv

__all__ = ["ANT", "HUMANOID", "ROBOTS", "Box", "RobotSpec", "WalkerEnv"]
