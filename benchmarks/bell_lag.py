"""Why the bell lags its string: dry natural periods against the wet ring-down.

Run from the repository root:

    python benchmarks/bell_lag.py dry [--resolution rough]
        # slowest dry modes (solid only, no water) of the six-fin and the isotropic bell
    python benchmarks/bell_lag.py ring [--coast 6] [--dt 0.025] [--out DIR]
        # FSI: the default 0.5 s contraction, then the string held; the margin's
        # ring-down fitted (wet natural period, damping) against the dry period

Both use the bundled Mold Star 30 / Ecoflex 30 damping records and the bundled
bell file (six-fin law, string at one vertex).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

CAL = "calibrations/moldstar30/damping/calibration.json"


def _held(fsi):
    return np.concatenate(list(fsi.motion_dofs.values()) + [fsi.symmetry_dofs])


def dry(args):
    from matcal.fsi.bellmodes import dry_modes
    from matcal.fsi.cases import bell
    from matcal.fsi.gait import Gait, string_motion

    d_end, _ = string_motion(Gait(), Gait().contraction_s)
    print(f"dry modes, {args.resolution} mesh; periods in s (slowest first); margin point A's (r, z) share")
    for law in ("homogenised", "isotropic"):
        setup = bell.BellSetup(solid_law=law)
        fsi, tm = bell.build(bell.solids_from_records(CAL, None, setup), args.resolution, setup)
        bell.preload(fsi, setup.preload_steps)
        dm = dry_modes(fsi, fsi.u, _held(fsi), 4)
        nd = fsi.bv.nodal_dofs[:, tm.points["A"]]
        share = [tuple(np.round(dm.modes[nd, i] / np.abs(dm.modes[fsi.solid_dofs, i]).max(), 2)) for i in range(4)]
        print(f"  {law:12s} rest shape:   T = {np.round(dm.periods_s, 3)}  A share {share}  "
              f"(solid mass {dm.mass_kg:.4f} kg)")
    print(f"  (end-of-contraction string displacement {np.round(d_end, 2)} mm)")


def ring(args):
    from matcal.fsi.bellmodes import dry_modes, ringdown_fit
    from matcal.fsi.cases import bell
    from matcal.fsi.gait import Gait

    gait = Gait(coast_s=args.coast)
    setup = bell.BellSetup(gait=gait)
    res = dict(h_bell=0.003, h_far=0.03, steps_per_cycle=int(round(gait.cycle_s / args.dt)))
    cycles = (gait.contraction_s + gait.coast_s) / gait.cycle_s
    fsi, _ = bell.build(bell.solids_from_records(CAL, None, setup), res, setup)
    bell.preload(fsi, setup.preload_steps)
    t_dry = dry_modes(fsi, fsi.u, _held(fsi), 1).periods_s[0]

    def progress(info, fz, margin):
        print(f"  t = {info.t:.3f} s  margin ({margin[0]:.2f}, {margin[1]:.2f}) mm  jmin {info.jmin:.3f}",
              file=sys.stderr, flush=True)

    out = Path(args.out)
    r = bell.run(CAL, cycles=cycles, resolution=res, out_dir=out, force=True, setup=setup, progress=progress)
    t, m = r.t_s, r.margin_mm
    rest = r.rest_margin_mm
    after = t >= gait.contraction_s - 1e-9
    print(f"ring-down after the default 0.5 s contraction, string held {args.coast} s; h_bell 3 mm, "
          f"dt {fsi.dt * 1e3:.1f} ms; margin rest ({rest[0]:.2f}, {rest[1]:.2f}) mm")
    k = int(np.argmin(np.abs(t - gait.contraction_s)))
    print(f"  end of contraction t = {t[k]:.3f} s: margin dr = {m[k, 0] - rest[0]:+.2f} mm, "
          f"dz = {m[k, 1] - rest[1]:+.2f} mm")
    for comp, name in ((0, "r"), (1, "z")):
        fit = ringdown_fit(t[after], m[after, comp])
        lo_t, hi_t = fit.natural_period_ci95
        lo_z, hi_z = fit.zeta_ci95
        print(f"  margin {name}: damped period {fit.period_s:.3f} s, natural {fit.natural_period_s:.3f} s "
              f"[{lo_t:.3f}, {hi_t:.3f}], zeta {fit.zeta:.3f} [{lo_z:.3f}, {hi_z:.3f}], end value {fit.x_inf:.2f} mm (from rest {fit.x_inf - rest[comp]:+.2f}), "
              f"rms misfit {fit.rms_residual:.2f} mm")
        if comp == 0:
            ratio = (fit.natural_period_s / t_dry) ** 2 - 1
            print(f"  dry slowest period {t_dry:.3f} s -> added-mass ratio (T_wet/T_dry)^2 - 1 = {ratio:.1f}")
    i = int(np.argmin(m[:, 0]))
    print(f"  largest closing {m[i, 0] - rest[0]:+.2f} mm at t = {t[i]:.2f} s "
          f"({t[i] - gait.contraction_s:.2f} s after the string stops)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("dry")
    d.add_argument("--resolution", default="rough")
    d.set_defaults(func=dry)
    r = sub.add_parser("ring")
    r.add_argument("--coast", type=float, default=6.0)
    r.add_argument("--dt", type=float, default=0.025)
    r.add_argument("--out", default="out/bell-ring")
    r.set_defaults(func=ring)
    args = ap.parse_args(argv)
    args.func(args)


if __name__ == "__main__":
    main()
