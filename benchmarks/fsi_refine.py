"""Move a Turek-Hron FSI2/FSI3 checkpoint onto a finer (or coarser) mesh, to continue its periodic state there.

    python benchmarks/fsi_refine.py fsi3 OLD.npz NEW.npz --h-from 0.007 --h 0.005 [--h-far-from 0.04]
                                    [--h-far 0.04] [--dt 0.002] [--theta 0.51] [--check-step]

then continue with ``python benchmarks/fsi.py fsi3 --h 0.005 --dt 0.002 --theta 0.51 --t-end T
--checkpoint NEW.npz --resume 2>> LOG``. Prints the fluid mass / momentum / kinetic-energy change
of the transfer and point A on both meshes; ``--check-step`` also takes one time step on each mesh
from the same state and prints the two forces (the force jump of the transfer).
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("case", choices=["fsi2", "fsi3"])
    p.add_argument("src")
    p.add_argument("dst")
    p.add_argument("--h-from", type=float, required=True, help="h_solid of the checkpoint's mesh, m")
    p.add_argument("--h-far-from", type=float, default=0.04)
    p.add_argument("--h", type=float, required=True, help="h_solid of the new mesh, m")
    p.add_argument("--h-far", type=float, default=0.04)
    p.add_argument("--dt", type=float, default=0.002)
    p.add_argument("--theta", type=float, default=0.51)
    p.add_argument("--check-step", action="store_true")
    a = p.parse_args(argv)
    from matcal.errors import InputError
    from matcal.fsi.cases.turek_hron import _load_state, setup, transfer_checkpoint

    case = a.case.upper()
    old = dict(h_solid=a.h_from, h_fluid=a.h_far_from, dt=a.dt, theta=a.theta)
    new = dict(h_solid=a.h, h_fluid=a.h_far, dt=a.dt, theta=a.theta)
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        rep, tips = transfer_checkpoint(case, a.src, a.dst, old, new)
    except InputError as e:
        print(f"fsi_refine: {e}", file=sys.stderr)
        return 2
    print(f"{case}: {a.src} ({rep.dofs_before} dofs, h_solid {a.h_from}) -> {a.dst} ({rep.dofs_after} dofs, "
          f"h_solid {a.h}): fluid mass {rep.mass_error:.2e}, momentum {rep.momentum_error:.2e}, kinetic energy "
          f"{rep.kinetic_error:.2e} (relative changes); {time.perf_counter() - t0:.0f} s wall, "
          f"{time.process_time() - c0:.0f} s CPU")
    print(f"  point A: old {tips[0] * 1e3} mm, new {tips[1] * 1e3} mm")
    if a.check_step:
        for label, kw, path in (("old", old, a.src), ("new", new, a.dst)):
            fsi, _ = setup(case, **kw)
            _load_state(fsi, path)
            info = fsi.step()
            f = fsi.force(["cylinder", "interface"])
            print(f"  one step to t = {info.t:.4f} s on the {label} mesh: drag {f[0]:.4f} lift {f[1]:.4f} N/m "
                  f"({info.iterations} iterations)")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, "benchmarks")
    raise SystemExit(main())
