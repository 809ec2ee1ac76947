"""FSI benchmarks: DFG 2D-1, Turek-Hron FSI1 (FSI2/FSI3 long), flapping-fin cycle time.

Run from the repository root:

    python benchmarks/fsi.py dfg [--h 0.006]
    python benchmarks/fsi.py fsi1 [--h 0.006] [--dt 1.0] [--t-end 30]
    python benchmarks/fsi.py fsi2|fsi3 [--h 0.01] [--dt 0.002] [--t-end 10]   # hours
    python benchmarks/fsi.py fin [--resolution coarse] [--cycles 1] [--calibration CAL.json]

Each prints the measured figures, the published reference and the relative
error, and wall times next to turtleFSI's (facts.md: FSI1 31 965 dofs,
3.5 s per time step; CFD1 80 938 dofs, 1.7 s per step) as ratios.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

TURTLE = {"FSI1": (31965, 3.5), "CFD1": (80938, 1.7), "FSI3": (31965, 3.6)}


def _rel(a, b):
    return f"{(a / b - 1) * 100:+.2f} %"


def dfg(args):
    from matcal.fsi.fluid import FluidProperties, body_force, parabolic_inflow, solve_steady
    from matcal.fsi.meshing import dfg_channel

    t0 = time.perf_counter()
    tm = dfg_channel(h_cyl=args.h, h_far=args.h_far)
    zero = lambda x, y: np.zeros((2, len(x)))  # noqa: E731
    props = FluidProperties(rho=1.0, nu=1e-3)
    res = solve_steady(tm.mesh, props, {"inlet": lambda x, y: np.array([parabolic_inflow(y, 0.41, 0.3), 0 * y]),
                                        "walls": zero, "cylinder": zero})
    wall = time.perf_counter() - t0
    cd, cl = 2 * body_force(res, props, "cylinder") / (0.2 ** 2 * 0.1)
    pa, pb = res.basis_p.probes(np.array([[0.15, 0.25], [0.2, 0.2]])) @ res.p
    n = res.basis_v.N + res.basis_p.N
    print(f"DFG 2D-1  h_cyl={args.h} h_far={args.h_far}: {tm.mesh.nelements} triangles, {n} dofs, "
          f"{res.iterations} Newton iterations, {wall:.1f} s wall (mesh + solve)")
    for name, val, ref in (("c_D", cd, 5.57953523384), ("c_L", cl, 0.010618948146),
                           ("dp", pa - pb, 0.11752016697)):
        print(f"  {name:4s} = {val:.6f}   reference {ref:.6f}   error {_rel(val, ref)}")


def turek(args, case):
    from matcal.fsi.cases.turek_hron import REFERENCE, run

    def progress(info, tip, f):
        print(f"  t={info.t:7.3f} s  it={info.iterations:2d} lu={info.factorized} {info.wall_s:6.2f} s  "
              f"A=({tip[0] * 1e3:+.5f}, {tip[1] * 1e3:+.5f}) mm  drag={f[0]:.4f} lift={f[1]:.4f}",
              file=sys.stderr, flush=True)

    import os

    t0, c0 = time.perf_counter(), time.process_time()
    ts = run(case, t_end=args.t_end, progress=progress, h_solid=args.h, h_fluid=args.h_far,
             dt=args.dt, theta=args.theta)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    per_step = float(np.mean(ts.wall_s))
    print(f"Turek-Hron {case}: h_solid={args.h} h_fluid={args.h_far}: {ts.n_elements} triangles, "
          f"{ts.n_dofs} dofs, dt={args.dt} s, theta={args.theta}, {len(ts.t)} steps, {wall:.0f} s wall, "
          f"{per_step:.2f} s/step, {np.mean(ts.iterations):.1f} iterations/step; process CPU "
          f"{cpu / len(ts.t):.2f} s/step; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    td, tt = TURTLE["FSI1" if case == "FSI1" else "FSI3"]
    print(f"  vs turtleFSI ({td} dofs, {tt} s/step): time per step x{per_step / tt:.2f}, "
          f"per step and dof x{per_step / ts.n_dofs / (tt / td):.2f}")
    ref = REFERENCE[case]
    if case == "FSI1":
        got = dict(ux=ts.tip[-1, 0], uy=ts.tip[-1, 1], drag=ts.force[-1, 0], lift=ts.force[-1, 1])
        for k in ("ux", "uy", "drag", "lift"):
            print(f"  {k:5s} = {got[k]:.6g}   reference {ref[k]:.6g}   error {_rel(got[k], ref[k])}")
        print(f"  change over the last step: uy {abs(ts.tip[-1, 1] - ts.tip[-2, 1]) / abs(ts.tip[-1, 1]):.1e} (relative)")
    else:
        half = ts.t > ts.t[-1] / 2
        for k, col in (("ux", ts.tip[half, 0]), ("uy", ts.tip[half, 1])):
            mean, amp = 0.5 * (col.max() + col.min()), 0.5 * (col.max() - col.min())
            x = col - col.mean()
            f = np.fft.rfftfreq(len(x), d=args.dt)[np.argmax(np.abs(np.fft.rfft(x))[1:]) + 1]
            m0, a0, f0 = ref[k]
            print(f"  {k}: mean {mean:.4e} amp {amp:.4e} freq {f:.3f} Hz | reference {m0:.4e} +- {a0:.4e} "
                  f"at {f0} Hz | amplitude error {_rel(amp, a0)}, frequency error {_rel(f, f0)}")


def fin(args):
    from matcal.fsi.cases.fin import run_case

    import os

    out = args.out or "fin-benchmark"
    t0, c0 = time.perf_counter(), time.process_time()

    def progress(info, tip):
        print(f"  t={info.t:.4f} s it={info.iterations} lu={info.factorized} jmin={info.jmin:.3f} "
              f"{info.wall_s:.1f} s tip=({tip[0]:.2f}, {tip[1]:.2f}) mm", file=sys.stderr, flush=True)

    res = run_case(args.calibration, cycles=args.cycles, resolution=args.resolution, out_dir=out,
                   force=True, progress=progress)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    print(f"fin {args.resolution}: {res.n_dofs} dofs, {res.n_steps} steps of {res.dt:.4g} s, "
          f"{wall:.0f} s wall = {wall / args.cycles / 60:.1f} min per cycle (target <= 10), "
          f"{np.mean(res.wall_s):.2f} s/step; process CPU {cpu:.0f} s = {cpu / args.cycles / 60:.1f} min "
          f"per cycle; load average during the run {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    td, tt = TURTLE["FSI1"]
    print(f"  vs turtleFSI FSI1 ({td} dofs, {tt} s/step): per step and dof "
          f"x{np.mean(res.wall_s) / res.n_dofs / (tt / td):.2f}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=["dfg", "fsi1", "fsi2", "fsi3", "fin"])
    p.add_argument("--h", type=float, default=None, help="element size at the body, m")
    p.add_argument("--h-far", type=float, default=0.04)
    p.add_argument("--dt", type=float, default=None)
    p.add_argument("--theta", type=float, default=None)
    p.add_argument("--t-end", type=float, default=None)
    p.add_argument("--resolution", default="coarse")
    p.add_argument("--cycles", type=int, default=1)
    p.add_argument("--calibration", default="calibrations/moldstar30.json")
    p.add_argument("--out", default=None)
    a = p.parse_args(argv)
    if a.what == "dfg":
        a.h = a.h or 0.006
        dfg(a)
    elif a.what == "fin":
        fin(a)
    else:
        case = a.what.upper()
        steady = case == "FSI1"
        a.h = a.h or (0.006 if steady else 0.01)
        a.dt = a.dt or (1.0 if steady else 0.002)
        a.theta = a.theta or (1.0 if steady else 0.51)
        a.t_end = a.t_end or (30.0 if steady else 10.0)
        turek(a, case)


if __name__ == "__main__":
    main()
