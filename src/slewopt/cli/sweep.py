"""``slewopt sweep SPEC --out DIR``: a resumable grid or Monte Carlo sweep, serial, on a local
process pool or on Dask."""

from __future__ import annotations

import math
import sys
import time

from slewopt.cli.commands import HELP
from slewopt.cli.common import dumps, table


def register(sub) -> None:
    """Add the ``sweep`` subcommand."""
    p = sub.add_parser("sweep", help=HELP["sweep"])
    p.add_argument("spec", metavar="SPEC", help="sweep spec (TOML), e.g. "
                   "problems/sweeps/design_study.toml")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="results folder (created; rerun the same command to resume)")
    p.add_argument("--backend", choices=("serial", "processes", "dask"), default="serial",
                   help="where the tasks run (default serial)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="with --backend dask: an existing cluster's scheduler, e.g. "
                   "tcp://host:8786 (default: start a LocalCluster and close it at the end)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local pool or LocalCluster (default: cores)")
    p.add_argument("--max-tasks", type=int, default=None, metavar="N",
                   help="run only the first N tasks (to try a spec; default: all)")
    p.add_argument("--level", type=float, default=0.95,
                   help="confidence level of the intervals (default 0.95)")
    p.add_argument("--plot", metavar="FILE", help="save a figure: each main metric over the "
                   "first one or two axes, or its distribution over the draws")
    p.add_argument("--pivot", metavar="METRIC", default=None,
                   help="print METRIC (a column of the table) as a matrix over the first two "
                   "axes (other axes at their first value)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)


def run(args) -> int:
    """Run the missing tasks, then report on the whole folder."""
    try:
        import pandas  # noqa: F401
        import pyarrow  # noqa: F401
        from tqdm import tqdm
    except ImportError as exc:
        raise RuntimeError(f"slewopt sweep needs {exc.name}: pip install 'slewopt[sweep]'"
                           ) from None

    from slewopt.sweep.engine import run_tasks
    from slewopt.sweep.report import grid_metrics, plot_sweep, validation_summary
    from slewopt.sweep.spec import load_sweep
    from slewopt.sweep.store import Store

    if args.max_tasks is not None and args.max_tasks < 1:
        raise ValueError(f"--max-tasks = {args.max_tasks}: must be >= 1")
    if not 0 < args.level < 1:
        raise ValueError(f"--level = {args.level}: must be in (0, 1)")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers = {args.workers}: must be >= 1")
    if args.scheduler is not None and args.backend != "dask":
        raise ValueError("--scheduler: only with --backend dask")
    spec = load_sweep(args.spec)
    if args.pivot is not None and len(spec.axes) < 2:
        raise ValueError(f"--pivot {args.pivot}: needs a spec with two axes or more "
                         f"(it has {len(spec.axes)})")
    store = Store(args.out, spec)
    done_before = store.done_keys()
    n_tasks = spec.n_tasks if args.max_tasks is None else min(args.max_tasks, spec.n_tasks)
    counts = {"ok": 0, "uncertified": 0, "failed": 0, "skipped": 0}
    t0 = time.perf_counter()

    def log(msg: str) -> None:
        tqdm.write(f"[sweep] {msg}", file=sys.stderr)

    for _, why in store.rejected:
        log(why)
    log(f"{n_tasks} tasks ({spec.n_tasks} in the spec), {len(done_before)} found complete "
        f"in {args.out}; the others run on {args.backend}")
    with tqdm(total=n_tasks, file=sys.stderr, unit="task", desc="sweep",
              dynamic_ncols=True) as bar:
        def todo():
            for task in spec.iter_tasks(args.max_tasks):  # made one at a time
                if task.key in done_before:
                    counts["skipped"] += 1
                    bar.update(1)
                else:
                    yield task

        def on_result(rec: dict) -> None:
            store.write(rec)
            counts[rec["status"]] += 1
            if rec["status"] == "failed":
                log(f"task {rec['task']} failed: {rec['reason']}")
            bar.update(1)

        run_tasks(todo(), on_result, backend=args.backend, workers=args.workers,
                  scheduler=args.scheduler, log=log)
    seconds = time.perf_counter() - t0
    frame = store.write_table()
    d = {"spec": str(args.spec), "out": str(args.out), "job": spec.job, "tasks": n_tasks,
         "spec_tasks": spec.n_tasks, "done": counts["ok"] + counts["uncertified"],
         "uncertified": counts["uncertified"], "failed": counts["failed"],
         "skipped": counts["skipped"], "seconds": seconds, "rows": len(frame),
         "table": str(store.table_path), "parts": str(store.parts)}
    if store.histories is not None:
        d["histories"] = str(store.histories)
    stats = validation_summary(spec, frame, args.level) if spec.job == "validate" else None
    if stats is not None:
        d["statistics"] = stats
    if args.plot:
        plot_sweep(spec, frame, args.plot)
        d["plot"] = args.plot
    if store.rejected:
        d["rejected"] = [str(p) for p, _ in store.rejected]
    if args.json:
        print(dumps(d))
        return 0
    print(f"{spec.job} sweep {args.spec}: {d['tasks']} tasks ({d['done']} run now, "
          f"{d['failed']} failed, {d['skipped']} found complete) in {seconds:.1f} s; "
          f"{len(frame)} rows in {store.table_path}")
    if stats is not None:
        for s in stats:
            _print_validation(s)
    elif args.pivot is None:
        _print_grid(spec, frame, grid_metrics(spec, frame.columns))
    if args.pivot is not None:
        _print_pivot(spec, frame, args.pivot)
    return 0


def _print_pivot(spec, frame, metric: str) -> None:
    if metric not in frame.columns:
        raise ValueError(f"--pivot {metric}: not a column of the table; columns: "
                         f"{', '.join(frame.columns)}")
    a0, a1 = spec.axes[0], spec.axes[1]
    sel = frame[frame["status"] != "failed"]
    for a in spec.axes[2:]:
        sel = sel[sel[a.column] == a.numbers[0]]
    grid = sel.pivot_table(index=a1.column, columns=a0.column, values=metric, aggfunc="first")
    flags = sel[sel["status"] == "uncertified"]
    mark = {(r[a1.column], r[a0.column]) for _, r in flags.iterrows()}
    print(f"{metric} over {a0.field} [{a0.unit}] (columns) and {a1.field} [{a1.unit}] (rows)"
          + ("; * uncertified" if mark else ""))
    rows = []
    for y in a1.numbers:
        row = [f"{y:.6g}"]
        for x in a0.numbers:
            v = grid.loc[y, x] if (y in grid.index and x in grid.columns) else math.nan
            row.append(("-" if math.isnan(v) else f"{v:.4g}") + ("*" if (y, x) in mark else ""))
        rows.append(row)
    print(table([f"{a1.field}", *(f"{x:.4g}" for x in a0.numbers)], rows))


def _num(v) -> str:
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _print_grid(spec, frame, metrics: list[str], max_rows: int = 40) -> None:
    axes = [a.column for a in spec.axes]
    extra = ["profile"] if "profile" in frame.columns else []
    cols = [*axes, *extra, "status", *metrics]
    rows = [[_num(r[c]) if c in r else "-" for c in cols]
            for _, r in frame.head(max_rows).iterrows()]
    units = {a.column: a.unit for a in spec.axes}
    head = [f"{c} [{units[c]}]" if units.get(c) else c for c in cols]
    print(table(head, rows))
    if len(frame) > max_rows:
        print(f"... {len(frame) - max_rows} more rows in the table")
    bad = frame[frame["status"] != "ok"]
    for _, r in bad.head(5).iterrows():
        print(f"  task {r['task']} {r['status']}: {r['reason']}")


def _print_validation(s: dict) -> None:
    point = ", ".join(f"{k} = {v:g}" for k, v in s["point"].items())
    lvl = f"{100 * s['level']:g} %"
    print(f"{'at ' + point + ': ' if point else ''}{s['draws']} draws"
          + (f", {s['failed_draws']} in failed tasks" if s["failed_draws"] else ""))
    for reason in s["failed_reasons"]:
        print(f"  failed: {reason}")
    if s["fractions"]:
        print(f"  meeting each constraint ({lvl} intervals):")
        rows = [[name, f"{f['meeting']}/{f['of']}", f"{f['fraction']:.5f}",
                 f"[{f['wilson'][0]:.5f}, {f['wilson'][1]:.5f}]",
                 f"[{f['clopper_pearson'][0]:.5f}, {f['clopper_pearson'][1]:.5f}]"]
                for name, f in s["fractions"].items()]
        print(table(["constraint", "draws", "fraction", "Wilson", "Clopper-Pearson"], rows))
    elif s["draws"]:
        print("  no constraints given: nothing checked (not a pass)")
    if s["quantiles"]:
        print(f"  quantiles with order-statistic {lvl} intervals:")
        rows = []
        for col, qs in s["quantiles"].items():
            rows.append([col, *(f"{_num(e['value'])} [{_num(e['lo'])}, {_num(e['hi'])}]"
                                for e in qs.values())])
        print(table(["metric", *next(iter(s["quantiles"].values())).keys()], rows))
    if s["worst"]:
        by = " then ".join(s["worst_by"])
        print(f"  worst draws (by {by}); each re-runs alone with its factors and noise seed:")
        cols = list(s["worst"][0].keys())
        print(table(cols, [[_num(w[c]) for c in cols] for w in s["worst"]]))
