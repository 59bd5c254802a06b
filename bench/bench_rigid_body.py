#!/usr/bin/env python3
"""Time the minimum-time rigid-body benchmarks (Betts 2010; Bilimoria & Wie 1993) end to end.

Runs ``slewopt.min_time`` on ``problems/betts_reorientation.toml`` and
``problems/bilimoria_wie.toml`` (default starts and mesh) and prints, for each, the wall and CPU
seconds, the 1-minute load average, ``tf``, its relative difference from the published value
(Betts: 28.6304077 s) or its shortfall below the eigenaxis time, and whether it was verified.

Run: ``.venv/bin/python bench/bench_rigid_body.py``
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import slewopt

ROOT = Path(__file__).resolve().parents[1]
BETTS_TF = 28.6304077


def main() -> None:
    for name in ("betts_reorientation", "bilimoria_wie"):
        wall, cpu = time.perf_counter(), time.process_time()
        r = slewopt.min_time(ROOT / "problems" / f"{name}.toml")
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        d = r.to_dict()
        ref = (f"{d['tf'] / BETTS_TF - 1:+.2e} relative to 28.6304077 s"
               if name.startswith("betts") else
               f"{d['shorter_percent']:.3f} % below the eigenaxis {d['tf_eigenaxis']:.6f} s")
        print(f"{name:<20s} tf = {d['tf']:.10f} s ({ref}), verified {d['verified']}: "
              f"{wall:.2f} s wall, {cpu:.2f} s CPU, load {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
