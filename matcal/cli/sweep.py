"""``matcal sweep SPEC.toml --out DIR [--scheduler ADDRESS] [--workers N]``.

A grid or list of pipeline runs (calibrations over many media, fin/bell
cases over gaits and materials) as Dask distributed tasks; see
:mod:`matcal.sweep` and docs/sweeps.md.
"""
from __future__ import annotations

import argparse
import sys

__all__ = ["register", "run"]


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {n}")
    return n


def register(sub) -> None:
    p = sub.add_parser(
        "sweep", help="a grid of pipeline runs (calibrations, FSI cases) on Dask",
        description="Run a grid or list of pipeline runs -- calibrations over many media "
                    "(kind = modulus | damping) or FSI cases (kind = fin | bell) -- as Dask "
                    "distributed tasks: one output folder per task, DIR/results.parquet and "
                    ".csv, summary PNGs. Re-running skips the finished tasks.")
    p.add_argument("spec", metavar="SPEC.toml", help="sweep specification (docs/sweeps.md)")
    p.add_argument("--out", metavar="DIR", required=True, help="output directory of the sweep")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="address of a running Dask scheduler (default: a LocalCluster)")
    p.add_argument("--workers", type=_positive, default=None, metavar="N",
                   help="LocalCluster workers (default: the machine's cores)")
    p.add_argument("--sequential", action="store_true",
                   help="run the tasks one after another in this process (no Dask)")
    p.set_defaults(func=run)


def _duration(s: float) -> str:
    s = int(round(s))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


def _progress(p) -> None:
    eta = "ETA ?" if p.eta_s is None else f"ETA {_duration(p.eta_s)}"
    if p.done + p.failed + p.skipped == p.total:
        eta = "finished"
    skipped = f", {p.skipped} done before" if p.skipped else ""
    sys.stderr.write(f"matcal sweep: {p.done + p.skipped}/{p.total} done, {p.failed} failed, "
                     f"{p.running} running{skipped}; {_duration(p.elapsed_s)} elapsed, {eta}\n")
    sys.stderr.flush()


def run(args) -> int:
    import logging

    from ..sweep import load_spec, run_sweep

    import distributed  # noqa: F401  (its import sets its own log level: override it after)

    # the cluster's chatter (start, shutdown, workers killed on close) only with -v
    verbose = logging.getLogger().getEffectiveLevel() <= logging.INFO
    logging.getLogger("distributed").setLevel(logging.INFO if verbose else logging.ERROR)

    if args.scheduler and (args.workers or args.sequential):
        from ..errors import InputError
        raise InputError("--scheduler uses the cluster's workers: drop --workers/--sequential")
    spec = load_spec(args.spec)            # every task checked before any starts
    where = ("in this process" if args.sequential else
             f"on the scheduler {args.scheduler}" if args.scheduler else "on a LocalCluster")
    sys.stderr.write(f"matcal sweep: {len(spec.tasks)} {spec.kind} task(s) {where}; "
                     f"swept: {', '.join(spec.swept) or 'nothing'} -> {args.out}\n")
    res = run_sweep(spec, args.out, scheduler=args.scheduler, workers=args.workers,
                    sequential=args.sequential, progress=_progress)
    print(f"{res.out / 'results.parquet'} ({len(res.table)} tasks, {res.n_failed} failed)")
    for f in res.figures:
        print(f)
    if res.n_failed:
        for _, row in res.table[res.table["status"] != "done"].iterrows():
            sys.stderr.write(f"matcal sweep: {row['task']} failed: {row['error']}\n")
        return 1
    return 0
