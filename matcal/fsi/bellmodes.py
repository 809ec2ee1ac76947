"""The bell's own time scales: dry natural modes and the wet ring-down after a stroke.

Why a bell lags its string is a question of two times: the time the string
takes to pull (the contraction) and the bell's own natural period, which in
water is set by the fins' bending stiffness against the solid's mass plus the
water's added mass. This module measures both sides of that:

* :func:`dry_modes` -- natural periods of the solid alone (no water), linearised
  about a given state: ``K phi = omega^2 M phi`` with K the solid's tangent
  stiffness (the law's, at the state's strain, net weight prestress included)
  and M its consistent mass, the apex, the string and the axis dofs held;
* :func:`ringdown_fit` -- period, damping ratio and end value of a damped
  oscillation ``x(t) = x_inf + a exp(-zeta omega_n t) cos(omega_d t + phi)``
  fitted to a time series (the margin radius after the string stops in a
  FSI run: the wet natural period).

The ratio of the two periods is the added-mass ratio,
``m_added / m_solid = (T_wet / T_dry)^2 - 1`` (for the mode that rings; the
water's damping is in zeta).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["DryModes", "dry_modes", "Ringdown", "ringdown_fit"]


@dataclass(frozen=True)
class DryModes:
    """Natural modes of the solid alone.

    Attributes
    ----------
    periods_s : (k,) ndarray, s        ascending periods 2 pi / omega, longest first
    modes : (nv, k) ndarray            mode shapes on the velocity dofs (zero off the solid and on held dofs)
    mass_kg : float                    solid mass over the full circumference (axisymmetric) or per depth
    """

    periods_s: np.ndarray
    modes: np.ndarray
    mass_kg: float


def dry_modes(fsi, u: np.ndarray, held: np.ndarray, k: int = 4) -> DryModes:
    """The ``k`` slowest natural modes of the solid regions of ``fsi`` about displacement ``u``.

    Parameters
    ----------
    fsi : MonolithicFSI
        Its solid regions (mass matrices, laws, forms) are used; its state is not changed.
    u : (nv,) ndarray, m
        Solid displacement from the reference configuration at which the tangent is taken.
    held : (m,) int ndarray
        Solid dofs held at zero (supports, prescribed string, axis).
    k : int

    Returns
    -------
    DryModes

    Raises
    ------
    InputError
        No free solid dof, or a non-positive eigenvalue (an unsupported rigid motion).
    """
    from scipy.sparse.linalg import eigsh
    from ..solid.forms import point_fields

    free = np.setdiff1d(fsi.solid_dofs, held)
    if len(free) <= k:
        raise InputError(f"dry_modes: {len(free)} free solid dofs for {k} modes")
    K, M = None, None
    for reg in fsi.regions:
        fl = point_fields(reg.law, reg.basis.interpolate(u), None, reg.X, fsi.axisymmetric, False)
        kw = {n: a for n, a in fl.items() if isinstance(a, np.ndarray) and a.ndim >= 2}
        Kr = reg.props.E * reg.forms.tangent_uu.assemble(reg.basis, **kw)
        K = Kr if K is None else K + Kr
        M = reg.mass if M is None else M + reg.mass
    K, M = K.tocsr()[free][:, free], M.tocsr()[free][:, free]
    K = 0.5 * (K + K.T)  # the tangent of a hyperelastic law is symmetric up to round-off
    w2, vec = eigsh(K.tocsc(), k=k, M=M.tocsc(), sigma=0.0, which="LM")
    order = np.argsort(w2)
    w2, vec = w2[order], vec[:, order]
    if not (w2 > 0).all():
        raise InputError(f"dry_modes: non-positive eigenvalue {w2.min():.3g} (a rigid motion is not held)")
    modes = np.zeros((fsi.nv, k))
    modes[free] = vec
    ones = np.zeros(fsi.nv)
    ones[fsi.solid_dofs[fsi.solid_dofs % 2 == 1]] = 1.0
    m_all = sum(reg.mass for reg in fsi.regions)
    mass = float(ones @ (m_all @ ones)) * (2 * np.pi if fsi.axisymmetric else 1.0)
    return DryModes(2 * np.pi / np.sqrt(w2), modes, mass)


@dataclass(frozen=True)
class Ringdown:
    """A damped oscillation fitted to a series.

    Attributes
    ----------
    period_s : float          damped period 2 pi / omega_d
    natural_period_s : float  undamped 2 pi / omega_n
    zeta : float              damping ratio
    x_inf : float             end value (units of the series)
    amplitude : float
    rms_residual : float      root-mean-square misfit (units of the series)
    natural_period_ci95 : (2,) tuple, s   95 % interval of ``natural_period_s``
    zeta_ci95 : (2,) tuple                95 % interval of ``zeta``
    """

    period_s: float
    natural_period_s: float
    zeta: float
    x_inf: float
    amplitude: float
    rms_residual: float
    natural_period_ci95: tuple = (float("nan"), float("nan"))
    zeta_ci95: tuple = (float("nan"), float("nan"))


def _model(t, x_inf, a, zw, wd, phi):
    return x_inf + a * np.exp(-zw * t) * np.cos(wd * t + phi)


def _start(t, x):
    """Start values (x_inf, a, zeta omega_n, omega_d, phi) read off the series itself."""
    dx = np.diff(x)
    ext = np.flatnonzero(np.sign(dx[1:]) != np.sign(dx[:-1])) + 1
    if len(ext) >= 2:
        T0 = 2.0 * float(np.mean(np.diff(t[ext])))
    elif len(ext) == 1:
        T0 = 2.0 * t[ext[0]]
    else:
        T0 = 4.0 * t[-1]
    x0 = float(np.mean(x[-max(2, len(x) // 4):]))
    a0 = float(x[0] - x0)
    return x0, (a0 if a0 else float(np.ptp(x))), 0.1 * 2 * np.pi / T0, 2 * np.pi / T0, 0.0


def _derived_ci95(res, fn):
    """95 % interval of ``fn(zw, wd)`` by linear propagation of the fit's (zw, wd) covariance."""
    from ..fit.result import ci95_interval

    i, j = res.names.index("decay_rate"), res.names.index("omega_d")
    zw, wd = res.params["decay_rate"].value, res.params["omega_d"].value
    h = 1e-7 * max(abs(zw), abs(wd))
    g = np.array([(fn(zw + h, wd) - fn(zw - h, wd)) / (2 * h), (fn(zw, wd + h) - fn(zw, wd - h)) / (2 * h)])
    cov = res.covariance[np.ix_([i, j], [i, j])]
    var = float(g @ cov @ g)
    se = np.sqrt(var) if np.isfinite(var) and var >= 0 else float("inf")
    return ci95_interval(float(fn(zw, wd)), float(se), res.dof)


