#!/usr/bin/env python3
"""Sweep engines on CPU-bound work: throughput of 1 against 2 Dask workers, and the per-task
overhead of the Dask backend against the local process pool.

Three workloads, built as ``slewopt sweep`` builds them (specs written to a temporary folder,
tasks from :meth:`SweepSpec.tasks`, run by :func:`slewopt.sweep.engine.run_tasks`; results go
to a no-op callback, so the store's disk writes are not timed):

* ``mintime``: N certified minimum-time solves (rigid + 1 mode) over a hub-inertia grid;
* ``validate``: D Monte Carlo draws of the paper's law II design (tamu1991's [uncertainty],
  the options of ``tune --gains``), 250 draws per task;
* overhead: M tiny tasks (``modes`` with 2 elements per beam, a few ms of work each) on the
  local pool and on Dask; per task, wall time / M minus the serial time per task / workers.

The clusters are started before the clock starts (their start-up is printed separately), so
the ratios are of throughput. Timings are printed, never asserted; on a shared machine they
vary with the load.

Run: ``.venv/bin/python bench/bench_sweep.py [--mintime N] [--draws D] [--tiny M]``
(defaults 200, 20000, 200).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from slewopt.sweep.engine import ENGINE_ENV, run_tasks
from slewopt.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[1]
TAMU = ROOT / "problems" / "tamu1991.toml"


def spec(folder: Path, name: str, body: str):
    path = folder / f"{name}.toml"
    path.write_text(f'problem = "{TAMU}"\n{body}', encoding="utf-8")
    return load_sweep(path)


def timed(tasks, **kw) -> float:
    t0 = time.perf_counter()
    done = []
    run_tasks(tasks, done.append, **kw)
    seconds = time.perf_counter() - t0
    bad = [r for r in done if r["status"] == "failed"]
    if bad:
        raise RuntimeError(f"{len(bad)} tasks failed, e.g. {bad[0]['reason']}")
    return seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mintime", type=int, default=200, metavar="N")
    ap.add_argument("--draws", type=int, default=20000, metavar="D")
    ap.add_argument("--tiny", type=int, default=200, metavar="M")
    args = ap.parse_args()
    import os

    os.environ.update(ENGINE_ENV)
    from distributed import LocalCluster

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        mt = spec(folder, "mintime", f'job = "mintime"\n[options]\nmodes = 1\n[axes]\n'
                  f'"hub.inertia" = {{ logspace = ["4 ozf*in*s^2", "400 ozf*in*s^2"], '
                  f'num = {args.mintime} }}\n')
        mc = spec(folder, "validate", 'job = "validate"\n[options]\nlaw = "II"\n'
                  f'gains = [3000, 800, 0]\n[draws]\ncount = {args.draws}\nseed = 0\n'
                  'chunk = 250\n')
        tiny = spec(folder, "tiny", 'job = "modes"\n[options]\nmodes = 1\nelements = 2\n'
                    f'[axes]\n"hub.inertia" = {{ linspace = ["4 ozf*in*s^2", '
                    f'"400 ozf*in*s^2"], num = {args.tiny} }}\n')
        clusters = {}
        for n in (1, 2):
            t0 = time.perf_counter()
            clusters[n] = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       dashboard_address=":0")
            print(f"LocalCluster of {n} worker(s) started in {time.perf_counter() - t0:.1f} s")
        try:
            for name, s in (("mintime solves", mt), ("validation draws", mc)):
                tasks = s.tasks()
                units = args.mintime if s is mt else args.draws
                # warm both clusters (imports, first solve) on one task
                for n in (1, 2):
                    timed(tasks[:1], backend="dask", scheduler=clusters[n].scheduler_address)
                t1 = timed(tasks, backend="dask", scheduler=clusters[1].scheduler_address)
                t2 = timed(tasks, backend="dask", scheduler=clusters[2].scheduler_address)
                print(f"{name:>17}: {units} in {len(tasks)} tasks; 1 worker {t1:.1f} s "
                      f"({units / t1:.2f}/s), 2 workers {t2:.1f} s ({units / t2:.2f}/s): "
                      f"throughput ratio {t1 / t2:.2f}")
            tasks = tiny.tasks()
            serial = timed(tasks, backend="serial")
            pool = timed(tasks, backend="processes", workers=2)
            dask = timed(tasks, backend="dask", scheduler=clusters[2].scheduler_address)
            m = len(tasks)
            work = serial / m / 2
            print(f"   per-task cost: {m} tiny tasks, serial {1e3 * serial / m:.1f} ms each; "
                  f"2 workers: local pool {1e3 * pool / m:.1f} ms, Dask {1e3 * dask / m:.1f} ms "
                  f"per task (overhead over the work: pool {1e3 * (pool / m - work):.1f} ms, "
                  f"Dask {1e3 * (dask / m - work):.1f} ms; pool start-up included)")
        finally:
            for c in clusters.values():
                c.close()


if __name__ == "__main__":
    main()
