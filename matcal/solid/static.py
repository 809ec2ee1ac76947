"""Static gravity equilibrium of a strip: Newton with adaptive load stepping, dx/dE.

Example
-------
>>> from matcal.solid import StripModel, solve_static          # doctest: +SKIP
>>> model = StripModel.from_specimen(spec)                     # doctest: +SKIP
>>> st = solve_static(model, 1.0e6)                            # doctest: +SKIP
>>> st.tip_mm, st.dtip_dE                                      # doctest: +SKIP

The internal force is linear in E (``f(x; E) = E f(x; 1)``), so at an
equilibrium ``E f(x; 1) = F`` the sensitivity follows from one back-solve
with the converged tangent: ``dx/dE = -K^-1 f(x; 1) = -K^-1 F / E``.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..errors import ConvergenceError, InputError
from .elastica import elastica_guess, solve_elastica, straight_coordinates
from .forms import InvertedElementError
from .model import State, StripModel

__all__ = ["StaticResult", "solve_static", "newton"]

log = logging.getLogger(__name__)

_RTOL = 1e-7        # residual tolerance relative to the load
_MAX_IT = 20        # Newton iterations per load step
_MIN_STEP = 1e-4    # smallest load-fraction increment before giving up
_MAX_STEPS = 200    # load steps (accepted + rejected) before giving up


@dataclass(frozen=True)
class StaticResult:
    """Gravity (+ tip load) equilibrium of a strip.

    Attributes
    ----------
    centerline_mm : (n, 2) ndarray, mm
        Deformed mid-line, lab frame (docs/internals.md), at ``s_mm``.
    s_mm : (n,) ndarray, mm
        Undeformed arc length from the clamp edge.
    tip_mm : (2,) ndarray, mm
        Tip mid-line point, lab frame.
    dcenterline_dE : (n, 2) ndarray, mm/Pa
    dtip_dE : (2,) ndarray, mm/Pa
    load_fraction : float
        1.0 (a result is only returned when the full load converged).
    n_newton : int
        Newton iterations used in total (all load steps).
    n_steps : int
        Load steps taken.
    E : float
        Young's modulus, Pa.
    state : State
        Converged unknowns (warm start for a nearby E, prestress for modal analysis).
    dx_dE : (n_dofs,) ndarray
        Sensitivity of the full unknown vector, m/Pa (pressure rows per unit E per Pa);
        a warm start from this result extrapolates with it.
    """

    centerline_mm: np.ndarray
    s_mm: np.ndarray
    tip_mm: np.ndarray
    dcenterline_dE: np.ndarray
    dtip_dE: np.ndarray
    load_fraction: float
    n_newton: int
    n_steps: int
    E: float
    state: State
    dx_dE: np.ndarray


def newton(model: StripModel, state: State, E: float, load: np.ndarray,
           max_it: int = _MAX_IT, rtol: float = _RTOL):
    """Newton iterations for ``internal(x; E) = load`` from ``state``.

    Returns
    -------
    (State, lu, n_it) on convergence, where ``lu`` factors the tangent at the
    converged state (free dofs); ``None`` on divergence (non-finite values,
    inverted elements, growing residual or ``max_it`` reached).
    """
    f = model.free_dofs
    scale_u = max(np.linalg.norm(load[:model.n_u]), 1e-300)
    scale_p = E * model.strip.length_m * model.strip.thickness_m / max(model.n_p, 1)
    x = state.x
    r0, tiny_step = None, False
    for it in range(max_it + 1):
        st = model.state_from_x(x)
        try:
            fl = model.fields(st)
        except InvertedElementError:
            return None
        r = (model.internal_force(st, E, fl) - load)[f]
        nu_free = np.searchsorted(f, model.n_u)
        err = max(np.linalg.norm(r[:nu_free]) / scale_u,
                  np.linalg.norm(r[nu_free:]) / scale_p if model.n_p else 0.0)
        if not np.isfinite(err) or (r0 is not None and err > 1e6 * max(r0, 1.0)):
            return None
        r0 = err if r0 is None else r0
        lu = model.factor_free(model.tangent_total(st, E, fl))
        log.debug("newton it=%d err=%.3e", it, err)
        if err < rtol or tiny_step:
            return st, lu, it
        if it == max_it:
            return None
        dx = lu.solve(r)
        # round-off floor of stiff strips: an update below 1e-12 of the length ends the loop
        tiny_step = np.abs(dx[:nu_free]).max() < 1e-12 * model.strip.length_m and err < 1e-3
        x = x.copy()
        x[f] -= dx
    return None


def solve_static(model: StripModel, E: float, gravity: float = 9.81,
                 gravity_angle_rad: float = 0.0, tip_load_N=None, effects=None,
                 warm: "StaticResult | State | None" = None, s_mm=None) -> StaticResult:
    """Equilibrium under self-weight (and an optional tip load) with dx/dE.

    Parameters
    ----------
    model : StripModel
    E : float
        Young's modulus, Pa (> 0).
    gravity : float
        m/s^2, gravity ``g (sin a, -cos a)`` in the lab frame.
    gravity_angle_rad : float
        Tilt ``a`` of gravity from the lab -y axis (effect ``gravity_tilt``).
    tip_load_N : (2,) array_like or None
        Dead force on the tip face, lab frame, N (total over the width).
    effects : mapping or None
        ``{"gravity_tilt": rad}`` is added to ``gravity_angle_rad``; other
        effects are handled by the caller's model (e.g. ``initial_curvature``
        via ``StripModel.from_specimen(kappa0_per_m=...)``).
    warm : StaticResult or State or None
        Previous equilibrium (nearby E or load): Newton starts there at full load.
    s_mm : (m,) array_like or None
        Arc lengths (mm) at which to report the centerline and its E-derivative;
        default the mid-line nodes (``model.s_mm``).

    Returns
    -------
    StaticResult

    Raises
    ------
    InputError
        Non-positive E, negative gravity, unknown effect.
    ConvergenceError
        The load stepping stalled; the message gives the last converged load fraction.
    """
    E = _check_E(E)
    if not (np.isfinite(gravity) and gravity >= 0):
        raise InputError(f"gravity must be >= 0 m/s^2, got {gravity}")
    angle = gravity_angle_rad + _effect_tilt(effects)
    load = model.load_vector(gravity, angle, tip_load_N)
    if s_mm is not None:
        model.midline_weights(s_mm)          # validate before solving
    if not np.any(load):
        st = model.zero_state()
        return _result(model, st, E, model.factor_free(model.tangent_total(st, E)), load, 0, 0,
                       s_mm)
    start = _warm_guess(model, warm, E)
    if start is None:
        start = _elastica_start(model, E, gravity, angle, tip_load_N)
    if start is not None:
        out = newton(model, start, E, load)
        if out is not None:
            return _result(model, out[0], E, out[1], load, out[2], 1, s_mm)
        log.info("Newton from the warm/elastica start did not converge; load stepping")
    st, lu, n_it, n_steps = _load_stepping(model, E, load)
    return _result(model, st, E, lu, load, n_it, n_steps, s_mm)


def _load_stepping(model, E, load):
    """Adaptive load stepping on the load fraction: cut on failure, grow when easy."""
    st, lf, step, n_it, n_steps, lu = model.zero_state(), 0.0, 1.0, 0, 0, None
    for attempt in range(_MAX_STEPS + 1):
        if lf >= 1.0:
            break
        target = min(1.0, lf + step)
        out = newton(model, st, E, target * load)
        if out is None:
            step *= 0.5
            log.debug("load step to %.4f failed; step -> %.2e", target, step)
            if step < _MIN_STEP or attempt == _MAX_STEPS:
                raise ConvergenceError(
                    f"static solve did not converge (E={E:.4g} Pa); last converged load "
                    f"fraction {lf:.4f}")
            continue
        st, lu, k = out
        lf, n_it, n_steps = target, n_it + k, n_steps + 1
        if k <= 4:
            step *= 2.0
    if lf < 1.0:
        raise ConvergenceError(
            f"static solve did not converge in {_MAX_STEPS} load steps (E={E:.4g} Pa); "
            f"last converged load fraction {lf:.4f}")
    return st, lu, n_it, n_steps


def _warm_guess(model, warm, E):
    """State to start from: a State as given, or a StaticResult extrapolated in E."""
    if warm is None:
        return None
    if isinstance(warm, State):
        return warm
    if not isinstance(warm, StaticResult):
        raise InputError(f"warm must be a StaticResult or State, got {type(warm).__name__}")
    if warm.state.u.shape != (model.n_u,) or warm.state.p.shape != (model.n_p,):
        raise InputError("warm start belongs to a different model (dof counts differ)")
    dE = E - warm.E
    if abs(dE) > 0.5 * warm.E:
        return warm.state
    return model.state_from_x(warm.state.x + dE * warm.dx_dE)


def _elastica_start(model, E, gravity, angle, tip_load_N):
    """Predictor: the inextensible elastica mapped onto the mesh (planar models only)."""
    if model.axisymmetric:
        return None
    strip = model.strip
    b_lab = gravity * np.array([np.sin(angle), -np.cos(angle)])
    q = model.R_lab.T @ b_lab * model.density_kg_m3 * strip.thickness_m
    P = np.zeros(2) if tip_load_N is None else model.R_lab.T @ np.asarray(tip_load_N, float) / model.width_m
    mu, lam = model.law.mu, model.law.lam
    EI = E * 4.0 * mu * (mu + lam) / (lam + 2.0 * mu) * strip.thickness_m ** 3 / 12.0
    sol = solve_elastica(strip.length_m, EI, q, P, strip.kappa0)
    if sol is None:
        return None
    locs = model.ub.doflocs - np.array([[strip.x0], [0.0]])
    X, Y = straight_coordinates(locs, strip.kappa0)
    pos = elastica_guess(np.clip(X, 0.0, strip.length_m), Y, sol)
    u = pos[model.dof_component, np.arange(model.n_u)] - locs[model.dof_component, np.arange(model.n_u)]
    u[model.clamped_dofs] = 0.0
    u[X < 0.0] = 0.0          # behind the mid-line clamp point (curved clamp face)
    return State(u, np.zeros(model.n_p))


def _result(model, st, E, lu, load, n_it, n_steps, s_mm=None) -> StaticResult:
    dx = -model.solve_free(lu, load / E)
    cl = model.centerline_mm(st, s_mm)
    dcl = model.midline_displacement_mm(dx, s_mm)
    tip = model.centerline_mm(st)[-1]
    dtip = model.midline_displacement_mm(dx)[-1]
    s_out = model.s_mm if s_mm is None else np.asarray(s_mm, float).reshape(-1)
    return StaticResult(cl, s_out, tip, dcl, dtip, 1.0, int(n_it), int(n_steps), float(E), st, dx)


def _check_E(E) -> float:
    try:
        E = float(E)
    except (TypeError, ValueError):
        raise InputError(f"E must be a number (Pa), got {E!r}") from None
    if not (np.isfinite(E) and E > 0):
        raise InputError(f"E must be > 0 Pa, got {E}")
    return E


def _effect_tilt(effects) -> float:
    if not effects:
        return 0.0
    tilt = 0.0
    for name, value in dict(effects).items():
        if name == "gravity_tilt":
            tilt += float(value)
        else:
            raise InputError(f"effect {name!r} is not applied by solve_static "
                             "(supported: gravity_tilt)")
    return tilt
