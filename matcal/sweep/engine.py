"""Run a sweep's tasks on Dask distributed and collect the results table.

Layout of the output directory ``DIR``::

    DIR/tasks/<kind>-<hash>/     one finished task: its outputs + task.json (moved in whole)
    DIR/failed/<kind>-<hash>/    the last failed attempt: what it wrote + task.json (error)
    DIR/.staging/                tasks in progress (removed when a new run starts)
    DIR/results.parquet, .csv    one row per task of the spec: status, error line, inputs, figures
    DIR/summary_<param>.png      a figure per swept parameter (matcal.report.sweepplots)

A task runs in a staging directory and is renamed into ``tasks/`` only when
it succeeded, so ``tasks/`` holds finished outputs only; a re-run (of the
same spec after a kill, or of a grown one) skips every task whose
``tasks/<name>/task.json`` exists. A failing task becomes a row with its
error line; the others go on.
"""
from __future__ import annotations

import json
import logging
import os
import shutil
import signal
import tempfile
import threading
import time
import traceback
import uuid
from dataclasses import dataclass
from pathlib import Path

from distributed.diagnostics.plugin import WorkerPlugin

from ..errors import InputError, MatcalError
from .kinds import KINDS
from .spec import SweepSpec, Task

__all__ = ["SweepProgress", "SweepResult", "open_client", "execute_task", "run_sweep",
           "results_table", "write_results", "default_workers", "TASK_FILE"]

log = logging.getLogger(__name__)

#: a finished (or failed) task's own description, beside its outputs
TASK_FILE = "task.json"


@dataclass(frozen=True)
class SweepProgress:
    """Counts of a running sweep (``skipped``: done by an earlier run); ``eta_s`` None until known."""

    total: int
    done: int
    failed: int
    running: int
    skipped: int
    elapsed_s: float
    eta_s: float | None


@dataclass(frozen=True)
class SweepResult:
    """A finished sweep: the results table (pandas DataFrame), its files and the figures."""

    table: object
    out: Path
    figures: tuple
    n_failed: int


