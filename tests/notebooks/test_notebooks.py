"""Every notebook (a jupytext percent script) runs end to end with small settings.

The notebooks are stored as ``# %%`` percent scripts, which are plain Python: the test runs
each one in a fresh interpreter (what a kernel does with its cells in order), so a notebook that
breaks fails the suite without a Jupyter stack.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.py"))
OUTPUTS = {"minimum_time": ["minimum_time.png"], "compare_profiles": ["compare_profiles.png"],
           "tune_gains": ["tune.png"], "paper": ["paper/claims.md", "paper/fig8.png"]}


def test_one_notebook_per_job():
    assert {p.stem for p in NOTEBOOKS} == set(OUTPUTS)
    for p in NOTEBOOKS:
        text = p.read_text()
        assert text.startswith("# ---\n# jupyter:\n#   jupytext:")
        assert "format_name: percent" in text
        assert text.count("# %% [markdown]") >= 2 and text.count("\n# %%\n") >= 2


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path, tmp_path):
    env = dict(os.environ, SLEWOPT_NOTEBOOK_QUICK="1", SLEWOPT_NOTEBOOK_OUT=str(tmp_path),
               MPLBACKEND="Agg", PYTHONPATH=os.pathsep.join(
                   [str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, str(path)], cwd=path.parent, env=env,
                          capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in OUTPUTS[path.stem]:
        assert (tmp_path / name).is_file(), name
