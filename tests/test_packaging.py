"""What installing the project puts on the path: one top-level name, qe, with the repository's objectives/,
envs/ and conf/ inside it as qe.objectives, qe.envs and qe.conf."""

import subprocess
import sys

import setuptools
from setuptools.config.pyprojecttoml import read_configuration

from tests.conftest import ROOT


def test_the_distribution_installs_one_top_level_name_with_the_folders_inside_it():
    config = read_configuration(ROOT / "pyproject.toml", expand=False)["tool"]["setuptools"]
    packages = setuptools.find_packages(str(ROOT), **config["packages"]["find"])
    assert {p.split(".")[0] for p in packages} == {"qe"}
    assert {"qe.objectives", "qe.envs", "qe.envs.point", "qe.envs.mujoco", "qe.conf"} <= set(packages)
    assert config["package-data"] == {"qe.conf": ["**/*.yaml"]}
    for name in ("objectives", "envs", "conf"):  # the repository keeps its folders; qe's entries link them
        link = ROOT / "qe" / name
        assert link.is_symlink() and link.resolve() == (ROOT / name).resolve()


def test_no_generic_name_is_importable_outside_the_repository(tmp_path):
    script = (
        "import importlib.util, qe.objectives, qe.envs, qe.conf\n"
        "print([n for n in ('objectives', 'envs', 'conf') if importlib.util.find_spec(n) is not None])\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
