"""``matcal fsi fin|bell --calibration CAL.json [--cycles N] [--resolution R] --out DIR``: FSI cases."""
from __future__ import annotations

import sys

__all__ = ["register", "run_fin", "run_bell"]


def _cycles(text: str) -> int:
    import argparse
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {n}")
    return n


def register(sub) -> None:
    p = sub.add_parser("fsi", help="fluid-structure simulations driven by a calibration record",
                       description="Monolithic ALE fluid-structure cases that read the material "
                                   "(E, Poisson ratio, density, damping) from a calibration record.")
    cases = p.add_subparsers(dest="case", metavar="CASE")
    f = cases.add_parser("fin", help="2D flapping fin in water (servo-driven rigid connector)",
                         description="Mold Star 30-like fin (105 x 2 mm) rotated +-10 deg with a "
                                     "1.25 s period about the servo axis, in water. Writes tip.csv, "
                                     "forces.csv, tip.png, vorticity frames + MP4 and a VTK series "
                                     "(fin.pvd) while it runs.")
    f.add_argument("--calibration", metavar="CAL.json", required=True, help="calibration record")
    f.add_argument("--cycles", type=_cycles, default=1, help="servo periods to simulate (default 1)")
    f.add_argument("--resolution", choices=["coarse", "medium", "fine"], default="coarse",
                   help="mesh and time-step preset (default coarse)")
    f.add_argument("--out", metavar="DIR", required=True, help="output directory")
    f.add_argument("--force", action="store_true", help="overwrite existing outputs in DIR")
    f.set_defaults(func=run_fin)
    b = cases.add_parser("bell", help="axisymmetric jellyfish-like bell in water (string-driven gait)",
                         description="Soft bell (D = 0.21 m; Mold Star 30 centre, Ecoflex 30 margin) in "
                                     "r-z axisymmetry, tethered at the apex, its underside pulled by a "
                                     "string through the four-phase gait (contraction, coasting, "
                                     "relaxation, post-relaxation). Writes forces.csv (t_s, fz_N, ...), "
                                     "margin.csv, shape.csv, margin.png, vorticity frames + MP4 and a "
                                     "VTK series (bell.pvd) while it runs.")
    b.add_argument("--calibration", metavar="CAL.json", required=True,
                   help="calibration record of the centre material (Mold Star 30)")
    b.add_argument("--margin-calibration", metavar="CAL.json", default=None,
                   help="record of the margin material (default: the bundled Ecoflex 30 record, "
                        "its damping record if present, else its modulus record)")
    b.add_argument("--cycles", type=_cycles, default=1, help="gait cycles to simulate (default 1)")
    b.add_argument("--resolution", choices=["coarse", "medium", "fine"], default="coarse",
                   help="mesh and time-step preset (default coarse)")
    b.add_argument("--out", metavar="DIR", required=True, help="output directory")
    b.add_argument("--force", action="store_true", help="overwrite existing outputs in DIR")
    b.set_defaults(func=run_bell)
    p.set_defaults(func=lambda args: (p.print_help(sys.stderr), 2)[1])


def run_fin(args) -> int:
    from ..pipeline import check_fin, run_fin as run

    check_fin(args.calibration)  # a bad record fails here, before any output

    def progress(info, tip):
        sys.stderr.write(f"matcal fsi fin: t = {info.t:.4f} s, {info.iterations} iterations, "
                         f"{info.wall_s:.1f} s, tip = ({tip[0]:.2f}, {tip[1]:.2f}) mm\n")
        sys.stderr.flush()

    sys.stderr.write(f"matcal fsi fin: {args.resolution} resolution, {args.cycles} cycle(s) -> {args.out}\n")
    res = run(args.calibration, cycles=args.cycles, resolution=args.resolution, out_dir=args.out,
              force=args.force, progress=progress)
    sys.stderr.write(f"matcal fsi fin: done, {res.n_steps} steps, {res.n_dofs} dofs, "
                     f"{float(res.wall_s.sum()):.0f} s; outputs in {res.out_dir}\n")
    return 0


def run_bell(args) -> int:
    from ..fsi.cases.bell import default_margin_calibration
    from ..pipeline import check_bell, run_bell as run

    margin = args.margin_calibration or default_margin_calibration()
    check_bell(args.calibration, margin)  # a bad record fails here, before any output

    def progress(info, fz, margin_mm):
        sys.stderr.write(f"matcal fsi bell: t = {info.t:.4f} s, {info.iterations} iterations, "
                         f"{info.wall_s:.1f} s, jmin = {info.jmin:.3f}, fz = {fz:.4f} N, "
                         f"margin = ({margin_mm[0]:.2f}, {margin_mm[1]:.2f}) mm\n")
        sys.stderr.flush()

    sys.stderr.write(f"matcal fsi bell: {args.resolution} resolution, {args.cycles} cycle(s), margin "
                     f"material from {margin} -> {args.out}\n")
    res = run(args.calibration, cycles=args.cycles, resolution=args.resolution, out_dir=args.out,
              force=args.force, progress=progress, margin_record=margin)
    sys.stderr.write(f"matcal fsi bell: done, {res.n_steps} steps, {res.n_dofs} dofs, "
                     f"{float(res.wall_s.sum()):.0f} s; outputs in {res.out_dir}\n")
    return 0
