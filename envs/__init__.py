"""Environments of the framework, registered with gymnasium on import.

Point robots (fast, vectorised): ``PointEnv`` (TorchRL, a batch of robots) and gymnasium ids
``qe/Point-v0``, ``qe/DirectionalPoint-v0``, ``qe/DeceptivePoint-v0``.
"""

from gymnasium.envs.registration import register, registry

from .point import PointEnv, PointGymEnv, PointWorld, Trap

_POINT = "envs.point:PointGymEnv"
_IDS = {
    "qe/Point-v0": {},
    "qe/DirectionalPoint-v0": {"directional": True},
    "qe/DeceptivePoint-v0": {"trap": Trap()},
}
for _id, _kwargs in _IDS.items():
    if _id not in registry:
        register(id=_id, entry_point=_POINT, kwargs=_kwargs)

__all__ = ["PointEnv", "PointGymEnv", "PointWorld", "Trap"]
