"""FSI benchmarks: DFG 2D-1, Turek-Hron FSI1 (FSI2/FSI3 long), flapping-fin cycle time.

Run from the repository root:

    python benchmarks/fsi.py dfg [--h 0.006]
    python benchmarks/fsi.py fsi1 [--h 0.006] [--dt 1.0] [--t-end 30]
    python benchmarks/fsi.py fsi2|fsi3 [--h 0.01] [--dt 0.002] [--t-end 10] [--window 1.5]   # hours
                             [--checkpoint S.npz [--resume]]   # state every 100 steps; continue a stopped run
    python benchmarks/fsi.py fin [--resolution coarse] [--cycles 1] [--calibration CAL.json]
    python benchmarks/fsi.py axi [--n 40] [--steps 10]     # axisymmetric vs planar time per step, sphere drag
    python benchmarks/fsi.py axi --re [--h 0.025] [--h-far 1.5] [--side 15]   # sphere C_D at Re = 20, 50, 100
    python benchmarks/fsi.py axi --shape [--steps 12]      # Newton with / without the shape derivative
    python benchmarks/fsi.py bell [--resolution coarse] [--cycles 1] [--calibration CAL.json] [--out DIR]
    python benchmarks/fsi.py bell-dt [--t-end 0.2]           # fz in the early contraction at dt and dt/2
    python benchmarks/fsi.py bell-h [--t-end 0.2]            # the same, coarse vs medium mesh
    python benchmarks/fsi.py speed --case fin|bell [--swim] [--steps 20]  # where the time goes, per sparse solver
    python benchmarks/fsi.py speed --case bell --predictor linear       # Newton predictor: constant vs linear
    python benchmarks/fsi.py speed --case fin|bell [--swim] --against REV  # the package at git REV vs this checkout
    python benchmarks/fsi.py vortex --out RUN_DIR           # vortex_frames.csv/.png per saved frame of a bell run, dI/dt vs F_z
    python benchmarks/fsi.py piston [--resolution coarse]   # starting jet: formation number (Gharib et al. 3.6-4.5)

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
    from matcal.fsi.traction import surface_force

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
    sd, sl = 2 * surface_force(tm.mesh, ["cylinder"], np.arange(tm.mesh.nelements), res.v, res.p,
                               np.zeros_like(res.v), props.mu) / (0.2 ** 2 * 0.1)
    for name, val, ref in (("c_D", cd, 5.57953523384), ("c_L", cl, 0.010618948146),
                           ("dp", pa - pb, 0.11752016697),
                           ("c_D surface integral", sd, 5.57953523384), ("c_L surface integral", sl, 0.010618948146)):
        print(f"  {name:4s} = {val:.6f}   reference {ref:.6f}   error {_rel(val, ref)}")


def turek(args, case):
    from matcal.fsi.cases.turek_hron import REFERENCE, run

    def progress(info, tip, f, fs):
        print(f"  t={info.t:7.3f} s  it={info.iterations:2d} lu={info.factorized} {info.wall_s:6.2f} s  "
              f"A=({tip[0] * 1e3:+.5f}, {tip[1] * 1e3:+.5f}) mm  drag={f[0]:.4f} lift={f[1]:.4f}  "
              f"surface drag={fs[0]:.4f} lift={fs[1]:.4f}", file=sys.stderr, flush=True)

    import os

    t0, c0 = time.perf_counter(), time.process_time()
    if args.checkpoint and os.path.exists(args.checkpoint) and not args.resume:
        raise SystemExit(f"checkpoint {args.checkpoint} exists: pass --resume to continue from it, or another path")
    ts = run(case, t_end=args.t_end, progress=progress, h_solid=args.h, h_fluid=args.h_far,
             dt=args.dt, theta=args.theta, checkpoint=args.checkpoint, resume=args.resume)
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
        for k, val in (("drag", ts.force_surface[-1, 0]), ("lift", ts.force_surface[-1, 1])):
            print(f"  {k:5s} = {val:.6g}   (surface integral of sigma n)   error {_rel(val, ref[k])}")
        print(f"  change over the last step: uy {abs(ts.tip[-1, 1] - ts.tip[-2, 1]) / abs(ts.tip[-1, 1]):.1e} (relative)")
    else:
        from fsi_periodic import periodic_figures

        win = ts.t >= ts.t[-1] - args.window
        print(f"  periodic state over the last {args.window} s (per-period mean/amplitude, crossing frequency):")
        for k, col in (("ux", ts.tip[:, 0]), ("uy", ts.tip[:, 1]), ("drag", ts.force[:, 0]), ("lift", ts.force[:, 1]),
                       ("drag (surface)", ts.force_surface[:, 0]), ("lift (surface)", ts.force_surface[:, 1])):
            if k.split()[0] not in ref:
                continue
            r = periodic_figures(ts.t[win], col[win])
            m0, a0, f0 = ref[k.split()[0]]
            print(f"  {k:5s} mean {r['mean']:+.4e} amp {r['amp']:.4e} freq {r['f_cross']:.3f} Hz | reference "
                  f"{m0:+.4e} +- {a0:.4e} at {f0} Hz | amplitude error {_rel(r['amp'], a0)}, "
                  f"frequency error {_rel(r['f_cross'], f0)}")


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


def bell(args):
    """One (or more) bell gait cycles: dofs, steps, wall/CPU time, fz over the phases, margin travel."""
    import os

    from matcal.fsi.cases.bell import BellSetup, run_case
    from matcal.fsi.gait import PHASES, phase_of

    out = args.out or "bell-benchmark"
    t0, c0 = time.perf_counter(), time.process_time()

    def progress(info, fz, margin):
        print(f"  t={info.t:.4f} s it={info.iterations} lu={info.factorized} jmin={info.jmin:.3f} "
              f"{info.wall_s:.1f} s fz={fz:+.4f} N margin=({margin[0]:.2f}, {margin[1]:.2f}) mm",
              file=sys.stderr, flush=True)

    cal = args.calibration if args.calibration.endswith("calibration.json") else \
        "calibrations/moldstar30/damping/calibration.json"
    res = run_case(cal, cycles=args.cycles, resolution=args.resolution, out_dir=out, force=True,
                   progress=progress)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    g = BellSetup().gait
    print(f"bell {args.resolution}: {res.n_dofs} dofs, {res.n_steps} steps of {res.dt:.4g} s, {wall:.0f} s wall "
          f"= {wall / args.cycles / 60:.1f} min per cycle, {np.mean(res.wall_s):.2f} s/step; process CPU "
          f"{cpu:.0f} s; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    ph = phase_of(g, res.t_s)
    dt = np.diff(np.concatenate([[0.0], res.t_s]))
    for k, name in enumerate(PHASES):
        m = ph == k
        if m.any():
            print(f"  {name:15s}: fz mean {res.fz_N[m].mean():+.4f} N, min {res.fz_N[m].min():+.4f}, "
                  f"max {res.fz_N[m].max():+.4f}, impulse {np.sum(res.fz_N[m] * dt[m]):+.5f} N s")
    print(f"  cycle impulse {np.sum(res.fz_N * dt):+.5f} N s; margin travel r {np.ptp(res.margin_mm[:, 0]):.2f} mm, "
          f"z {np.ptp(res.margin_mm[:, 1]):.2f} mm; rest margin ({res.rest_margin_mm[0]:.2f}, "
          f"{res.rest_margin_mm[1]:.2f}) mm")
    from matcal.fsi.cases.bell import build, solids_from_records, static_pull
    from matcal.fsi.gait import string_motion

    fsi, tm = build(solids_from_records(cal), args.resolution)
    d, _ = string_motion(g, g.contraction_s)
    a = static_pull(fsi, tm.points, d)["A"]
    print(f"  solid only, no water: string at ({d[0]:.2f}, {d[1]:.2f}) mm moves the margin by "
          f"({a[0]:+.2f}, {a[1]:+.2f}) mm from the rest shape")


def _bell_window(res, t_end):
    import tempfile

    from matcal.fsi.cases.bell import BellSetup, run_case

    cal = "calibrations/moldstar30/damping/calibration.json"
    n = res["steps_per_cycle"]
    with tempfile.TemporaryDirectory() as out:
        r = run_case(cal, resolution=res, out_dir=out, max_steps=int(round(t_end / BellSetup().gait.cycle_s * n)))
    print(f"  h_bell = {res['h_bell'] * 1e3:.1f} mm, {n} steps per cycle (dt = {r.dt * 1e3:.1f} ms): {r.n_dofs} dofs, "
          f"{r.n_steps} steps, {np.sum(r.wall_s):.0f} s", flush=True)
    return r


def _bell_compare(label, a, b, every):
    fb = b.fz_N[every - 1::every]  # b at a's times
    err = np.linalg.norm(a.fz_N - fb) / np.linalg.norm(fb)
    k = int(np.argmax(fb))
    print(f"bell fz, {label}: relative L2 difference {err * 100:.1f} %; peak {a.fz_N.max():.4f} N at "
          f"{a.t_s[np.argmax(a.fz_N)]:.3f} s vs {fb[k]:.4f} N at {b.t_s[every - 1::every][k]:.3f} s; impulse "
          f"{np.sum(a.fz_N) * a.dt:.5f} vs {np.sum(b.fz_N) * b.dt:.5f} N s")


def bell_dt(args):
    """fz over the start of the contraction on the coarse bell mesh at 150 and 300 steps per cycle."""
    from matcal.fsi.cases.bell import RESOLUTIONS

    t_end = args.t_end or 0.2
    a = _bell_window(dict(RESOLUTIONS["coarse"], steps_per_cycle=150), t_end)
    b = _bell_window(dict(RESOLUTIONS["coarse"], steps_per_cycle=300), t_end)
    _bell_compare(f"up to t = {t_end} s, dt vs dt/2", a, b, 2)


def bell_h(args):
    """fz over the start of the contraction, coarse vs medium bell mesh, both at 150 steps per cycle."""
    from matcal.fsi.cases.bell import RESOLUTIONS

    t_end = args.t_end or 0.2
    a = _bell_window(dict(RESOLUTIONS["coarse"], steps_per_cycle=150), t_end)
    b = _bell_window(dict(RESOLUTIONS["medium"], steps_per_cycle=150), t_end)
    _bell_compare(f"up to t = {t_end} s, coarse vs medium mesh", a, b, 1)


def _plate_tank(n):
    """Annular plate (r 20-50 mm, z 45-55 mm) in a closed tank r < 50 mm, z < 100 mm; n cells across r."""
    from skfem import MeshTri

    from matcal.fsi.meshing import TaggedMesh

    R, nz = 0.05, max(2, n // 10)
    r = np.linspace(0.0, R, n + 1)
    z = np.unique(np.concatenate([np.linspace(0, 0.045, 4 * n // 5 + 1), np.linspace(0.045, 0.055, nz + 1),
                                  np.linspace(0.055, 0.1, 4 * n // 5 + 1)]))
    m = MeshTri.init_tensor(r, z)
    c = m.p[:, m.t].mean(axis=1)
    solid = (c[0] > 0.02) & (c[1] > 0.045) & (c[1] < 0.055)
    m = m.with_subdomains({"solid": np.flatnonzero(solid), "fluid": np.flatnonzero(~solid)}).with_boundaries({
        "axis": lambda x: np.isclose(x[0], 0.0), "wall": lambda x: np.isclose(x[0], R),
        "bottom": lambda x: np.isclose(x[1], 0.0), "top": lambda x: np.isclose(x[1], 0.1)})
    return TaggedMesh(m)


def axi(args):
    """Time per step of the same plate-in-tank case, axisymmetric (axis = symmetry) and planar
    (axis = a no-slip wall), and the sphere-in-tube drag against Bohlin's wall correction."""
    import os

    from matcal.fsi.coupling import MonolithicFSI, SolidProperties
    from matcal.fsi.fluid import FluidProperties, body_force, solve_steady

    tm = _plate_tank(args.n)
    still = lambda t, X: (np.zeros_like(X), np.zeros_like(X))  # noqa: E731
    print(f"plate in tank: {tm.mesh.nelements} triangles, {args.steps} steps of 8 ms, theta = 0.5, "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    per = {}
    for axisym in (False, True):
        walls = ("wall", "bottom", "top") if axisym else ("wall", "bottom", "top", "axis")
        fsi = MonolithicFSI(tm, FluidProperties(1000.0, 1e-3), SolidProperties(2e5, 0.4, 1000.0),
                            {n: still for n in walls}, dt=0.008, theta=0.5, pin_pressure=True,
                            axisymmetric=axisym, symmetry=("axis",) if axisym else ())
        sd = fsi.solid_dofs
        ax = sd[sd % 2 == 1]
        fsi.v[ax] = 0.05 * ((0.05 - fsi.bv.doflocs[0, ax]) / 0.03) ** 2
        fsi.vo[:] = fsi.v
        infos = [fsi.step()]
        c0 = time.process_time()
        infos += [fsi.step() for _ in range(args.steps - 1)]
        cpu = (time.process_time() - c0) / (args.steps - 1)
        wall = np.array([i.wall_s for i in infos])
        its = np.array([i.iterations for i in infos])
        per[axisym] = (wall[1:].mean() / its[1:].mean(), cpu / its[1:].mean())
        print(f"  {'axisymmetric' if axisym else 'planar      '}: {fsi.n_dofs} dofs, {wall[1:].mean():.3f} s/step "
              f"(after the first step, {wall[0]:.2f} s), process CPU {cpu:.3f} s/step, "
              f"{its[1:].mean():.1f} iterations/step, {per[axisym][0]:.3f} s/iteration")
    print(f"  axisymmetric / planar per iteration: wall x{per[True][0] / per[False][0]:.2f}, "
          f"CPU x{per[True][1] / per[False][1]:.2f}")

    from matcal.fsi.meshing import _Gmsh, _curves_where, _extract, _size_field

    lam = 0.2
    bohlin = 1.0 / (1 - 2.10444 * lam + 2.08877 * lam ** 3 - 0.94813 * lam ** 5 - 1.372 * lam ** 6
                    + 3.87 * lam ** 8 - 4.19 * lam ** 10)
    print(f"sphere a/R = {lam} on the axis of a tube (length 8 R), Stokes (Re = 2e-4); Bohlin K = {bohlin:.5f}")
    for h in (0.04, 0.02, 0.01):
        with _Gmsh() as gmsh:
            occ = gmsh.model.occ
            tube = occ.addRectangle(0.0, -4.0, 0.0, 1.0, 8.0)
            (surf,), _ = occ.cut([(2, tube)], [(2, occ.addDisk(0, 0, 0, lam, lam))])
            occ.synchronize()
            sph = _curves_where(gmsh, lambda x, y: np.hypot(x, y) < 1.01 * lam and x > 1e-9)
            _size_field(gmsh, sph, h, max(0.08, 5 * h), 0.5 * lam, 3 * lam)
            tms = _extract(gmsh, {"fluid": [surf[1]]}, {
                "axis": _curves_where(gmsh, lambda x, y: x < 1e-9), "sphere": sph,
                "walls": _curves_where(gmsh, lambda x, y: x > 1 - 1e-9 or abs(abs(y) - 4) < 1e-9)}, {})
        props, U = FluidProperties(1.0, 1.0), 1e-3
        t0 = time.perf_counter()
        res = solve_steady(tms.mesh, props, {"sphere": lambda x, y: np.array([0 * x, U + 0 * x]),
                                             "walls": lambda x, y: np.zeros((2, len(x)))},
                           axisymmetric=True, symmetry=("axis",), pin_pressure=True)
        K = -body_force(res, props, "sphere")[1] / (6 * np.pi * lam * U)
        print(f"  h = {h:5.3f}: {res.basis_v.N + res.basis_p.N:6d} dofs, K = {K:.5f} ({_rel(K, bohlin)}), "
              f"{time.perf_counter() - t0:.1f} s")


def axi_re(args):
    """Sphere (D = 1) in a uniform stream, steady axisymmetric wake at Re = 20, 50, 100 (Newton
    continuation), C_D vs the Clift-Grace-Weber standard drag curve 24/Re (1 + 0.1935 Re^0.6305)."""
    from matcal.fsi.fluid import FluidProperties, body_force, solve_steady
    from matcal.fsi.meshing import _Gmsh, _curves_where, _extract, _size_field

    a, side, up, down = 0.5, args.side, 10.0 * args.side / 15.0, 2.0 * args.side
    h = args.h or 0.025
    with _Gmsh() as gmsh:
        occ = gmsh.model.occ
        (surf,), _ = occ.cut([(2, occ.addRectangle(0.0, -up, 0.0, side, up + down))], [(2, occ.addDisk(0, 0, 0, a, a))])
        occ.synchronize()
        sph = _curves_where(gmsh, lambda x, y: np.hypot(x, y) < 1.01 * a and x > 1e-9)
        _size_field(gmsh, sph, h, args.h_far, 0.2 * a, 10 * a, box=(0, 2 * a, -1.5 * a, 6 * a, 4 * h))
        tm = _extract(gmsh, {"fluid": [surf[1]]}, {
            "axis": _curves_where(gmsh, lambda x, y: x < 1e-9), "sphere": sph,
            "side": _curves_where(gmsh, lambda x, y: x > side - 1e-9),
            "inlet": _curves_where(gmsh, lambda x, y: y < -up + 1e-9),
            "outlet": _curves_where(gmsh, lambda x, y: y > down - 1e-9)}, {})
    print(f"sphere D = 1 in a stream: side {side} (slip), inlet {up} upstream, outlet {down} downstream, "
          f"h = {h} at the sphere, {args.h_far} far; {tm.mesh.nelements} triangles")
    res = None
    for Re in (20.0, 50.0, 100.0):
        props = FluidProperties(1.0, 1.0 / Re)
        t0 = time.perf_counter()
        res = solve_steady(tm.mesh, props, {"sphere": lambda x, y: np.zeros((2, len(x))),
                                            "inlet": lambda x, y: np.array([0 * x, 1 + 0 * x])},
                           axisymmetric=True, symmetry=("axis", "side"), initial=res)
        cd = body_force(res, props, "sphere")[1] / (0.5 * np.pi * a ** 2)
        ref = 24 / Re * (1 + 0.1935 * Re ** 0.6305)
        print(f"  Re = {Re:5.0f}: {res.basis_v.N + res.basis_p.N} dofs, {res.iterations} Newton its, "
              f"{time.perf_counter() - t0:.1f} s, C_D = {cd:.4f}, standard drag curve {ref:.4f} ({_rel(cd, ref)})")


def axi_shape(args):
    """Newton with and without the shape derivative (MonolithicFSI.shape_derivative) on a
    planar strip released at 0.5 m/s tip speed in water (fin_tank, free length 50 mm)."""
    from matcal.fsi.coupling import MonolithicFSI, SolidProperties
    from matcal.fsi.fluid import FluidProperties
    from matcal.fsi.meshing import FinGeometry, fin_tank

    geom = FinGeometry(free_length=0.05, tank=(-0.04, 0.09, -0.05, 0.05))
    tm = fin_tank(geom, h_fin=0.0025, h_far=0.015)
    still = lambda t, X: (np.zeros_like(X), np.zeros_like(X))  # noqa: E731
    for flag in (False, True):
        fsi = MonolithicFSI(tm, FluidProperties(1000.0, 1e-6), SolidProperties(2e5, 0.4, 1000.0),
                            {n: still for n in ("walls", "open", "connector", "clamp")}, dt=0.008, theta=0.5,
                            pin_pressure=True, shape_derivative=flag)
        sd = fsi.solid_dofs
        ax = sd[sd % 2 == 1]
        fsi.v[ax] = 0.5 * (fsi.bv.doflocs[0, ax] / geom.free_length) ** 2
        fsi.vo[:] = fsi.v
        infos = [fsi.step() for _ in range(args.steps)]
        print(f"  shape_derivative={flag!s:5}: {fsi.n_dofs} dofs, iterations per step "
              f"{[i.iterations for i in infos]}, {sum(i.factorized for i in infos)} factorisations, "
              f"{sum(i.wall_s for i in infos):.1f} s wall")

    class FreshNewton(MonolithicFSI):
        """Plain Newton: a new factorisation at every iteration, no Anderson mixing; records |dv|."""

        def _solve(self, rhs):
            out = super()._solve(rhs)
            self._stale = True
            self.history.append(float(np.abs(out[self.free < self.nv]).max()))
            return out

    for flag in (False, True):
        fsi = FreshNewton(tm, FluidProperties(1000.0, 1e-6), SolidProperties(2e5, 0.4, 1000.0),
                          {n: still for n in ("walls", "open", "connector", "clamp")}, dt=0.008, theta=0.5,
                          pin_pressure=True, shape_derivative=flag, anderson=0)
        sd = fsi.solid_dofs
        ax = sd[sd % 2 == 1]
        fsi.v[ax] = 0.5 * (fsi.bv.doflocs[0, ax] / geom.free_length) ** 2
        fsi.vo[:] = fsi.v
        fsi.history = []
        fsi.step(), fsi.step()
        fsi.history = []
        fsi.step()
        print(f"  plain Newton, shape_derivative={flag!s:5}, step 3: |dv| (m/s) per iteration "
              + " ".join(f"{x:.1e}" for x in fsi.history))


def _speed_build(case, resolution, swim=False):
    """The coarse fin or bell solver at its start (bell: after the rest-shape preload; ``swim``: free)."""
    cal = "calibrations/moldstar30/damping/calibration.json"
    if case == "fin":
        from matcal.fsi.cases.fin import build, solid_from_record

        return build(solid_from_record(cal), resolution)[0]
    from matcal.fsi.cases.bell import BellSetup, build, preload, solids_from_records

    setup = BellSetup(swim=swim)
    fsi = build(solids_from_records(cal, None, setup), resolution, setup)[0]
    preload(fsi)
    return fsi


def speed(args):
    """The first ``--steps`` steps of the coarse fin or bell cycle once per sparse solver (SuperLU, then
    MKL PARDISO when pypardiso is installed), in one process: wall time split into assembly,
    factorisation, back-solves and mesh extension, Newton iterations, and the largest state difference."""
    import os

    if args.against:
        return speed_against(args)
    from matcal.fsi.linsolve import pardiso_available

    if args.save:  # one run with the default backend, its state saved (speed --against)
        return _speed_run(_speed_build(args.case, args.resolution, args.swim), args,
                          os.environ.get("MATCAL_SPARSE_SOLVER", "default solver"))
    backends = ["superlu"] + (["pardiso"] if pardiso_available() else [])
    if args.predictor != "constant":  # one backend, the Newton predictors compared instead
        backends = backends[-1:]
        runs = {}
        for pr in ("constant", args.predictor):
            os.environ["MATCAL_SPARSE_SOLVER"] = backends[0]
            fsi = _speed_build(args.case, args.resolution, args.swim)
            fsi.predictor = pr
            runs[pr] = _speed_run(fsi, args, f"{backends[0]}, {pr} predictor")
        os.environ.pop("MATCAL_SPARSE_SOLVER")
        (w0, v0, u0, c0), (w1, v1, u1, c1) = runs["constant"], runs[args.predictor]
        print(f"  {args.predictor} / constant predictor wall time x{w1 / w0:.2f}, CPU x{c1 / c0:.2f}; largest difference of the state: "
              f"velocity {np.abs(v1 - v0).max() / np.abs(v0).max():.1e}, displacement "
              f"{np.abs(u1 - u0).max() / np.abs(u0).max():.1e} (relative to the largest value)")
        return
    runs = {}
    for be in backends:
        os.environ["MATCAL_SPARSE_SOLVER"] = be  # read when the solver is built
        fsi = _speed_build(args.case, args.resolution, args.swim)
        runs[be] = _speed_run(fsi, args, be)
    os.environ.pop("MATCAL_SPARSE_SOLVER")
    if len(runs) == 2:
        (w0, v0, u0, c0), (w1, v1, u1, c1) = runs["superlu"], runs["pardiso"]
        print(f"  pardiso / superlu wall time x{w1 / w0:.2f}, CPU x{c1 / c0:.2f}; largest difference of the state: velocity "
              f"{np.abs(v1 - v0).max() / np.abs(v0).max():.1e}, displacement {np.abs(u1 - u0).max() / np.abs(u0).max():.1e} "
              "(relative to the largest value)")


def speed_against(args):
    """The same ``--steps`` steps with the package at git revision ``--against`` and with this checkout's,
    each in its own process started by this one (one after the other, the same load), and their ratios:
    process CPU and wall time, per phase where both report it, iterations, factorisations, and the largest
    difference of the final states."""
    import json
    import os
    import subprocess
    import tempfile
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        old.mkdir()
        arch = subprocess.run(["git", "-C", str(repo), "archive", args.against, "matcal", "data", "calibrations"],
                              check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(old)], input=arch, check=True)
        for label, root in ((args.against, old), ("this checkout", repo)):
            state = Path(tmp) / f"{'old' if root == old else 'new'}.npz"
            cmd = [sys.executable, str(Path(__file__).resolve()), "speed", "--case", args.case, "--steps",
                   str(args.steps), "--resolution", args.resolution, "--save", str(state)] + (["--swim"] if args.swim else [])
            env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
                                                                           if p and Path(p).resolve() != repo]))
            print(f"-- {label} ({root}):", flush=True)
            subprocess.run(cmd, env=env, cwd=repo, check=True)
            with np.load(state) as z:
                out[label] = {k: z[k] for k in z.files}
    a, b = out[args.against], out["this checkout"]
    ta, tb = json.loads(str(a["timing"])), json.loads(str(b["timing"]))
    print(f"this checkout / {args.against}, {args.case}{' swim' if args.swim else ''} {args.resolution}, {args.steps} steps: "
          f"process CPU x{b['cpu'] / a['cpu']:.2f} ({a['cpu']:.1f} -> {b['cpu']:.1f} s), wall x{b['wall'] / a['wall']:.2f}; "
          f"iterations {int(a['iterations'])} -> {int(b['iterations'])}, factorisations {ta['factorizations']} -> "
          f"{tb['factorizations']}")
    ca, cb = ta.get("cpu"), tb.get("cpu")
    for k in ("assembly", "factorize", "solve", "mesh"):
        cpu = f", CPU {ca[k]:.1f} -> {cb[k]:.1f} s (x{cb[k] / max(ca[k], 1e-9):.2f})" if ca and cb else ""
        print(f"  {k:9s}: wall {ta[k]:.1f} -> {tb[k]:.1f} s (x{tb[k] / max(ta[k], 1e-9):.2f}){cpu}")
    for k in ("v", "u", "p"):
        print(f"  largest difference of {k}: {np.abs(b[k] - a[k]).max() / np.abs(a[k]).max():.1e} of its largest value")