def default_workers() -> int:
    """Cores this process may use (the LocalCluster's worker count by default)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def open_client(scheduler: str | None = None, workers: int | None = None,
                processes: bool = True, timeout_s: float = 5.0):
    """A Dask client: on ``scheduler`` (an address), else on a new LocalCluster.

    The LocalCluster has ``workers`` single-threaded workers (default: the
    machine's cores), processes unless ``processes=False``, no dashboard.

    Returns
    -------
    (client, cluster or None)

    Raises
    ------
    InputError
        The scheduler cannot be reached within ``timeout_s`` (message names the address).
    """
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout=f"{timeout_s}s", set_as_default=False), None
        except (OSError, TimeoutError, ValueError) as exc:
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise InputError(f"cannot reach the Dask scheduler at {scheduler} "
                             f"within {timeout_s:g} s ({msg})") from None
    n = workers or default_workers()
    if n < 1:
        raise InputError(f"--workers must be >= 1, got {n}")
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=processes,
                           dashboard_address=None, silence_logs=logging.ERROR)
    client = Client(cluster, set_as_default=False)
    if processes:
        client.register_plugin(IgnoreInterrupt())
    return client, cluster


class IgnoreInterrupt(WorkerPlugin):
    """Worker plugin: local worker processes leave Ctrl-C to the sweep, which stops them.

    (Ctrl-C reaches every process of the terminal's group; a worker that
    handled it itself would die mid-task with a traceback instead of being closed.)
    """

    name = "matcal-ignore-interrupt"

    def setup(self, worker):
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)

    def teardown(self, worker):
        pass


# ----------------------------------------------------------------- one task (in a worker)
def _plain(v):
    """JSON-ready scalars (numpy numbers -> float/int/bool)."""
    if hasattr(v, "item") and not isinstance(v, (list, dict, str)):
        return v.item()
    return v


def _head(task: Task, status: str, error: str | None, wall_s: float, where: str) -> dict:
    row = {"task": task.name, "kind": task.kind, "status": status, "error": error,
           "resumed": False, "wall_s": wall_s, "out": where}
    row.update(task.shown)
    return row


def _error_line(exc: BaseException) -> str:
    text = str(exc).strip()
    line = text.splitlines()[0] if text else ""
    if isinstance(exc, MatcalError):
        return line or type(exc).__name__
    return f"{type(exc).__name__}: {line}" if line else type(exc).__name__


def read_done(task_dir: Path) -> dict | None:
    """The row of a finished task directory, or None (not finished / unreadable)."""
    try:
        data = json.loads((Path(task_dir) / TASK_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    row = data.get("row") if isinstance(data, dict) else None
    return row if isinstance(row, dict) and row.get("status") == "done" else None


def _describe(task: Task, row: dict) -> str:
    return json.dumps({"task": task.name, "kind": task.kind, "key": task.key,
                       "params": task.params, "shown": task.shown, "row": row},
                      indent=1, default=str, allow_nan=False)


def execute_task(task: Task, root: str) -> dict:
    """Run one task (in a Dask worker or in this process); never raises for a task's failure.

    The task runs in ``root/.staging/<name>.<random>``; on success that folder
    gets ``task.json`` and is renamed to ``root/tasks/<name>`` (atomic on one
    file system); on failure it is moved to ``root/failed/<name>`` and the
    row carries the error line.

    Returns
    -------
    dict: the task's results-table row.
    """
    root = Path(root)
    final = root / "tasks" / task.name
    done = read_done(final)
    if done is not None:
        return dict(done, resumed=True)
    (root / ".staging").mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f"{task.name}.", dir=root / ".staging"))
    t0 = time.perf_counter()
    try:
        figures = KINDS[task.kind].run(task.params, stage)
    except Exception as exc:  # isolated: the row says what went wrong
        if not isinstance(exc, MatcalError):
            log.debug("task %s failed:\n%s", task.name, traceback.format_exc())
        row = _head(task, "failed", _error_line(exc), time.perf_counter() - t0,
                    f"failed/{task.name}")
        _settle(stage, root / "failed" / task.name, _describe(task, row), replace=True)
        return row
    row = _head(task, "done", None, time.perf_counter() - t0, f"tasks/{task.name}")
    row.update({k: _plain(v) for k, v in figures.items() if k not in row})
    _settle(stage, final, _describe(task, row), replace=False)
    shutil.rmtree(root / "failed" / task.name, ignore_errors=True)
    return row


def _settle(stage: Path, target: Path, description: str, replace: bool) -> None:
    """Write task.json into ``stage`` and rename it to ``target`` (kept if another run won)."""
    from ..atomic import atomic_write_text

    atomic_write_text(stage / TASK_FILE, description, force=True)
    (stage / TASK_FILE).chmod(0o644)     # the atomic writer's temp files are private
    stage.chmod(0o755)
    target.parent.mkdir(parents=True, exist_ok=True)
    if replace and target.exists():
        shutil.rmtree(target, ignore_errors=True)
    try:
        os.rename(stage, target)
    except OSError:                      # a finished copy is already there: keep it
        shutil.rmtree(stage, ignore_errors=True)


# ----------------------------------------------------------------- the table
def _cell(v):
    if isinstance(v, (list, tuple, dict)):
        return json.dumps(v, default=str)
    return _plain(v)


def results_table(rows):
    """The results table: one row per task, head columns first (pandas DataFrame).

    Columns: task, kind, status ("done" | "failed"), error (one line), resumed
    (done by an earlier run), wall_s, out (the task's folder, relative), the
    inputs the spec set, then the task's key figures.
    """
    import pandas as pd

    rows = [{k: _cell(v) for k, v in r.items()} for r in rows]
    cols = list(dict.fromkeys(k for r in rows for k in r))
    df = pd.DataFrame(rows, columns=cols)
    for c in df.columns:                 # one type per column (Parquet): text when mixed
        if df[c].dtype == object:
            kinds = {type(v) for v in df[c] if v is not None and v == v}
            if len(kinds) > 1 and not kinds <= {int, float}:
                df[c] = [None if v is None else str(v) for v in df[c]]
    return df


def write_results(table, out) -> tuple:
    """``out/results.parquet`` and ``out/results.csv``, each written atomically."""
    import io

    from ..atomic import atomic_write_bytes, atomic_write_text

    out = Path(out)
    buf = io.BytesIO()
    table.to_parquet(buf, index=False)
    pq = atomic_write_bytes(out / "results.parquet", buf.getvalue(), force=True)
    csv = atomic_write_text(out / "results.csv", table.to_csv(index=False), force=True)
    for f in (pq, csv):
        f.chmod(0o644)
    return pq, csv


# ----------------------------------------------------------------- the run
class _Tracker:
    """Counts, ETA and the progress callback (on change, else every ``every_s``)."""

    def __init__(self, total: int, skipped: int, callback, every_s: float = 10.0):
        self.total, self.skipped, self.cb, self.every = total, skipped, callback, every_s
        self.done = self.failed = self.running = 0
        self.t0 = time.perf_counter()
        self.last, self.last_t = None, 0.0

    def finish(self, row: dict) -> None:
        if row.get("status") == "done":
            self.done += 1
        else:
            self.failed += 1

    def report(self, running: int, force: bool = False) -> None:
        self.running = running
        if self.cb is None:
            return
        now = time.perf_counter() - self.t0
        finished = self.done + self.failed
        left = self.total - self.skipped - finished
        eta = now / finished * left if finished else None
        state = (self.done, self.failed, self.running)
        if force or state != self.last or now - self.last_t >= self.every:
            self.last, self.last_t = state, now
            self.cb(SweepProgress(self.total, self.done, self.failed, self.running,
                                  self.skipped, now, eta))


def _row_of_error(task: Task, exc: BaseException) -> dict:
    """A row for a task whose worker died or whose future failed outside the task."""
    return _head(task, "failed", _error_line(exc), 0.0, "")


def _run_sequential(todo, out, rows, tracker, flush):
    for task in todo:
        tracker.report(1)
        rows[task.key] = execute_task(task, str(out))
        tracker.finish(rows[task.key])
        flush()
    tracker.report(0, force=True)


def _running(client, n_left: int) -> int:
    """Tasks on a worker thread now (assigned ones beyond the threads are queued)."""
    try:
        threads = sum(client.nthreads().values())
        return min(n_left, threads, sum(len(v) for v in client.processing().values()))
    except Exception:  # the scheduler is busy or gone: the count is only for the display
        return 0


class _Interrupt:
    """Ctrl-C as a flag the polling loop checks (a KeyboardInterrupt raised inside a
    library callback of the client's threads would otherwise be lost)."""

    def __init__(self):
        self.hit, self.old = False, None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self.old = signal.signal(signal.SIGINT, self._set)
        return self

    def _set(self, *_):
        self.hit = True

    def check(self):
        if self.hit:
            raise KeyboardInterrupt

    def __exit__(self, *exc):
        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
        return False


def _run_dask(todo, out, rows, tracker, flush, client, poll_s: float = 0.5):
    from distributed import as_completed

    futures = {client.submit(execute_task, t, str(out), pure=False,
                             key=f"{t.name}-{uuid.uuid4().hex[:8]}"): t for t in todo}
    pending = set(futures)
    done_iter = as_completed(list(futures), loop=client.loop)
    try:
        with _Interrupt() as ctrl_c:
            _collect(futures, pending, done_iter, rows, tracker, flush, client, poll_s, ctrl_c)
    except BaseException:
        client.cancel(list(pending), force=True)
        raise


def _collect(futures, pending, done_iter, rows, tracker, flush, client, poll_s, ctrl_c):
    """Poll the futures until all are in: rows, progress, the table; Ctrl-C checked each poll."""
    while pending:
        ctrl_c.check()
        tracker.report(_running(client, len(pending)))
        finished = done_iter.next_batch(block=False)
        if not finished:
            time.sleep(poll_s)
            continue
        for fut in finished:
            task = futures[fut]
            pending.discard(fut)
            try:
                rows[task.key] = fut.result()
            except Exception as exc:          # worker killed, task lost
                rows[task.key] = _row_of_error(task, exc)
            tracker.finish(rows[task.key])
        flush()
    tracker.report(0, force=True)


def _clean_staging(out: Path) -> None:
    """Remove what a killed run left in ``.staging`` (never finished outputs)."""
    shutil.rmtree(out / ".staging", ignore_errors=True)


def run_sweep(spec: SweepSpec, out, *, scheduler: str | None = None, workers: int | None = None,
              processes: bool = True, sequential: bool = False, progress=None,
              client=None) -> SweepResult:
    """Run every task of ``spec`` not finished in ``out``; write the table and the figures.

    Parameters
    ----------
    spec : SweepSpec
    out : str or Path
        The sweep's output directory (created; finished tasks in it are skipped).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``); default: a LocalCluster.
    workers : int, optional
        LocalCluster size (default: the machine's cores).
    processes : bool
        LocalCluster workers as processes (default) or threads of this process.
    sequential : bool
        Run the tasks one after another in this process (no Dask).
    progress : callable, optional
        ``progress(SweepProgress)`` when the counts change (and every 10 s).
    client : distributed.Client, optional
        Use this client (its cluster is left running).

    Returns
    -------
    SweepResult

    Raises
    ------
    InputError
        ``out`` is a file, or the scheduler cannot be reached.
    KeyboardInterrupt
        Ctrl-C: the workers are stopped, finished tasks stay in ``out/tasks``
        and in the table.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a directory")
    owned, cluster = None, None
    if not sequential and client is None and any(read_done(out / "tasks" / t.name) is None
                                                 for t in spec.tasks):
        owned, cluster = open_client(scheduler, workers, processes)
        client = owned
    out.mkdir(parents=True, exist_ok=True)
    _clean_staging(out)
    rows: dict = {}
    todo = []
    for t in spec.tasks:
        done = read_done(out / "tasks" / t.name)
        if done is not None:
            rows[t.key] = dict(done, resumed=True)
        else:
            todo.append(t)
    tracker = _Tracker(len(spec.tasks), len(spec.tasks) - len(todo), progress)
    last = [time.perf_counter()]

    def flush(final: bool = False):
        if final or time.perf_counter() - last[0] > 2.0:
            last[0] = time.perf_counter()
            write_results(results_table([rows[t.key] for t in spec.tasks if t.key in rows]), out)

    try:
        if todo and sequential:
            _run_sequential(todo, out, rows, tracker, flush)
        elif todo:
            _run_dask(todo, out, rows, tracker, flush, client)
        else:
            tracker.report(0, force=True)
    finally:
        if owned is not None:
            owned.close()
        if cluster is not None:
            cluster.close()
        for t in todo:                   # finished while the run was stopping (Ctrl-C)
            if t.key not in rows and read_done(out / "tasks" / t.name) is not None:
                rows[t.key] = read_done(out / "tasks" / t.name)
        if rows:
            flush(final=True)
        _clean_staging(out)
    return _finish(spec, out, rows)


def _finish(spec: SweepSpec, out: Path, rows: dict) -> SweepResult:
    from ..report.sweepplots import plot_sweep

    table = results_table([rows[t.key] for t in spec.tasks])
    write_results(table, out)
    figs = plot_sweep(table, spec.swept, KINDS[spec.kind].figures, out, x=spec.plot_x,
                      ys=spec.plot_y)
    return SweepResult(table, out, tuple(figs), int((table["status"] != "done").sum()))
