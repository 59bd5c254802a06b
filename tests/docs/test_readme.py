"""The "Using it from Python" section of GUIDE.md runs as written (every python block, in order,
in one namespace, from the repository root)."""

import os
import re
from pathlib import Path

import matplotlib

ROOT = Path(__file__).resolve().parents[2]


def _blocks() -> list[str]:
    text = (ROOT / "GUIDE.md").read_text()
    section = text.split("## Using it from Python", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, re.S)


def test_the_section_has_one_example_per_job():
    code = "\n".join(_blocks())
    for job in ("load_problem", "simulate", "min_time", "compare", "tune", "validate",
                "load_result", "surfaces", "reference"):
        assert f"slewopt.{job}(" in code, job


def test_the_readme_examples_run(capsys):
    matplotlib.use("Agg")
    here = os.getcwd()
    os.chdir(ROOT)
    try:
        ns: dict = {}
        for block in _blocks():
            exec(compile(block, "GUIDE.md", "exec"), ns)
    finally:
        os.chdir(here)
    out = capsys.readouterr().out
    assert out.startswith("tamu1991: law II, gains 3000, 800, 0; realistic")
    assert ns["opt"].certified and ns["check"].verdict
    assert ns["again"].summary() == ns["run"].summary()