def _speed_run(fsi, args, label):
    """``args.steps`` steps of ``fsi``, the time split printed (wall, and process CPU where the solver
    reports it); (wall s, v, u, CPU s). ``args.save``: the state and figures to that .npz as well."""
    import json
    import os

    t0, c0 = time.perf_counter(), time.process_time()
    infos = [fsi.step() for _ in range(args.steps)]
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    tm = fsi.timing
    tc = tm.get("cpu")
    its = sum(i.iterations for i in infos)
    phases = ("assembly", "factorize", "solve", "mesh")
    if tc:
        split = "wall/CPU: " + ", ".join(f"{k} {tm[k]:.1f}/{tc[k]:.1f} s" for k in phases) + \
            f", other {wall - sum(tm[k] for k in phases):.1f}/{cpu - sum(tc[k] for k in phases):.1f} s"
    else:
        split = "wall: " + ", ".join(f"{k} {tm[k]:.1f} s" for k in phases) + f", other {wall - sum(tm[k] for k in phases):.1f} s"
    print(f"{args.case}{' swim' if args.swim else ''} {args.resolution}, {label}: {fsi.n_dofs} unknowns, "
          f"{args.steps} steps, wall {wall:.1f} s ({wall / args.steps:.2f} s/step), process CPU {cpu:.1f} s "
          f"({cpu / args.steps:.2f} s/step); {its} iterations ({its / args.steps:.1f}/step), "
          f"{tm['factorizations']} factorisations, {tm['solves']} back-solves; {split}; "
          f"load average {os.getloadavg()[0]:.1f}", flush=True)
    if getattr(args, "save", None):
        np.savez(args.save, v=fsi.v, u=fsi.u, p=fsi.p, wall=wall, cpu=cpu, iterations=its, timing=json.dumps(tm))
    return wall, fsi.v.copy(), fsi.u.copy(), cpu