def ringdown_fit(t: np.ndarray, x: np.ndarray) -> Ringdown:
    """Fit ``x(t) = x_inf + a exp(-zeta omega_n t) cos(omega_d t + phi)`` (least squares).

    The fit goes through :func:`matcal.fit.result.least_squares_fit` with
    named parameters (x_inf, amplitude, decay_rate = zeta omega_n >= 0,
    omega_d > 0, phase), so the period and zeta come with 95 % intervals. The
    start values come from the series itself: the end value from its last
    quarter, the period from the spacing of its extrema (or, with one extremum
    only, four times the rise time to it), so the fit starts near the answer.

    Parameters
    ----------
    t : (n,) ndarray, s      from the release (t[0] is taken as time zero)
    x : (n,) ndarray

    Raises
    ------
    InputError
        Fewer than 8 points, or a fit that does not converge to a finite oscillation.
    """
    from ..errors import ConvergenceError
    from ..fit.result import Parameter, least_squares_fit

    t = np.asarray(t, float) - float(t[0])
    x = np.asarray(x, float)
    if len(t) < 8 or not np.isfinite(x).all() or not np.isfinite(t).all():
        raise InputError("ringdown_fit needs at least 8 finite points")
    x0, a0, zw0, wd0, phi0 = _start(t, x)
    params = [Parameter("x_inf", x0), Parameter("amplitude", a0), Parameter("decay_rate", zw0, min=0.0, unit="1/s"),
              Parameter("omega_d", wd0, min=1e-6 * wd0, unit="rad/s"), Parameter("phase", phi0, unit="rad")]
    try:
        res = least_squares_fit(lambda p: _model(t, *p) - x, params, max_nfev=20000)
    except ConvergenceError as exc:
        raise InputError(f"ringdown_fit did not converge: {exc}") from None
    x_inf, a, zw, wd, phi = (res.params[n].value for n in ("x_inf", "amplitude", "decay_rate", "omega_d", "phase"))
    if not (np.isfinite([x_inf, a, zw, wd, phi]).all() and wd > 0):
        raise InputError("ringdown_fit: no finite oscillation")
    wn = float(np.hypot(wd, zw))
    return Ringdown(2 * np.pi / wd, 2 * np.pi / wn, float(zw / wn), float(x_inf), float(abs(a)), res.rms,
                    natural_period_ci95=_derived_ci95(res, lambda z, w: 2 * np.pi / np.hypot(w, z)),
                    zeta_ci95=_derived_ci95(res, lambda z, w: z / np.hypot(w, z)))
