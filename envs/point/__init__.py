"""A point robot in the plane: the robots' task semantics at a fraction of the cost.

The robot starts at rest at the origin, facing +x, and drives for ``max_steps`` steps. Its reach (the
farthest an episode can go) is ``max_steps × speed``. Fitness is the final x (directional variant: the
final position projected on the episode's direction); the behaviour characterization (BC) is the final
(x, y). The deceptive variant puts a U-shaped trap, open towards the start, in the way of straight
progress: going straight ends at the trap's front wall, and escaping needs a detour sideways first.

One job a module:

- ``qe.envs.point.trap``: the trap's geometry (``TrapShape``, ``Trap``, ``PAPER_TRAP``);
- ``qe.envs.point.dynamics``: the five dynamics (``DYNAMICS``) and the compiled step of K robots, walls
  included;
- ``qe.envs.point.world``: the robots' state (``PointState``) and world (``PointWorld``, whose signature holds
  the configs' defaults);
- ``qe.envs.point.torchrl_env``: ``PointEnv``, a TorchRL env over a batch of robots (one per offspring);
- ``qe.envs.point.gym_env``: ``PointGymEnv``, the same robot as a single gymnasium env.

This package re-exports their public names, the import path users and the docs use
(``from qe.envs.point import PointWorld``); each is defined in its module alone.
"""

from .dynamics import DYNAMICS, SATURATION, UNBOUNDED, UNICYCLES
from .gym_env import PointGymEnv
from .torchrl_env import PointEnv
from .trap import PAPER_TRAP, Trap, TrapShape
from .world import DIRECTIONS, PointState, PointWorld, episode_direction

__all__ = [
    "DIRECTIONS",
    "DYNAMICS",
    "PAPER_TRAP",
    "SATURATION",
    "UNBOUNDED",
    "UNICYCLES",
    "PointEnv",
    "PointGymEnv",
    "PointState",
    "PointWorld",
    "Trap",
    "TrapShape",
    "episode_direction",
]
