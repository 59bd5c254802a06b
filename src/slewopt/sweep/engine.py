"""Run sweep tasks: in this process, on a local process pool, or on a Dask cluster.

Every backend calls the same :func:`run_task` on the same task and gets the same columns, so
``serial``, ``processes`` and ``dask`` results are bit-identical (tested). Results come back to
the driver as they finish (``on_result`` is called in the driver, which writes them), so a
cluster whose workers do not share the driver's disk works unchanged.

A task never raises: a failure (an invalid grid point, a solver or simulation error, or any other
exception, with the file and line it came from) comes back as a ``"failed"`` record with its
reason. A worker that dies takes its task with it: on a local
pool the pool breaks and the run stops (what finished is kept; rerun to resume); on Dask the
scheduler retries the task on another worker a few times, then it is recorded as failed. A
driver that dies takes its workers with it (each pool worker watches the driver; a Dask
LocalCluster's worker processes watch their nanny, which runs in the driver; both tested).

Tasks are taken from the iterable a few at a time (about two per worker ahead of the running
ones), so a sweep of many tasks starts at once and holds only the tasks in flight.
"""

from __future__ import annotations

import itertools
import os
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from typing import Any

from slewopt.problem.errors import ProblemError
from slewopt.problem.load import parse_problem
from slewopt.sweep.spec import Task

__all__ = ["BACKENDS", "ENGINE_ENV", "failed_record", "run_task", "run_tasks"]

BACKENDS = ("serial", "processes", "dask")
#: One BLAS / OpenMP thread per worker process: the workers are the parallelism.
ENGINE_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

Record = dict[str, Any]


def _job(name: str) -> Callable:
    from slewopt.sweep import jobs

    return getattr(jobs, f"job_{name}")


def failed_record(task: Task, reason: str, seconds: float = 0.0) -> Record:
    """The record of a task that failed: one row with its grid point and why."""
    cols: dict[str, Any] = dict(task.point)
    if task.draws is not None:
        cols.update(draw_start=task.draws[0], draw_stop=task.draws[1])
    return {"task": task.index, "key": task.key, "status": "failed", "reason": reason,
            "rows": 1, "columns": cols, "seconds": seconds,
            "histories": {} if task.histories else None}


def run_task(task: Task) -> Record:
    """Run one task; never raises for a failure of the task itself (see the module notes).

    Returns
    -------
    dict
        ``task``, ``key``, ``status`` (``ok``, ``uncertified`` or ``failed``), ``reason``,
        ``rows``, ``columns`` (name -> scalar or array of ``rows``), ``seconds`` and
        ``histories`` (name -> array, SI, when the task asks for them, else ``None``).
    """
    t0 = time.perf_counter()
    try:
        problem = parse_problem(task.problem, task.source)
        job = _job(task.job)
        kw = {"histories": True} if task.histories else {}
        res = job(problem, task.options, **kw) if task.draws is None else job(
            problem, task.options, task.draws, **kw)
    except ProblemError as exc:
        return failed_record(task, f"invalid grid point: {exc}", time.perf_counter() - t0)
    except Exception as exc:  # any failure of the task is its result, recorded with why
        where = traceback.extract_tb(exc.__traceback__)[-1]
        reason = f"{type(exc).__name__}: {exc} ({os.path.basename(where.filename)}:{where.lineno})"
        return failed_record(task, reason, time.perf_counter() - t0)
    cols = {**{k: v for k, v in task.point.items()}, **res.columns}
    return {"task": task.index, "key": task.key, "status": res.status, "reason": res.reason,
            "rows": res.rows, "columns": cols, "seconds": time.perf_counter() - t0,
            "histories": (res.histories or {}) if task.histories else None}


