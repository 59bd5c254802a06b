"""Spec files for the sweep tests, written next to a copy-free reference to the repo's
problem files."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TAMU = ROOT / "problems" / "tamu1991.toml"


@pytest.fixture
def write_spec(tmp_path):
    """``write_spec(text, name)`` -> path of a spec whose ``problem`` is tamu1991."""

    def write(body: str, name: str = "spec.toml", job: str = "modes") -> Path:
        path = tmp_path / name
        path.write_text(f'problem = "{TAMU}"\njob = "{job}"\n{body}', encoding="utf-8")
        return path

    return write
