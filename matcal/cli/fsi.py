"""``matcal fsi fin --calibration CAL.json [--cycles N] [--resolution R] --out DIR``: FSI cases."""
from __future__ import annotations

import sys

__all__ = ["register", "run_fin"]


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
    try:
        from ..fsi.cases import bell  # noqa: F401  (registered only when the bell case exists)
    except ImportError:
        bell = None
    if bell is not None and hasattr(bell, "register_cli"):
        bell.register_cli(cases)
    p.set_defaults(func=lambda args: (p.print_help(sys.stderr), 2)[1])


def run_fin(args) -> int:
    from ..fsi.cases.fin import run, solid_from_record

    solid_from_record(args.calibration)  # a bad record fails here, before any output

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
