#!/usr/bin/env python3
"""Command-line start-up: ``slewopt --help`` and ``slewopt check`` against a bare interpreter.

Each command runs ``--repeat`` times in a fresh process (the median wall time is kept); the
baseline, measured in the same run, is ``python -c pass`` (the interpreter's own start) and
``python -c "import numpy"``. Printed: the times, their ratios to the baseline, and the aims
(``--help`` under 0.5 s, ``check`` under 1.5 s on 2 cores). Nothing is asserted: run it on an
otherwise idle machine (the load average is printed).

Run: ``.venv/bin/python bench/bench_cli.py [--repeat 7]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = str(ROOT / "problems" / "tamu1991.toml")


def wall(cmd: list[str], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    n = ap.parse_args().repeat
    py = sys.executable
    cli = [py, "-m", "slewopt.cli.main"]
    print(f"load average at the start: {os.getloadavg()[0]:.2f}; median of {n} runs each")
    base = wall([py, "-c", "pass"], n)
    numpy = wall([py, "-c", "import numpy"], n)
    print(f"  python -c pass            {base:6.3f} s")
    print(f"  python -c 'import numpy'  {numpy:6.3f} s")
    for what, cmd, aim in (("slewopt --help", [*cli, "--help"], 0.5),
                           ("slewopt check PROBLEM", [*cli, "check", PROBLEM], 1.5),
                           ("slewopt check --help", [*cli, "check", "--help"], 1.5)):
        t = wall(cmd, n)
        print(f"  {what:24s}  {t:6.3f} s  ({t / base:.1f} x the bare interpreter; aim "
              f"{aim:g} s: {'met' if t < aim else 'NOT met'})")


if __name__ == "__main__":
    main()
