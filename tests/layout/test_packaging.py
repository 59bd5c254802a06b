"""Packaging: one version source, the typing marker and the licence ship with the package."""

from importlib import metadata
from pathlib import Path

import slewopt

ROOT = Path(__file__).resolve().parents[2]


def test_one_version_source():
    assert metadata.version("slewopt") == slewopt.__version__
    assert 'dynamic = ["version"]' in (ROOT / "pyproject.toml").read_text()


def test_typed_marker_and_licence():
    assert (Path(slewopt.__file__).parent / "py.typed").is_file()
    assert "MIT License" in (ROOT / "LICENSE").read_text()
    assert metadata.metadata("slewopt")["License-Expression"] == "MIT"
