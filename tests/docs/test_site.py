"""The documentation site builds offline with warnings as errors (``make docs`` also executes
the notebooks; here they are rendered unexecuted: the notebook tests execute them)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("sphinx")
pytest.importorskip("myst_nb")

ROOT = Path(__file__).resolve().parents[2]


def test_site_builds_without_warnings(tmp_path):
    env = dict(os.environ, SLEWOPT_DOCS_EXECUTE="0")
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b",
                           "html", "-d", str(tmp_path / "doctrees"), str(ROOT / "docs"),
                           str(tmp_path / "html")], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr[-4000:]
    html = tmp_path / "html"
    for page in ("index", "getting-started", "guides/mintime", "guides/python",
                 "api/front-door", "api/results", "paper-notes", "notebooks/minimum_time"):
        assert (html / f"{page}.html").is_file(), page
    # the guides carry the README's sections, the API pages the docstrings
    assert "costate continuation" in (html / "guides" / "mintime.html").read_text()
    front = (html / "api" / "front-door.html").read_text()
    assert "min_time" in front and "Solve the minimum-time rest-to-rest slew" in front
    assert "Table 1" in (html / "paper-notes.html").read_text()
