"""Sphinx configuration of the slewopt documentation (``make docs``; offline, warnings are
errors).

Sphinx with MyST (the guides are Markdown, like the README they share sections with), autodoc
and napoleon for the numpydoc-style docstrings (their agreement with the signatures is checked
by ``tests/docs/test_docstrings.py``), and MyST-NB for the notebooks (jupytext percent scripts).
``SLEWOPT_DOCS_EXECUTE=0`` renders the notebooks without running them (the test suite's build);
``make docs`` runs them with small settings and shows their figures.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import slewopt  # noqa: E402

project = "slewopt"
author = "The slewopt developers"
copyright = "2026, The slewopt developers"
release = version = slewopt.__version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
]
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}
nb_custom_formats = {".py": ["jupytext.reads", {"fmt": "py:percent"}]}
nb_execution_mode = "force" if os.environ.get("SLEWOPT_DOCS_EXECUTE", "1") != "0" else "off"
nb_execution_timeout = 900
nb_execution_raise_on_error = True
os.environ.setdefault("SLEWOPT_NOTEBOOK_QUICK", "1")
os.environ.setdefault("SLEWOPT_PROGRESS", "lines")

myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3
# the guides include README sections, whose headings start below the page's title
suppress_warnings = ["myst.header"]

autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_typehints = "description"
autodoc_member_order = "bysource"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = True  # dataclass "Attributes" as fields, not a second description

exclude_patterns = ["_build", "**.ipynb_checkpoints", "conf.py"]
html_theme = "furo"
html_title = f"slewopt {release}"
html_static_path: list[str] = []