@contextmanager
def _thread_env():
    old = {k: os.environ.get(k) for k in ENGINE_ENV}
    os.environ.update(ENGINE_ENV)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def run_tasks(tasks: Iterable[Task], on_result: Callable[[Record], None], *,
              backend: str = "serial", workers: int | None = None,
              scheduler: str | None = None, log: Callable[[str], None] | None = None) -> None:
    """Run ``tasks`` on ``backend`` and call ``on_result(record)`` in this process as each
    finishes (in completion order).

    Parameters
    ----------
    tasks : iterable of Task
        The tasks to run.
    on_result : callable
        Called with each task's record, in this process, in completion order.
    backend : str
        ``serial``, ``processes`` (a local pool of ``workers`` processes) or ``dask`` (a
        ``LocalCluster`` of ``workers`` processes, closed at the end, or the cluster at
        ``scheduler``, used unchanged).
    workers : int, optional
        Processes of the pool or the local cluster.
    scheduler : str, optional
        Address of a running Dask scheduler (used unchanged).
    log : callable, optional
        Receives one-line messages (the Dask dashboard address).
    """
    if backend not in BACKENDS:
        raise ValueError(f"--backend = {backend!r}: must be one of {', '.join(BACKENDS)}")
    if workers is not None and workers < 1:
        raise ValueError(f"--workers = {workers}: must be >= 1")
    if scheduler is not None and backend != "dask":
        raise ValueError("--scheduler: only with --backend dask")
    tasks = iter(tasks)  # made one at a time, a few ahead of the workers
    first = next(tasks, None)
    if first is None:
        return
    tasks = itertools.chain([first], tasks)
    if backend == "serial":
        for task in tasks:
            on_result(run_task(task))
    elif backend == "processes":
        _run_pool(tasks, on_result, workers or os.cpu_count() or 1)
    else:
        _run_dask(tasks, on_result, workers, scheduler, log or (lambda msg: None))


#: How often a pool worker checks that the driver that started it is alive [s].
WATCH_PERIOD = 0.5


def _watch_driver(driver: int) -> None:
    """A pool worker's initializer: end this worker when the driver process ``driver`` dies
    (``kill -9`` of the driver leaves its workers waiting on a queue nobody writes to; they
    would stay as orphans holding their memory)."""
    def watch() -> None:
        while True:
            time.sleep(WATCH_PERIOD)
            if os.getppid() != driver:  # reparented: the driver is gone
                os._exit(1)

    threading.Thread(target=watch, name="slewopt-watch-driver", daemon=True).start()


def _run_pool(tasks: Iterator[Task], on_result: Callable[[Record], None], workers: int) -> None:
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    # the platform's default start method (fork on Linux: the workers inherit the imported
    # library instead of importing it again)
    with _thread_env(), ProcessPoolExecutor(max_workers=workers, initializer=_watch_driver,
                                            initargs=(os.getpid(),)) as pool:
        pending: set = set()

        def fill() -> None:
            for task in itertools.islice(tasks, max(0, 2 * workers - len(pending))):
                pending.add(pool.submit(run_task, task))

        try:
            fill()
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    on_result(fut.result())
                fill()
        except BrokenProcessPool:
            for fut in pending:
                fut.cancel()
            raise RuntimeError("a worker process died (killed?); every task that finished is "
                               "saved: rerun the same command to compute the rest") from None


def _run_dask(tasks: Iterator[Task], on_result: Callable[[Record], None], workers: int | None,
              scheduler: str | None, log: Callable[[str], None]) -> None:
    from distributed import Client, KilledWorker, LocalCluster, as_completed

    cluster = None
    with _thread_env():
        if scheduler is None:
            cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1,
                                   threads_per_worker=1, processes=True,
                                   dashboard_address=":0")
            log(f"Dask LocalCluster of {len(cluster.workers)} workers; dashboard "
                f"{cluster.dashboard_link}")
            client = Client(cluster)
        else:
            client = Client(scheduler)
            log(f"Dask cluster at {scheduler}; dashboard {client.dashboard_link}")
    try:
        window = 2 * max(1, sum(w.get("nthreads", 1) for w in
                                client.scheduler_info().get("workers", {}).values()))
        by_key = {}
        running = as_completed()

        def fill(n: int) -> None:
            for t in itertools.islice(tasks, n):
                fut = client.submit(run_task, t, key=f"slewopt-sweep-{t.key}", pure=False)
                by_key[fut.key] = t
                running.add(fut)

        fill(window)
        for fut in running:
            try:
                rec = fut.result()
            except KilledWorker as exc:
                rec = failed_record(by_key[fut.key], f"KilledWorker: the worker running it "
                                    f"died repeatedly ({exc})")
            del by_key[fut.key]
            on_result(rec)
            fut.release()
            fill(1)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
