"""``matcal fit-damping MEDIA... [--specimen S.toml ...] [--band LO:HI] [--model M]
[--modulus CAL.json | --E PA] [--out DIR] [--force]``.

Damping from one or more free-decay recordings: decay videos (the tip is
tracked) or trace files (CSV/Parquet, a time column and one signal column).
Each decay gives period, damping ratio and backbone; with specimens and a
modulus the modal damping is mapped to material damping (Rayleigh alpha/beta,
Kelvin-Voigt tau, Maxwell G_1/tau_1) through the prestressed modal model and
checked by a transient FE decay (:func:`matcal.pipeline.calibrate_damping`).
Writes DIR/calibration.json and DIR/report.html (+ PNGs), all or nothing.
"""
from __future__ import annotations

import logging
import sys

import numpy as np

from ..errors import InputError
from ..pipeline.damping import AMPLITUDE_EFFECTS, TRACE_SUFFIXES  # noqa: F401 (re-exported)

__all__ = ["register", "run", "parse_band"]

log = logging.getLogger(__name__)


def register(sub) -> None:
    p = sub.add_parser(
        "fit-damping", help="damping from decay videos or traces",
        description="Period, damping ratio and backbone of free decays (decay videos or "
                    "CSV/Parquet traces); with --specimen and a modulus, material damping "
                    "(Rayleigh alpha/beta, Kelvin-Voigt tau, Maxwell) through the prestressed "
                    "modal model, verified by a transient FE decay.")
    p.add_argument("media", nargs="+", metavar="MEDIA", help="decay video(s) or trace file(s)")
    p.add_argument("--specimen", action="append", default=[], metavar="S.toml",
                   help="specimen file (test = decay): once for all MEDIA or once per MEDIA")
    p.add_argument("--band", metavar="LO:HI", default=None,
                   help="isolate the mode between LO and HI Hz (default: dominant peak)")
    p.add_argument("--model", choices=("rayleigh", "kelvin-voigt", "maxwell"), default="rayleigh",
                   help="material damping model (default rayleigh)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--modulus", metavar="CAL.json", default=None,
                   help="calibration record holding E (from fit-modulus)")
    g.add_argument("--E", type=float, default=None, metavar="PA", help="Young's modulus, Pa")
    p.add_argument("--out", metavar="DIR", default=".", help="output directory (default .)")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.add_argument("--column", default=None, metavar="NAME", help="trace: signal column")
    p.add_argument("--time-column", default=None, metavar="NAME", help="trace: time column")
    p.add_argument("--no-diagnose", action="store_true",
                   help="skip the residual diagnosis (air drag, Coulomb friction, second mode)")
    p.add_argument("--verify-cycles", type=float, default=5.0, metavar="N",
                   help="periods of the transient FE check (default 5, at least 4.5; 0 skips it)")
    p.add_argument("--verify-steps", type=int, default=64, metavar="N",
                   help="time steps per period of the transient FE check (default 64: period "
                        "error ~0.1 %%; 32 halves the time, period error ~0.4 %%)")
    p.add_argument("--verify-release", choices=("mode", "tip"), default="mode",
                   help="transient check release: in the measured mode's shape (default) or "
                        "by a tip pull (also excites mode 2: a rough check only)")
    p.set_defaults(func=run)


def _say(msg: str) -> None:
    sys.stderr.write(f"matcal fit-damping: {msg}\n")
    sys.stderr.flush()


class _Bar:
    """A one-line progress bar on stderr."""

    def __init__(self, label: str):
        self.label, self.last = label, -1

    def __call__(self, done: int, total: int) -> None:
        pct = 5 * int(20 * done / max(total, 1))
        if not sys.stderr.isatty():          # logs: one line per quarter, no carriage returns
            pct = 25 * (pct // 25)
            if pct != self.last:
                self.last = pct
                sys.stderr.write(f"matcal fit-damping: {self.label} {pct:3d}%\n")
            return
        if pct != self.last:
            self.last = pct
            n = pct // 5
            sys.stderr.write(f"\rmatcal fit-damping: {self.label} [{'#' * n}{'.' * (20 - n)}] "
                             f"{pct:3d}%")
            if done >= total:
                sys.stderr.write("\n")
            sys.stderr.flush()


def parse_band(text: str | None):
    """``"LO:HI"`` -> (lo, hi) in Hz; InputError on anything else."""
    if text is None:
        return None
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise InputError(f"bad --band {text!r}: expected LO:HI in Hz, e.g. 143.9:163.9") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
        raise InputError(f"bad --band {text!r}: band edges are frequencies, need 0 < LO < HI (Hz)")
    return lo, hi


def run(args) -> int:
    from ..pipeline import calibrate_damping, claim_calibration, write_calibration
    from ..pipeline.damping import load_specimens, modulus_input

    band = parse_band(args.band)
    if args.verify_cycles > 0 and args.verify_steps < 8:
        raise InputError(f"--verify-steps must be >= 8 steps per period, got {args.verify_steps}")
    specs = load_specimens(args.specimen, len(args.media))   # checked before any decoding
    modulus_input(args.E, args.modulus)
    out = claim_calibration(args.out, force=args.force)
    res = calibrate_damping(args.media, specs, band=band, model=args.model, E=args.E,
                            modulus=args.modulus, column=args.column,
                            time_column=args.time_column, diagnose=not args.no_diagnose,
                            verify_cycles=args.verify_cycles, verify_steps=args.verify_steps,
                            verify_release=args.verify_release, command=" ".join(args.argv),
                            progress=_say, track_progress=_Bar)
    args.times = res.times                  # step durations, s (benchmarks read them)
    _say("writing the record and the report ...")
    write_calibration(res.record, out, force=args.force)
    log.info("time shares: %s", {k: round(v, 2) for k, v in res.times.items()})
    print(out / "calibration.json")
    return 0
