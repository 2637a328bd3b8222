"""N MuJoCo worlds of one ``mujoco_warp.Data`` on one warp device: ``WarpWorlds``, the physics of
``WarpEnv`` (the env's step is ``frame_skip`` calls of ``mujoco_warp.step`` then
``mujoco_warp.rne_postconstraint``, as ``qe.envs.mujoco.InPlaceStep`` calls ``mj_step`` and
``mj_rnePostConstraint``).

The worlds' arrays are read and written as torch tensors sharing warp's memory (``wp.to_torch``): on the CPU
device they are host tensors, on a GPU device tensors of that GPU, never copied to the host here. Where the
device is a GPU, torch's stream is synchronised before warp launches and warp's after, so the two libraries
never race on the shared arrays; the step's launches are captured once as a CUDA graph (``graph``; not yet
run on a GPU in this project's tests).
"""

from __future__ import annotations

import mujoco
import torch

#: the ``mujoco_warp.Data`` arrays read or written as torch tensors (each (N, ...) over the worlds)
VIEWS = (
    "qpos", "qvel", "ctrl", "xpos", "xipos", "cfrc_ext", "cinert", "cvel", "qfrc_actuator",
    "qacc_warmstart", "time",
)  # fmt: skip


def warp_solver(model: mujoco.MjModel) -> bool:
    """Switch a model using PGS, which MuJoCo Warp does not implement, to the Newton solver (in place).

    gymnasium's ``Humanoid-v5`` asks for PGS; ``mujoco_warp.put_model`` refuses it. Newton is the solver
    MuJoCo and MuJoCo Warp default to; the C comparison of ``tests/envs/test_warp.py`` steps the same
    switched model.

    Args:
        model: the C MuJoCo model, changed in place.

    Returns:
        Whether the solver was changed.
    """
    if model.opt.solver == mujoco.mjtSolver.mjSOL_PGS:
        model.opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
        return True
    return False


class WarpWorlds:
    """``nworld`` copies of one C MuJoCo model's world in one ``mujoco_warp.Data`` on ``device``, their
    arrays as torch tensors (the names of ``VIEWS``, attributes of this object).

    Args:
        model: the C MuJoCo model (a PGS solver is refused: ``warp_solver`` switches it first).
        data: a C MuJoCo data of ``model``, copied into every world.
        nworld: the number of worlds N, at least 1.
        frame_skip: the physics steps of one env step.
        device: the warp device (``cpu``, ``cuda:0``, ...).
        nconmax: the contacts allocated per world (``mujoco_warp.put_data``'s ``nconmax``).
        njmax: the constraint rows allocated per world (``mujoco_warp.put_data``'s ``njmax``).
        graph: whether to capture the step as a CUDA graph where the device is a GPU.

    Raises:
        ValueError: ``nworld`` below 1.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        nworld: int,
        frame_skip: int,
        device: str = "cpu",
        nconmax: int = 64,
        njmax: int = 256,
        graph: bool = True,
    ) -> None:
        import warp as wp

        wp.config.quiet = True  # warp prints a line per kernel module it loads: kept out of a run's output
        wp.config.log_level = getattr(wp, "LOG_WARNING", 30)  # (what warp 1.20 reads; warnings stay)
        import mujoco_warp as mjw  # (after: importing it initialises warp, which prints unless quiet)

        if nworld < 1:
            raise ValueError(f"nworld={nworld} is not allowed; it must be at least 1")
        self.wp, self.mjw = wp, mjw
        self.device = wp.get_device(device)
        self.torch_device = wp.device_to_torch(self.device)
        self.frame_skip, self.nworld = frame_skip, nworld
        with wp.ScopedDevice(self.device):
            self.model = mjw.put_model(model)
            self.model.opt.warn_overflow = 0  # no print a step: overflowed() reads the bits, said once
            self.data = mjw.put_data(model, data, nworld=nworld, nconmax=nconmax, njmax=njmax)
        for name in VIEWS:
            setattr(self, name, wp.to_torch(getattr(self.data, name)))
        self.nconmax, self.njmax = nconmax, njmax
        #: each world's overflow bits, mujoco_warp's ``Data.overflow`` (set by a step, kept until cleared)
        self.overflow = wp.to_torch(self.data.overflow)
        self.dropping = int(
            mjw.OverflowType.NEFC | mjw.OverflowType.BROADPHASE | mjw.OverflowType.NARROWPHASE
            | mjw.OverflowType.CCD
        )  # fmt: skip
        self.graph = None
        if graph and self.device.is_cuda:  # compiled by a first step, then captured (reset later)
            self._launch()
            with wp.ScopedDevice(self.device), wp.ScopedCapture() as capture:
                self._launch()
            self.graph = capture.graph

    def _launch(self) -> None:
        with self.wp.ScopedDevice(self.device):
            for _ in range(self.frame_skip):
                self.mjw.step(self.model, self.data)
            self.mjw.rne_postconstraint(self.model, self.data)

    def step(self) -> None:
        """One env step of every world: ``frame_skip`` physics steps from the current ``ctrl``, then the
        contact forces ``cfrc_ext`` (``rne_postconstraint``)."""
        cuda = self.device.is_cuda
        if cuda:
            torch.cuda.current_stream(self.torch_device).synchronize()
        if self.graph is not None:
            self.wp.capture_launch(self.graph)
        else:
            self._launch()
        if cuda:
            self.wp.synchronize_device(self.device)

    def overflowed(self) -> torch.Tensor:
        """The worlds whose contacts or constraints outgrew what was allocated (``nconmax`` contacts,
        ``njmax`` constraint rows a world) since the last ``clear_overflow``: MuJoCo Warp drops the excess,
        so their physics is not MuJoCo's. One read of a (N,) array (a host sync on a GPU).

        Returns:
            A bool tensor (N,) on the CPU.
        """
        return (self.overflow & self.dropping).cpu() != 0

    def clear_overflow(self) -> None:
        """Forget the overflows seen so far (``overflowed``)."""
        self.overflow.zero_()

    def set_state(self, rows: torch.Tensor, qpos: torch.Tensor, qvel: torch.Tensor) -> None:
        """Put the worlds ``rows`` in the state (qpos, qvel) with no solver warm start, zero controls and
        time, as ``mj_resetData`` then setting the state leaves a C MuJoCo world.

        Args:
            rows: the worlds' indices, an int64 tensor (R,).
            qpos: their positions, (R, nq).
            qvel: their velocities, (R, nv).
        """
        rows = rows.to(self.torch_device)
        self.qpos[rows] = qpos.to(self.torch_device, self.qpos.dtype)
        self.qvel[rows] = qvel.to(self.torch_device, self.qvel.dtype)
        self.qacc_warmstart[rows] = 0.0
        self.ctrl[rows] = 0.0
        self.time[rows] = 0.0
