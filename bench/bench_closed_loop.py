"""Speed of ``slewopt compare --closed-loop``: 8 references, D fresh plant draws each.

Runs ``slewopt.compare(problem, closed_loop=True, draws=D, workers=W)`` (and with ``--tuned``
the fleet search of every reference's gains first) on the default problem and prints the wall
time, this process's CPU time and the workers' (children's) CPU time, the load average of the
machine before and after (the machine may be shared: the wall time is what a user waits, the
CPU time what the work costs), and the targets of issue #19 (8 references x 1000 draws under
2 minutes on 2 cores; with ``--tuned`` under 15 minutes). No assertion: it prints.

Run: ``.venv/bin/python bench/bench_closed_loop.py [--draws D] [--workers W] [--tuned]
[--fleet K]`` (defaults 1000, 2, off, 32).
"""

from __future__ import annotations

import argparse
import os
import resource
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def children_cpu() -> float:
    """CPU seconds of the finished child processes (the pool's workers)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--tuned", action="store_true")
    ap.add_argument("--fleet", type=int, default=32)
    ap.add_argument("--problem", default=str(ROOT / "problems" / "tamu1991.toml"))
    args = ap.parse_args()
    import slewopt

    load0 = os.getloadavg()
    t0, c0, k0 = time.perf_counter(), time.process_time(), children_cpu()
    kw = {"tuned": True, "fleet": args.fleet} if args.tuned else {}
    res = slewopt.compare(args.problem, closed_loop=True, draws=args.draws,
                          workers=args.workers, **kw)
    wall = time.perf_counter() - t0
    cpu, kids = time.process_time() - c0, children_cpu() - k0
    load1 = os.getloadavg()
    n = len(res.data["rows"])
    target = 15 * 60 if args.tuned else 120
    print(res.summary())
    print()
    print(f"compare --closed-loop{' --tuned' if args.tuned else ''}: {n} references x "
          f"{args.draws} draws, {args.workers} workers, {os.cpu_count()} cores")
    print(f"  wall {wall:.1f} s (target {target} s: {'met' if wall < target else 'NOT met'}), "
          f"CPU here {cpu:.1f} s, in the workers {kids:.1f} s")
    print(f"  load average before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, after "
          f"{load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    runs = n * (args.draws + 1) * (2 if args.tuned else 1)
    print(f"  {runs} flown runs of the validation and nominal rows: "
          f"{1e3 * (cpu + kids) / runs:.1f} ms CPU each (all work included)")


if __name__ == "__main__":
    main()
