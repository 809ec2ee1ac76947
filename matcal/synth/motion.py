"""Decay motion of a hanging strip by modal superposition, with injectable damping effects.

``centerline(t) = static + sum_i q_i(t) phi_i`` where each mode shape
``phi_i`` is scaled so its tip *lateral* (x) displacement is 1 mm, so ``q_i`` is
that mode's tip swing in mm. Each modal coordinate obeys its own ODE::

    q'' + 2 zeta_i omega_i q' + omega_i^2 q = - c_d |q'| q' - mu sign(q')

(``air_drag`` = c_d in 1/mm, ``coulomb_friction`` = mu in mm/s^2), integrated
with ``solve_ivp`` (DOP853, rtol 1e-11) piecewise between the zeros of q' so
the friction force is constant on each piece; when a mode stops with
``omega^2 |q| <= mu`` it sticks. Release: ``q_1(0) = release_mm``,
``q_2(0) = second_mode * release_mm``, all ``q'(0) = 0``.

Validity. This is the small-amplitude motion about the gravity equilibrium:
the modes are those of the linearised (prestressed) problem, the modes do not
exchange energy, and the drag/friction terms act per mode (a lumped,
tip-referenced model of forces that really act along the strip). Superposed
displacements stretch the mid-line to second order, by about (q/L)^2; with
``inextensible=True`` (default) every segment is rescaled to its static length
along the superposed tangent, which restores the arc length and gives the tip
its second-order rise. Use it for swings up to ~15 % of the free length; for
larger swings or amplitude-dependent frequencies use the full nonlinear
transient (:func:`matcal.solid.simulate_decay`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ConvergenceError, InputError
from .effects import effects_of_kind, parse_effects

__all__ = ["DecayMotion", "modal_response", "decay_motion", "decay_from_solid",
           "rayleigh_zeta", "normalise_shapes"]


@dataclass(frozen=True)
class DecayMotion:
    """A decay history and how it was made.

    Attributes
    ----------
    t_s : (nt,) ndarray, s
    q_mm : (nt, k) ndarray, mm -- modal coordinates (tip swing of each mode)
    qdot_mm_s : (nt, k) ndarray, mm/s
    centerlines_mm : (nt, n, 2) ndarray, lab frame mm
    tip_mm : (nt, 2) ndarray, lab frame mm
    omega : (k,) ndarray, rad/s
    zeta : (k,) ndarray
    effects : dict name -> value (the motion effects used)
    info : dict -- JSON-able description for a truth file
    """

    t_s: np.ndarray
    q_mm: np.ndarray
    qdot_mm_s: np.ndarray
    centerlines_mm: np.ndarray
    tip_mm: np.ndarray
    omega: np.ndarray
    zeta: np.ndarray
    effects: dict
    info: dict = field(repr=False, default_factory=dict)


def _rhs(omega, zeta, c_d, mu, sgn):
    def f(t, y):
        q, v = y
        return [v, -2 * zeta * omega * v - omega * omega * q - c_d * abs(v) * v - mu * sgn]
    return f


def modal_response(t_s, omega: float, zeta: float, q0: float, v0: float = 0.0,
                   air_drag: float = 0.0, coulomb_friction: float = 0.0,
                   rtol: float = 1e-11) -> tuple[np.ndarray, np.ndarray]:
    """Integrate one modal ODE and sample it at ``t_s``.

    Parameters
    ----------
    t_s : (nt,) array, s, increasing, ``t_s[0]`` is the release
    omega : float, rad/s; zeta : float (>= 0)
    q0 : float, mm; v0 : float, mm/s
    air_drag : float, 1/mm; coulomb_friction : float, mm/s^2

    Returns
    -------
    q, qdot : (nt,) ndarrays, mm and mm/s
    """
    from scipy.integrate import solve_ivp

    t = np.asarray(t_s, float)
    if not (omega > 0 and zeta >= 0 and air_drag >= 0 and coulomb_friction >= 0):
        raise InputError("modal ODE needs omega > 0 and zeta, air_drag, friction >= 0")
    q, v = np.zeros_like(t), np.zeros_like(t)
    t0, y = t[0], np.array([q0, v0], float)
    atol = 1e-13 * max(abs(q0), abs(v0) / omega, 1e-9)
    while t0 < t[-1]:
        if y[1] == 0.0:
            if coulomb_friction > 0 and omega ** 2 * abs(y[0]) <= coulomb_friction:
                sel = t >= t0                       # sticks for good
                q[sel], v[sel] = y[0], 0.0
                break
            sgn = -np.sign(y[0]) if y[0] != 0 else 0.0
        else:
            sgn = np.sign(y[1])
        ev = lambda tt, yy: yy[1]                  # noqa: E731 -- velocity zero
        ev.terminal, ev.direction = True, -sgn if sgn else 0
        sel = t >= t0
        sol = solve_ivp(_rhs(omega, zeta, air_drag, coulomb_friction, sgn), (t0, t[-1]), y,
                        method="DOP853", rtol=rtol, atol=atol, dense_output=True,
                        events=ev if coulomb_friction > 0 else None)
        if not sol.success:
            raise ConvergenceError(f"modal ODE integration failed: {sol.message}")
        t_end = sol.t[-1]
        seg = sel & (t <= t_end)
        if seg.any():
            yy = sol.sol(t[seg])
            q[seg], v[seg] = yy[0], yy[1]
        if t_end >= t[-1] or sol.status != 1:
            break
        # step over the velocity zero so the next piece starts with its own sign
        t0, y = t_end, np.array([sol.y_events[0][-1][0], 0.0])
        if t0 <= sol.t[0]:
            raise ConvergenceError("modal ODE made no progress at a velocity zero")
    return q, v


def rayleigh_zeta(omega, material_share, alpha: float, beta: float) -> np.ndarray:
    """Modal damping ratios of ``C = alpha M + beta K_mat`` (docs/internals.md convention)."""
    om = np.asarray(omega, float)
    return alpha / (2 * om) + beta * np.asarray(material_share, float) * om / 2


def normalise_shapes(shapes_mm) -> np.ndarray:
    """Scale each mode so its tip lateral (x) displacement is +1 mm, (k, n, 2)."""
    sh = np.asarray(shapes_mm, float)
    tip = sh[:, -1, 0]
    if np.any(np.abs(tip) < 1e-6 * np.abs(sh).max(axis=(1, 2))):
        raise InputError("a mode shape has no lateral tip motion; cannot scale it to the tip")
    return sh / tip[:, None, None]


def _inextensible(static, c):
    """Rescale each segment of ``c`` (nt, n, 2) to the static segment length."""
    ds0 = np.hypot(*np.diff(static, axis=0).T)
    d = np.diff(c, axis=1)
    d *= (ds0 / np.maximum(np.hypot(d[..., 0], d[..., 1]), 1e-300))[..., None]
    return np.concatenate([c[:, :1], c[:, :1] + np.cumsum(d, axis=1)], axis=1)


def decay_motion(static_mm, shapes_mm, omega, zeta, release_mm: float, duration_s: float,
                 dt_s: float | None = None, effects=None, inextensible: bool = True,
                 rtol: float = 1e-11) -> DecayMotion:
    """Decay history from a static hanging shape and its modes.

    Parameters
    ----------
    static_mm : (n, 2) ndarray, lab frame mm (hanging, starts at (0, 0))
    shapes_mm : (k, n, 2) ndarray, mm (any scale; rescaled to unit tip swing)
    omega : (k,) array, rad/s
    zeta : float or (k,) array
    release_mm : float
        Tip lateral displacement of mode 1 at release, mm.
    duration_s : float
    dt_s : float, optional
        Sample step; default 1/2000 s (fine enough for blur sub-frames at 60 fps).
    effects : NAME=VALUE list or dict
        Motion effects ``air_drag``, ``coulomb_friction``, ``second_mode``
        (others are ignored here: they live in the image).
    inextensible : bool
        Restore the static segment lengths (see module doc).

    Returns
    -------
    DecayMotion
    """
    static = np.asarray(static_mm, float)
    sh = normalise_shapes(shapes_mm)
    om = np.atleast_1d(np.asarray(omega, float))
    k = len(om)
    if sh.shape != (k,) + static.shape:
        raise InputError(f"shapes_mm {sh.shape} do not match {k} modes on a {static.shape} line")
    z = np.broadcast_to(np.asarray(zeta, float), (k,)).copy()
    if np.any(z < 0) or np.any(z >= 1):
        raise InputError("zeta must be in [0, 1)")
    if not duration_s > 0:
        raise InputError(f"duration must be > 0 s, got {duration_s}")
    eff = effects_of_kind(parse_effects(effects), "motion")
    eff.pop("creep", None)
    ratio = eff.get("second_mode", 0.0)
    if ratio and k < 2:
        raise InputError("second_mode needs at least two modes")
    dt = dt_s or 1.0 / 2000.0
    t = np.arange(int(np.floor(duration_s / dt + 1e-9)) + 1) * dt
    q0 = np.zeros(k)
    q0[0] = release_mm
    if k > 1:
        q0[1] = ratio * release_mm
    cols = [modal_response(t, om[i], z[i], q0[i], 0.0, eff.get("air_drag", 0.0),
                           eff.get("coulomb_friction", 0.0), rtol) for i in range(k)]
    q = np.column_stack([c[0] for c in cols])
    qd = np.column_stack([c[1] for c in cols])
    lines = static[None] + np.einsum("tk,knd->tnd", q, sh)
    if inextensible:
        lines = _inextensible(static, lines)
    info = {"model": "modal superposition about the gravity equilibrium",
            "frequencies_hz": (om / (2 * np.pi)).tolist(), "zeta": z.tolist(),
            "release_mm": float(release_mm), "inextensible": bool(inextensible),
            "q0_mm": q0.tolist(), "dt_s": dt}
    return DecayMotion(t, q, qd, lines, lines[:, -1].copy(), om, z, eff, info)


def decay_from_solid(spec, E: float, release_mm: float, duration_s: float, zeta=None,
                     rayleigh: tuple | None = None, n_modes: int = 2, effects=None,
                     dt_s: float | None = None, material: str = "neo-hookean",
                     kappa0_per_m: float = 0.0) -> DecayMotion:
    """Decay of a specimen from matcal.solid: static hanging shape + prestressed modes.

    Give either ``zeta`` (scalar or per mode) or ``rayleigh=(alpha, beta)``
    (modal zeta from the material share, docs/internals.md convention).
    ``kappa0_per_m`` is a stress-free initial curvature (effect ``initial_curvature``).
    """
    from ..solid import StripModel, modal_analysis, solve_static

    if spec.setup.test != "decay":
        raise InputError(f"a decay motion needs a decay specimen, got {spec.setup.test!r}")
    if (zeta is None) == (rayleigh is None):
        raise InputError("give exactly one of zeta or rayleigh=(alpha, beta)")
    model = StripModel.from_specimen(spec, material=material, kappa0_per_m=kappa0_per_m)
    st = solve_static(model, E)
    modal = modal_analysis(model, E, n_modes=n_modes, static=st)
    z = zeta if rayleigh is None else rayleigh_zeta(modal.omega, modal.material_share, *rayleigh)
    mot = decay_motion(st.centerline_mm, modal.shapes_mm, modal.omega, z, release_mm,
                       duration_s, dt_s=dt_s, effects=effects)
    info = dict(mot.info, E_Pa=float(E), material_share=np.asarray(modal.material_share).tolist(),
                solid_material=material, damping=("rayleigh" if rayleigh else "modal zeta"))
    if rayleigh:
        info["rayleigh"] = {"alpha": float(rayleigh[0]), "beta": float(rayleigh[1])}
    return DecayMotion(mot.t_s, mot.q_mm, mot.qdot_mm_s, mot.centerlines_mm, mot.tip_mm,
                       mot.omega, mot.zeta, mot.effects, info)