#: the per-frame vortex measures of ``vortex``, beside the run's per-step vortex.csv / vortex.png
FRAMES_CSV, FRAMES_PNG = "vortex_frames.csv", "vortex_frames.png"


def vortex(args):
    """Vortex measures per saved frame of a finished bell run (``--out`` = its output directory):
    vortex_frames.csv and vortex_frames.png beside the run's own per-step vortex.csv / vortex.png, and
    the impulse balance dI/dt = -F_z (fluid force on the bell) compared over the frames."""
    from pathlib import Path

    from matcal.fsi.cases.bell import BellSetup
    from matcal.fsi.vortex import _csv_columns, impulse_rate, run_vortex
    from matcal.report.vortexplots import vortex_png

    setup = BellSetup()
    run = Path(args.out)
    rows = run_vortex(run, 0.4 * setup.geometry.radius, setup.fluid.rho, jet=-1, force=True,
                      name=FRAMES_CSV)
    fc = _csv_columns(run / "forces.csv")
    vortex_png(run / FRAMES_PNG, rows, fc["t_s"], fc["fz_N"])
    t = np.array([r["t_s"] for r in rows])
    I = np.array([r["impulse_z_N_s"] for r in rows])
    for r in rows:
        print(f"  t={r['t_s']:.3f} s  start Gamma {r['start_circulation_m2_s'] * 1e4:+.2f} cm2/s at "
              f"({r['start_r_mm']:.1f}, {r['start_z_mm']:.1f}) mm, stop Gamma {r['stop_circulation_m2_s'] * 1e4:+.2f} "
              f"cm2/s at ({r['stop_r_mm']:.1f}, {r['stop_z_mm']:.1f}) mm, I_z {r['impulse_z_N_s'] * 1e3:+.3f} mN s")
    if len(t) >= 3:
        dI = impulse_rate(t, I)
        fz = np.interp(t, fc["t_s"], fc["fz_N"])
        err = np.linalg.norm(dI + fz) / max(np.linalg.norm(fz), 1e-30)
        print(f"impulse balance over {len(t)} frames: |dI/dt + F_z| / |F_z| = {err * 100:.1f} % (L2); "
              f"F_z impulse {np.trapezoid(fz, t) * 1e3:+.3f} mN s, ring impulse change {(I[-1] - I[0]) * 1e3:+.3f} mN s")
    print(f"wrote {run / FRAMES_CSV} and {run / FRAMES_PNG}")


