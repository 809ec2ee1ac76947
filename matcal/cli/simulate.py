"""``matcal simulate static|modal|decay``: run the strip model of a specimen.

* ``static``: gravity equilibrium -> tip position and centerline (lab frame, mm).
* ``modal``: frequencies about the gravity equilibrium (material + geometric
  stiffness) and each mode's material share; the bending-only baseline too.
* ``decay``: static tip pull to ``--release-mm``, release, free decay with a
  damping model -> CSV ``t_s,x_mm,y_mm`` of the tip.

Outputs are written atomically and never overwrite an existing file without
``--force``; bad input or a solve that does not converge is one error line.
"""
from __future__ import annotations

import json
import logging

import numpy as np

from ..atomic import atomic_write_text, check_writable
from ..errors import InputError

__all__ = ["register", "damping_from_args"]

log = logging.getLogger(__name__)


def register(sub) -> None:
    p = sub.add_parser("simulate", help="run the strip model: static, modal or decay",
                       description=__doc__.splitlines()[0])
    kinds = p.add_subparsers(dest="kind", metavar="KIND", parser_class=type(p))
    kinds.required = True
    st = kinds.add_parser("static", help="gravity equilibrium: tip and centerline")
    _common(st)
    st.add_argument("--json", metavar="OUT", help="write the result as JSON")
    st.set_defaults(func=run_static)
    mo = kinds.add_parser("modal", help="frequencies about the gravity equilibrium")
    _common(mo)
    mo.add_argument("--modes", type=int, default=3, metavar="N", help="number of modes (3)")
    mo.add_argument("--json", metavar="OUT", help="write the result as JSON")
    mo.set_defaults(func=run_modal)
    de = kinds.add_parser("decay", help="tip pull, release, free decay -> tip trace CSV")
    _common(de)
    de.add_argument("--damping", choices=("none", "rayleigh", "kelvin-voigt", "maxwell"),
                    default=None, help="damping model (default: from the parameters given)")
    de.add_argument("--alpha", type=float, default=None, help="Rayleigh alpha, 1/s")
    de.add_argument("--beta", type=float, default=None,
                    help="Rayleigh beta, s (multiplies the material tangent)")
    de.add_argument("--tau", type=float, default=None, help="Kelvin-Voigt tau, s")
    de.add_argument("--maxwell", nargs="+", default=None, metavar="G:TAU",
                    help="Maxwell branches: modulus ratio g (to E) and relaxation time tau, s")
    de.add_argument("--release-mm", type=float, default=10.0,
                    help="lateral tip displacement at release, mm (10)")
    de.add_argument("--duration", type=float, default=1.0, metavar="S", help="s (1.0)")
    de.add_argument("--dt", type=float, default=None, metavar="S",
                    help="time step, s (default: first period / 60)")
    de.add_argument("--rho-inf", type=float, default=0.9,
                    help="generalized-alpha high-frequency spectral radius (0.9; 1 = none)")
    de.add_argument("--csv", required=True, metavar="OUT", help="tip trace t_s,x_mm,y_mm")
    de.set_defaults(func=run_decay)


def _common(p) -> None:
    p.add_argument("specimen", help="specimen TOML")
    p.add_argument("--E", type=float, required=True, metavar="PA", help="Young's modulus, Pa")
    p.add_argument("--material", choices=("neo-hookean", "svk"), default="neo-hookean",
                   help="hyperelastic law (neo-hookean)")
    p.add_argument("--gravity", type=float, default=9.81, help="m/s^2 (9.81)")
    p.add_argument("--element-size-mm", type=float, default=None,
                   help="element length along the strip, mm (default 2 x thickness)")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")


def _model(args):
    from ..solid import StripModel
    from ..specimen import load_specimen

    if not (np.isfinite(args.E) and args.E > 0):
        raise InputError(f"--E must be > 0 Pa, got {args.E}")
    if not (np.isfinite(args.gravity) and args.gravity >= 0):
        raise InputError(f"--gravity must be >= 0 m/s^2, got {args.gravity}")
    es = args.element_size_mm
    if es is not None and not (np.isfinite(es) and es > 0):
        raise InputError(f"--element-size-mm must be > 0, got {es}")
    spec = load_specimen(args.specimen)
    return spec, StripModel.from_specimen(spec, material=args.material, element_size_mm=es)


def _emit(args, payload: dict, lines: list[str]) -> int:
    if args.json:
        atomic_write_text(args.json, json.dumps(payload, indent=1) + "\n", force=args.force)
        print(f"wrote {args.json}")
    else:
        print("\n".join(lines))
    return 0


def run_static(args) -> int:
    from ..solid import solve_static

    if args.json:
        check_writable(args.json, args.force)
    spec, model = _model(args)
    st = solve_static(model, args.E, gravity=args.gravity)
    payload = {"tip_mm": st.tip_mm.tolist(), "centerline_mm": st.centerline_mm.tolist(),
               "s_mm": st.s_mm.tolist(), "dtip_dE_mm_per_Pa": st.dtip_dE.tolist(),
               "E_Pa": args.E, "material": args.material, "plane": model.plane,
               "test": spec.setup.test, "specimen": spec.name}
    lines = [f"{spec.name}: {spec.setup.test} test, E = {args.E:.6g} Pa, {args.material}, "
             f"plane {model.plane}",
             f"tip (lab frame): x = {st.tip_mm[0]:.3f} mm, y = {st.tip_mm[1]:.3f} mm",
             f"d tip / dE: ({st.dtip_dE[0]:.4g}, {st.dtip_dE[1]:.4g}) mm/Pa"]
    return _emit(args, payload, lines)


