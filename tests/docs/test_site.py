"""The docs site builds with ``--strict``: no broken link, no missing page, no unresolved reference."""

import os
import subprocess
import sys

from tests.conftest import ROOT


def test_the_site_builds_strictly(tmp_path):
    cmd = [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300,
                         env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    assert (tmp_path / "site" / "reference" / "strategies" / "index.html").exists()
    page = (tmp_path / "site" / "how-to" / "objective" / "index.html").read_text()
    assert "Spread" in page and "median" in page  # the example file, included into the page
