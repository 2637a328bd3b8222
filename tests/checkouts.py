"""A second checkout of this code, as another node, or the same one after an edit, would run it."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

from qe.run.identity import CODE_PACKAGES, sources_digest
from tests.conftest import ROOT

# What a run of train.py imports and reads: qe (its links to objectives/, envs/ and conf/ kept as links),
# the folders they point to, train.py and pyproject.toml.
COPIED = (*CODE_PACKAGES, "objectives", "envs", "conf", "train.py", "pyproject.toml")
EDITED = "qe/shaping.py"
DOCSTRING = '"""Rank-based fitness shaping shared by objectives and rankers."""'
EDITED_DOCSTRING = '"""Rank-based fitness shaping shared by objectives and rankers (edited)."""'


def other_checkout(where: Path, edit: tuple[str, str] | None = (DOCSTRING, EDITED_DOCSTRING)) -> Path:
    """This checkout's packages, config and ``train.py`` copied to ``where``, with ``edit`` (old, new)
    made in ``EDITED``: by default its docstring, as a researcher edits code between a stop and a
    resume; None: no edit. Returns ``where``."""
    for name in COPIED:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, where / name, symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(source, where / name)
    if edit is not None:
        old, new = edit
        text = (where / EDITED).read_text()
        assert text.count(old) == 1, f"{EDITED} no longer holds {old!r} once"
        (where / EDITED).write_text(text.replace(old, new))
    return where


def sources_of(checkout: Path) -> str:
    """``sources_digest`` of the code packages in ``checkout``."""
    return sources_digest([checkout / name for name in CODE_PACKAGES])


def env_of(checkout: Path) -> dict[str, str]:
    """This process's environment with ``checkout``'s packages first on the path (before the installed
    ones)."""
    return {**os.environ, "PYTHONPATH": str(checkout)}


def run_from(checkout: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python train.py *args`` of ``checkout``, run there on its own packages."""
    return subprocess.run(
        [sys.executable, str(checkout / "train.py"), *args],
        cwd=checkout,
        env=env_of(checkout),
        capture_output=True,
        text=True,
        timeout=timeout,
    )
