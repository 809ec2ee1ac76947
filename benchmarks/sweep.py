"""Speed-up of `matcal sweep` on Dask: an 8-task calibration sweep on 2 workers vs 1.

    python benchmarks/sweep.py [--tasks 8] [--workers 2]

The tasks are modulus calibrations (no diagnosis) of the bundled Mold Star 30
sag photo against 8 specimen variants (thickness 2.00 ... 2.35 mm), each in
its own worker process (LocalCluster, threads_per_worker=1). Both runs start
from an empty output folder; the cluster start-up is inside the timing (it is
part of what a user waits for). Figures are printed, never asserted; the
ratio is bounded by the cores actually free (the load average is printed).
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "data"
SAG = DATA / "specimens" / "moldstar30_sag.toml"


def _spec(tmp: Path, n: int):
    from matcal.sweep import parse_spec

    text = SAG.read_text()
    specimens = []
    for i in range(n):
        h = 2.0 + 0.05 * i
        p = tmp / f"sag_h{h:.2f}.toml"
        p.write_text(text.replace("thickness_mm = 2.1", f"thickness_mm = {h:.2f}"))
        specimens.append(str(p))
    return parse_spec({"kind": "modulus", "media": str(DATA / "moldstar30_sag.jpg"),
                       "base": {"diagnose": False}, "grid": {"specimen": specimens}})


def _timed(spec, out: Path, workers: int) -> float:
    from matcal.sweep import run_sweep

    t0 = time.perf_counter()
    res = run_sweep(spec, out, workers=workers)
    wall = time.perf_counter() - t0
    if res.n_failed:
        raise SystemExit(f"{res.n_failed} task(s) failed: {list(res.table['error'].dropna())}")
    return wall


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        spec = _spec(tmp, a.tasks)
        load0 = os.getloadavg()[0]
        t1 = _timed(spec, tmp / "one", 1)
        tn = _timed(spec, tmp / "many", a.workers)
        load1 = os.getloadavg()[0]
    print(f"{a.tasks} modulus tasks: 1 worker {t1:.1f} s, {a.workers} workers {tn:.1f} s; "
          f"speed-up {t1 / tn:.2f}x (ideal {min(a.workers, a.tasks)}x; "
          f"{os.cpu_count()} cores, load average {load0:.1f} -> {load1:.1f})")


if __name__ == "__main__":
    main()
