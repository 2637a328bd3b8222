"""Environments of the framework, registered with gymnasium on import.

PyBullet robots (the paper's tasks, ``qe.envs.bullet``): ``qe/Ant-v0``, ``qe/Humanoid-v0``,
``qe/DirectionalAnt-v0``, ``qe/DirectionalHumanoid-v0``, ``qe/DeceptiveAnt-v0``, ``qe/DeceptiveHumanoid-v0``.
MuJoCo robots (gymnasium's ``Ant-v5`` and ``Humanoid-v5`` with the same semantics, ``qe.envs.mujoco``; the
``[mujoco]`` extra): ``qe/MujocoAnt-v0``, ``qe/MujocoHumanoid-v0``, ``qe/DirectionalMujocoAnt-v0``,
``qe/DirectionalMujocoHumanoid-v0``, ``qe/DeceptiveMujocoHumanoid-v0``, ``qe/MujocoAntMaze-v0``.
Point robots (fast, vectorised, ``qe.envs.point``): ``PointEnv`` (TorchRL, a batch of robots) and
gymnasium ids ``qe/Point-v0``, ``qe/DirectionalPoint-v0``, ``qe/DeceptivePoint-v0``: the robot of
``PointWorld``'s defaults (the configs' robot), the last in ``PAPER_TRAP``. Nothing here reads a config file.
"""

import inspect

from gymnasium.envs.registration import register, registry

from .point import PAPER_TRAP, PointEnv, PointGymEnv, PointWorld, Trap, TrapShape


def point_robot(**overrides) -> dict:
    """The point robot's settings: ``PointWorld``'s defaults (the configs' robot), with ``overrides``.

    Args:
        **overrides (Any): settings that replace the defaults (``directional=True``, ``trap=...``).

    Returns:
        ``PointGymEnv``'s keyword arguments, every one of ``PointWorld``'s.
    """
    parameters = inspect.signature(PointWorld).parameters.values()
    return {**{p.name: p.default for p in parameters}, **overrides}


def paper_trap() -> TrapShape:
    """The paper's trap, ``PAPER_TRAP``.

    Returns:
        The trap's shape.
    """
    return PAPER_TRAP


_POINT = "qe.envs.point:PointGymEnv"
_WALKER = "qe.envs.bullet.walker:WalkerEnv"
_IDS = {
    "qe/Point-v0": (_POINT, point_robot()),
    "qe/DirectionalPoint-v0": (_POINT, point_robot(directional=True)),
    "qe/DeceptivePoint-v0": (_POINT, point_robot(trap=paper_trap())),
}
for _robot in ("Ant", "Humanoid"):
    _IDS[f"qe/{_robot}-v0"] = (_WALKER, {"robot": _robot.lower()})
    _IDS[f"qe/Directional{_robot}-v0"] = (_WALKER, {"robot": _robot.lower(), "directional": True})
    _IDS[f"qe/Deceptive{_robot}-v0"] = (_WALKER, {"robot": _robot.lower(), "deceptive": True})
_MUJOCO = "qe.envs.mujoco:MujocoTask"  # gymnasium's MuJoCo robots: needs the [mujoco] extra when made
for _robot in ("Ant", "Humanoid"):
    _IDS[f"qe/Mujoco{_robot}-v0"] = (_MUJOCO, {"robot": _robot.lower()})
    _IDS[f"qe/DirectionalMujoco{_robot}-v0"] = (_MUJOCO, {"robot": _robot.lower(), "directional": True})
_IDS["qe/DeceptiveMujocoHumanoid-v0"] = (_MUJOCO, {"robot": "humanoid", "deceptive": True})
_IDS["qe/MujocoAntMaze-v0"] = (_MUJOCO, {"robot": "ant", "maze": True})
for _id, (_entry, _kwargs) in _IDS.items():
    if _id not in registry:
        register(id=_id, entry_point=_entry, kwargs=_kwargs)

BULLET_IDS = [i for i, (entry, _) in _IDS.items() if entry == _WALKER]
MUJOCO_IDS = [i for i, (entry, _) in _IDS.items() if entry == _MUJOCO]


def registry_kwargs(env_id: str) -> dict:
    """The keyword arguments an id of this package is registered with.

    Args:
        env_id: one of this package's gymnasium ids (``qe/DeceptiveAnt-v0``).

    Returns:
        A copy of its keyword arguments.
    """
    return dict(_IDS[env_id][1])


__all__ = [
    "BULLET_IDS",
    "MUJOCO_IDS",
    "registry_kwargs",
    "point_robot",
    "paper_trap",
    "PAPER_TRAP",
    "PointEnv",
    "PointGymEnv",
    "PointWorld",
    "Trap",
    "TrapShape",
]
