"""Every notebook (a jupytext percent script) executes as a notebook, with figures inline.

The notebooks are stored as ``# %%`` percent scripts (reviewable diffs, no outputs in git). The
test converts each with jupytext and executes it under nbclient on a real IPython kernel, as
Jupyter would, with small settings (``SLEWOPT_NOTEBOOK_QUICK=1``), then checks that no cell
failed, that the figures are inline (``image/png`` outputs) and that the run wrote nothing into
the repository.
"""

import os
import subprocess
from pathlib import Path

import pytest

jupytext = pytest.importorskip("jupytext")
nbclient = pytest.importorskip("nbclient")

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.py"))
#: the least number of inline figures each notebook shows
FIGURES = {"minimum_time": 2, "compare_profiles": 2, "tune_gains": 2, "paper": 5}


def test_one_notebook_per_job():
    assert {p.stem for p in NOTEBOOKS} == set(FIGURES)
    for p in NOTEBOOKS:
        text = p.read_text()
        assert text.startswith("# ---\n# jupyter:\n#   jupytext:")
        assert "format_name: percent" in text
        assert text.count("# %% [markdown]") >= 2 and text.count("\n# %%\n") >= 2
        assert "import slewopt\n" in text, f"{p.name} does not use the front door"


def _untracked() -> set[str]:
    out = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=ROOT,
                         capture_output=True, text=True, check=False)
    return set(out.stdout.splitlines()) if out.returncode == 0 else set()


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_executes_with_inline_figures(path, monkeypatch):
    monkeypatch.setenv("SLEWOPT_NOTEBOOK_QUICK", "1")
    monkeypatch.setenv("SLEWOPT_PROGRESS", "lines")
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the kernel's inline backend
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(
        [str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    before = _untracked()
    nb = jupytext.read(path)
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(path.parent)}})
    client.execute()  # raises CellExecutionError, with the cell and its traceback, on failure
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= FIGURES[path.stem], (
        f"{path.name}: {len(images)} inline figures, expected >= {FIGURES[path.stem]}")
    assert not [o for o in outputs if o.get("output_type") == "error"]
    assert _untracked() == before, f"{path.name} wrote into the repository"
