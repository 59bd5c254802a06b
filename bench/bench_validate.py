#!/usr/bin/env python3
"""Speed of one Monte Carlo validation task, this tree against a baseline commit, in one run.

The task is the first one of ``problems/sweeps/law2_validation.toml`` (the paper's law II
design, ``D`` plant draws of tamu1991's [uncertainty] in the realistic 75 Hz loop: encoder,
rate filter, gauge noise, bearing friction (Eq 23), saturation), run by
:func:`slewopt.sweep.engine.run_task` exactly as ``slewopt sweep`` runs it. The baseline is
the package as it was at a git revision (``git archive`` of its ``src`` into a temporary
folder). Old and new run alternately, each in a fresh subprocess with one BLAS thread (the two
trees cannot share one interpreter: they are the same package), ``R`` times each; the CPU time
of the task (``time.process_time``, less sensitive than wall time to other jobs on a shared
machine) is the minimum over the repeats. The metric columns of the two are compared: the
largest relative difference per column is printed (round-off expected, not bits: the new loop
sums some dot products in another order).

Run: ``.venv/bin/python bench/bench_validate.py [--draws D] [--repeats R] [--baseline REV]``
(defaults 250, 3, and the commit before the loop speed-up).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "problems" / "sweeps" / "law2_validation.toml"
#: The last commit before the validation-speed work (issue 13, item 1).
BASELINE = "bfad576"

_CHILD = r"""
import dataclasses, json, sys, time
import numpy as np
from slewopt.sweep.engine import run_task
from slewopt.sweep.spec import load_sweep
spec_path, draws, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
task = load_sweep(spec_path).tasks()[0]
task = dataclasses.replace(task, draws=(0, draws, task.draws[2]))
t0, w0 = time.process_time(), time.perf_counter()
rec = run_task(task)
cpu, wall = time.process_time() - t0, time.perf_counter() - w0
if rec["status"] != "ok":
    raise SystemExit(f"task {rec['status']}: {rec['reason']}")
np.savez(out, **{k: np.asarray(v) for k, v in rec["columns"].items()
                 if np.asarray(v).dtype.kind in "fiub"})
print(json.dumps({"cpu": cpu, "wall": wall}))
"""


def baseline_tree(rev: str, folder: Path) -> Path:
    """``src`` of the package at ``rev``, unpacked into ``folder``."""
    tar = folder / "src.tar"
    with open(tar, "wb") as f:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src"], stdout=f, check=True)
    with tarfile.open(tar) as t:
        t.extractall(folder, filter="data")
    return folder / "src"


def run(src: Path, draws: int, out: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(src), "OMP_NUM_THREADS": "1",
           "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    res = subprocess.run([sys.executable, "-c", _CHILD, str(SPEC), str(draws), str(out)],
                         env=env, capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=250, metavar="D")
    ap.add_argument("--repeats", type=int, default=3, metavar="R")
    ap.add_argument("--baseline", default=BASELINE, metavar="REV")
    args = ap.parse_args()
    if args.draws < 1 or args.repeats < 1:
        ap.error("--draws and --repeats must be >= 1")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        trees = {"old": baseline_tree(args.baseline, tmp), "new": ROOT / "src"}
        cpu: dict[str, list[float]] = {"old": [], "new": []}
        for r in range(args.repeats):
            for name, src in trees.items():
                t = run(src, args.draws, tmp / f"{name}.npz")
                cpu[name].append(t["cpu"])
                print(f"repeat {r + 1}: {name}  {t['cpu']:.2f} CPU s  ({t['wall']:.2f} s wall)",
                      file=sys.stderr)
        old, new = np.load(tmp / "old.npz"), np.load(tmp / "new.npz")
        print(f"one validation task of {args.draws} draws ({SPEC.name}, task 0), "
              f"minimum CPU time over {args.repeats} runs each:")
        best = {k: min(v) for k, v in cpu.items()}
        for k in ("old", "new"):
            label = f"baseline {args.baseline}" if k == "old" else "this tree"
            print(f"  {label:18s} {best[k]:7.2f} s   {1e3 * best[k] / args.draws:6.2f} ms per draw")
        print(f"  speed-up old/new: {best['old'] / best['new']:.2f}x")
        print("largest relative difference of each metric column (new against old):")
        for key in old.files:
            a, b = old[key].astype(float), new[key].astype(float)
            if key not in new.files or a.shape != b.shape:
                print(f"  {key}: missing or reshaped in the new table")
                continue
            scale = np.maximum(np.abs(a), 1e-300)
            both = np.isfinite(a) & np.isfinite(b)
            same_inf = np.array_equal(~np.isfinite(a), ~np.isfinite(b))
            rel = float(np.max(np.abs(a - b)[both] / scale[both])) if both.any() else 0.0
            print(f"  {key:28s} {rel:9.2e}" + ("" if same_inf else "  (infinities differ)"))


if __name__ == "__main__":
    main()
