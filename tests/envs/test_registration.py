"""``envs/__init__.py``: the gymnasium ids of the point robot are ``PointWorld``'s defaults, which the configs
name too, and importing ``envs`` reads no config file."""

import subprocess
import sys

import gymnasium as gym
from omegaconf import OmegaConf

import qe.envs
from qe.envs import PAPER_TRAP, PointWorld, TrapShape, point_robot
from tests.conftest import ROOT


def test_importing_envs_reads_no_config_file_and_loads_no_config_library():
    code = (
        "import sys\n"
        "opened = []\n"
        "sys.addaudithook(lambda event, args: opened.append(str(args[0])) if event == 'open' else None)\n"
        "import envs\n"
        "print([path for path in opened if path.endswith(('.yaml', '.yml'))])\n"
        "print(sorted(m for m in ('omegaconf', 'hydra', 'conf') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == ["[]", "[]"]


def make_env_settings(*path: str) -> dict:
    """A config file's ``task.make_env`` as written, without its ``_target_``-style keys."""
    node = OmegaConf.load(ROOT.joinpath("conf", *path)).task.make_env
    return {k: v for k, v in OmegaConf.to_container(node).items() if not k.startswith("_")}


def test_the_configs_point_robot_is_the_worlds_defaults_and_the_paper_trap_the_papers():
    assert make_env_settings("base", "point.yaml") == point_robot()  # every setting, the same values
    assert point_robot() == {"max_steps": 350, "speed": 0.1, "dynamics": "soft_reversing_unicycle",
                             "accel": 0.01, "turn_rate": 0.05, "directional": False, "trap": None,
                             "wall_thickness": 0.2, "compliance": 0.5, "diagnostics": False}  # fmt: skip
    trap = make_env_settings("env", "deceptive_point.yaml")["trap"]
    assert TrapShape(**{k: v for k, v in trap.items() if not k.startswith("_")}) == PAPER_TRAP
    assert PointWorld().reach == 35.0  # the paper's Humanoid's walk


def test_the_point_ids_are_registered_with_the_defaults():
    assert gym.spec("qe/Point-v0").kwargs == point_robot()
    assert gym.spec("qe/DirectionalPoint-v0").kwargs == point_robot(directional=True)
    assert gym.spec("qe/DeceptivePoint-v0").kwargs == point_robot(trap=PAPER_TRAP)
    assert qe.envs.paper_trap() is PAPER_TRAP