def piston(args):
    """Piston-cylinder starting jet (Re = 1000, L/D = 8): circulation discharged vs the leading ring's."""
    from matcal.fsi.cases.piston import PistonSetup, run

    setup = PistonSetup()

    def progress(info, row):
        t, ld, tot, ring, zc = row
        print(f"  t={t:.3f} s L/D={ld:.2f} it={info.iterations} lu={info.factorized} {info.wall_s:.1f} s "
              f"Gamma total {tot * 1e4:.3f} cm2/s, ring {ring * 1e4:.3f} cm2/s, cut z={zc * 1e3:.1f} mm",
              file=sys.stderr, flush=True)

    r = run(setup, args.resolution, progress)
    ts = np.linspace(0.0, setup.stroke_s, 20001)
    slug = float(np.trapezoid([0.5 * setup.velocity(t) ** 2 for t in ts], ts))
    print(f"piston {args.resolution}: D = {setup.diameter * 1e3:.0f} mm, Re = "
          f"{setup.u_piston * setup.diameter / setup.fluid.nu:.0f}, stroke L/D = {setup.stroke_ratio}, "
          f"{r.n_dofs} unknowns, {len(r.t_s)} steps, {r.wall_s:.0f} s wall")
    print(f"  final total circulation {r.total_m2_s[-1] * 1e4:.3f} cm2/s, leading ring {r.ring_m2_s[-1] * 1e4:.3f} "
          f"cm2/s ({'separated at z = %.1f mm' % (r.z_cut_m[-1] * 1e3) if r.separated else 'not separated'}); "
          f"slug model Gamma = int U_p^2/2 dt = {slug * 1e4:.3f} cm2/s")
    print(f"  formation number L/D = {r.formation:.2f} (Gharib, Rambod & Shariff 1998: 3.6-4.5)")