def run_modal(args) -> int:
    from ..solid import modal_analysis

    if args.json:
        check_writable(args.json, args.force)
    if args.modes < 1:
        raise InputError(f"--modes must be >= 1, got {args.modes}")
    spec, model = _model(args)
    pre = modal_analysis(model, args.E, n_modes=args.modes, gravity=args.gravity)
    bend = modal_analysis(model, args.E, n_modes=args.modes, prestress=False)
    payload = {"frequencies_hz": pre.frequencies_hz.tolist(),
               "material_share": pre.material_share.tolist(),
               "periods_s": pre.periods_s.tolist(), "omega_rad_s": pre.omega.tolist(),
               "bending_only_frequencies_hz": bend.frequencies_hz.tolist(),
               "E_Pa": args.E, "gravity_m_s2": args.gravity, "material": args.material,
               "plane": model.plane, "test": spec.setup.test, "specimen": spec.name}
    lines = [f"{spec.name}: modes about the gravity equilibrium (E = {args.E:.6g} Pa)",
             " mode   f (Hz)    T (s)   material share   bending-only f (Hz)"]
    for i in range(args.modes):
        lines.append(f" {i + 1:4d} {pre.frequencies_hz[i]:8.4f} {pre.periods_s[i]:8.4f}"
                     f" {pre.material_share[i]:16.4f} {bend.frequencies_hz[i]:21.4f}")
    return _emit(args, payload, lines)


def damping_from_args(args):
    """Damping model from ``--damping`` and its parameters (InputError on a mismatch)."""
    from ..solid.damping import KelvinVoigt, Rayleigh, parse_maxwell

    given = {"rayleigh": args.alpha is not None or args.beta is not None,
             "kelvin-voigt": args.tau is not None, "maxwell": args.maxwell is not None}
    kind = args.damping
    if kind is None:
        kinds = [k for k, v in given.items() if v]
        if len(kinds) > 1:
            raise InputError(f"damping parameters of several models given ({', '.join(kinds)}); "
                             "choose one with --damping")
        kind = kinds[0] if kinds else "none"
    for k, v in given.items():
        if v and k != kind:
            raise InputError(f"--damping {kind} does not take the parameters of {k}")
    if kind == "none":
        return None
    if kind == "rayleigh":
        if not given["rayleigh"]:
            raise InputError("--damping rayleigh needs --alpha and/or --beta")
        return Rayleigh(args.alpha or 0.0, args.beta or 0.0)
    if kind == "kelvin-voigt":
        if args.tau is None:
            raise InputError("--damping kelvin-voigt needs --tau")
        return KelvinVoigt(args.tau)
    if args.maxwell is None:
        raise InputError("--damping maxwell needs --maxwell G:TAU [G:TAU ...]")
    return parse_maxwell(args.maxwell)


def run_decay(args) -> int:
    from ..solid import simulate_decay
    from ..solid.transient import GeneralizedAlpha

    check_writable(args.csv, args.force)
    damping = damping_from_args(args)
    if not (np.isfinite(args.duration) and args.duration > 0):
        raise InputError(f"--duration must be > 0 s, got {args.duration}")
    if args.dt is not None and not (np.isfinite(args.dt) and 0 < args.dt <= args.duration):
        raise InputError(f"--dt must be > 0 s and <= --duration, got {args.dt}")
    if not (np.isfinite(args.release_mm) and args.release_mm != 0):
        raise InputError(f"--release-mm must be a non-zero number, got {args.release_mm}")
    spec, model = _model(args)
    if spec.setup.test != "decay":
        log.warning("%s is a %s specimen; simulating a decay anyway", spec.name, spec.setup.test)
    dec = simulate_decay(model, args.E, damping, release_mm=args.release_mm,
                         duration_s=args.duration, dt_s=args.dt, gravity=args.gravity,
                         scheme=GeneralizedAlpha(args.rho_inf))
    rows = ["t_s,x_mm,y_mm"] + [f"{t:.6f},{x:.6f},{y:.6f}"
                                for t, (x, y) in zip(dec.t_s, dec.tip_mm)]
    atomic_write_text(args.csv, "\n".join(rows) + "\n", force=args.force)
    print(f"{spec.name}: decay, E = {args.E:.6g} Pa, damping {damping!r}")
    print(f"released at x = {dec.tip_mm[0, 0]:.3f} mm (tip pull {dec.pull_N:.4g} N), "
          f"{len(dec.t_s) - 1} steps of {dec.dt_s:.4g} s, "
          f"mean {dec.newton_iterations.mean():.1f} Newton iterations")
    print(f"wrote {args.csv}")
    return 0
