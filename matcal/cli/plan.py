"""``matcal plan SPEC.toml --E-guess PA [--json OUT]``: which overhang / free length to film."""
from __future__ import annotations

import json
import sys

__all__ = ["register", "run"]


def _positive(text: str) -> float:
    import argparse
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return v


def register(sub) -> None:
    p = sub.add_parser("plan", help="which overhang / free length makes E and damping best determined",
                       description="For a material guess, the expected uncertainty of E from a sag "
                                   "test at several overhangs and of the period / damping ratio from "
                                   "a decay test at several free lengths (Fisher information of the "
                                   "fits matcal runs). Prints a table; --json writes it.")
    p.add_argument("specimen", metavar="SPEC.toml", help="specimen file (strip and material)")
    p.add_argument("--E-guess", dest="E_guess", metavar="PA", type=_positive, required=True,
                   help="Young's modulus guess, Pa")
    p.add_argument("--json", metavar="OUT", default=None, help="write the plan as JSON")
    p.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    p.add_argument("--noise-mm", type=_positive, default=0.05,
                   help="centerline / tip noise per point, mm (default 0.05)")
    p.add_argument("--points-per-mm", type=_positive, default=2.0,
                   help="centerline points per mm of arc length (default 2)")
    p.add_argument("--zeta-guess", type=_positive, default=0.0138,
                   help="damping-ratio guess for the decay plan (default 0.0138)")
    p.add_argument("--fps", type=_positive, default=60.0, help="decay video frame rate")
    p.add_argument("--duration", type=_positive, default=8.0, help="decay record length, s")
    p.add_argument("--release-mm", type=_positive, default=10.0, help="decay release amplitude, mm")
    p.add_argument("--no-decay", action="store_true", help="sag plan only (no modal solves)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..atomic import atomic_write_text, check_writable
    from ..fit.plan import plan_tests
    from ..specimen import load_specimen

    spec = load_specimen(args.specimen)
    if args.json:
        check_writable(args.json, args.force)
    sys.stderr.write("matcal plan: sag sweep" + ("" if args.no_decay else " + modal sweep") + "...\n")
    plan = plan_tests(spec, args.E_guess, sigma_mm=args.noise_mm,
                      points_per_mm=args.points_per_mm, fps=args.fps, duration_s=args.duration,
                      release_mm=args.release_mm, zeta_guess=args.zeta_guess,
                      decay=not args.no_decay)
    print(plan.table())
    if args.json:
        atomic_write_text(args.json, json.dumps(plan.to_dict(), indent=2) + "\n", args.force)
    return 0