def _dfg(a):
    a.h = a.h or 0.006
    dfg(a)


def _axi(a):
    if a.shape:
        axi_shape(a)
    elif a.re:
        a.h_far = 1.5 if a.h_far == 0.04 else a.h_far
        axi_re(a)
    else:
        axi(a)


def _turek_case(a):
    """fsi1 / fsi2 / fsi3 with their defaults (FSI1 steady, marched with theta = 1)."""
    case = a.what.upper()
    steady = case == "FSI1"
    a.h = a.h or (0.006 if steady else 0.01)
    a.dt = a.dt or (1.0 if steady else 0.002)
    a.theta = a.theta or (1.0 if steady else 0.51)
    a.t_end = a.t_end or (30.0 if steady else 10.0)
    turek(a, case)


#: The ``what`` argument -> its function.
DISPATCH = {"dfg": _dfg, "fsi1": _turek_case, "fsi2": _turek_case, "fsi3": _turek_case, "fin": fin, "axi": _axi,
            "bell": bell, "bell-dt": bell_dt, "bell-h": bell_h, "speed": speed, "vortex": vortex,
            "piston": piston}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=list(DISPATCH))
    p.add_argument("--case", choices=["fin", "bell"], default="fin", help="speed: which coarse cycle")
    p.add_argument("--h", type=float, default=None, help="element size at the body, m")
    p.add_argument("--h-far", type=float, default=0.04)
    p.add_argument("--dt", type=float, default=None)
    p.add_argument("--theta", type=float, default=None)
    p.add_argument("--t-end", type=float, default=None)
    p.add_argument("--window", type=float, default=1.5, help="fsi2/fsi3: analyse the last WINDOW seconds")
    p.add_argument("--checkpoint", default=None, help="fsi1/2/3: write the solver state to this .npz every 100 steps")
    p.add_argument("--resume", action="store_true", help="fsi1/2/3: continue from --checkpoint (log with 2>>)")
    p.add_argument("--resolution", default="coarse")
    p.add_argument("--cycles", type=int, default=1)
    p.add_argument("--calibration", default="calibrations/moldstar30.json")
    p.add_argument("--out", default=None)
    p.add_argument("--n", type=int, default=40, help="axi: cells across the tank radius")
    p.add_argument("--steps", type=int, default=10, help="axi, speed: time steps per run")
    p.add_argument("--swim", action="store_true", help="speed --case bell: the free-swimming bell")
    p.add_argument("--predictor", choices=["constant", "linear"], default="constant",
                   help="speed: linear = compare the Newton predictors (constant vs linear) on one backend")
    p.add_argument("--against", default=None, metavar="REV",
                   help="speed: the same steps with the package at git revision REV, then this checkout's; ratios")
    p.add_argument("--save", default=None, help=argparse.SUPPRESS)  # speed: state + figures to this .npz
    p.add_argument("--re", action="store_true", help="axi: sphere drag at Re = 20, 50, 100 instead")
    p.add_argument("--shape", action="store_true", help="axi: Newton with/without the shape derivative instead")
    p.add_argument("--side", type=float, default=15.0, help="axi --re: side-wall radius in diameters")
    a = p.parse_args(argv)
    DISPATCH[a.what](a)



if __name__ == "__main__":
    main()
