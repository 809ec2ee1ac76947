"""Curves of a strip: normal distances to a model curve, and the rod elastica.

Two small tools the sag fit and the diagnosis share:

- :func:`project_to_curve` -- signed *normal* distance of measured points to a
  model polyline, the foot points and the unit directions, so that the
  derivative of the distance with respect to any model parameter ``q`` is
  ``dd/dq = -u . dc/dq(foot)`` (the foot slides along the curve, which does
  not change the distance to first order).
- :func:`elastica_sag` -- the inextensible, unshearable Euler elastica of a
  self-weighted cantilever (finite differences in the tangent angle, Newton). It is
  the fast "rod" forward model: initial guesses, the test planner's sweeps,
  and the *increments* of effects that the finite-element model has no
  option for (uniform initial curvature). It is exact for a rod; the
  continuum model differs from it by O(h/L) (shear, extension).

Rod equations (lab frame, y up, tangent angle ``theta(s)``): with the load
per length ``q g_hat`` and bending stiffness ``EI`` (per unit width)

    EI theta'' = -q (L - s) (t_hat x g_hat),   theta(0) = theta_0,
    theta'(L) = kappa_0,                       x' = cos theta, y' = sin theta,

``kappa_0`` the stress-free (cast) curvature. A uniform ``kappa_0`` is
exactly a couple ``EI kappa_0`` at the tip, which is how the continuum
model can be given the same effect.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConvergenceError, InputError

__all__ = ["Projection", "project_to_curve", "RodShape", "elastica_sag",
           "rotate", "gravity_vector"]


@dataclass(frozen=True)
class Projection:
    """Points projected onto a polyline.

    Attributes
    ----------
    distance : (m,) ndarray, mm
        Signed distance ``u . (p - foot)`` (positive on the curve's left).
    direction : (m,) x 2 ndarray
        Unit vector ``u``: the left normal for interior feet, the direction
        from an end point to the point when the foot is a curve end.
    segment : (m,) int ndarray
        Index ``i`` of the segment ``[c_i, c_{i+1}]`` holding the foot.
    frac : (m,) ndarray
        Position of the foot on its segment, 0-1.
    foot : (m, 2) ndarray, mm
    """

    distance: np.ndarray
    direction: np.ndarray
    segment: np.ndarray
    frac: np.ndarray
    foot: np.ndarray

    def interpolate(self, values: np.ndarray) -> np.ndarray:
        """Values given at the curve's vertices, (n, ...), taken at the feet."""
        v = np.asarray(values, float)
        f = self.frac.reshape((-1,) + (1,) * (v.ndim - 1))
        return (1.0 - f) * v[self.segment] + f * v[self.segment + 1]

    def derivative(self, dcurve: np.ndarray) -> np.ndarray:
        """d distance / dq for a curve derivative ``dcurve`` (n, 2) -> (m,)."""
        return -np.einsum("ij,ij->i", self.direction, self.interpolate(dcurve))


def project_to_curve(points: np.ndarray, curve: np.ndarray) -> Projection:
    """Closest points of a polyline and signed normal distances.

    Parameters
    ----------
    points : (m, 2) ndarray, mm
        Measured points.
    curve : (n, 2) ndarray, mm
        Model polyline, n >= 2, ordered from the clamp to the tip.

    Returns
    -------
    Projection
    """
    p = np.asarray(points, float)
    c = np.asarray(curve, float)
    if c.ndim != 2 or c.shape[0] < 2 or p.ndim != 2:
        raise InputError("project_to_curve needs (m, 2) points and an (n>=2, 2) curve")
    a, d = c[:-1], np.diff(c, axis=0)                       # (n-1, 2)
    L2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    rel = p[:, None, :] - a[None, :, :]                      # (m, n-1, 2)
    t = np.clip(np.einsum("mij,ij->mi", rel, d) / L2, 0.0, 1.0)
    foot_all = a[None] + t[..., None] * d[None]
    dist2 = np.sum((p[:, None, :] - foot_all) ** 2, axis=-1)
    seg = np.argmin(dist2, axis=1)
    rows = np.arange(p.shape[0])
    frac = t[rows, seg]
    foot = foot_all[rows, seg]
    tang = d[seg] / np.sqrt(L2[seg])[:, None]
    normal = np.stack([-tang[:, 1], tang[:, 0]], axis=1)
    delta = p - foot
    at_end = ((seg == 0) & (frac <= 0.0)) | ((seg == len(d) - 1) & (frac >= 1.0))
    u = normal.copy()
    if np.any(at_end):
        nd = np.linalg.norm(delta[at_end], axis=1)
        sgn = np.sign(np.einsum("ij,ij->i", delta[at_end], normal[at_end]))
        sgn[sgn == 0] = 1.0
        ok = nd > 1e-12
        ue = normal[at_end].copy()
        ue[ok] = sgn[ok, None] * delta[at_end][ok] / nd[ok, None]
        u[at_end] = ue
    dist = np.einsum("ij,ij->i", u, delta)
    return Projection(dist, u, seg, frac, foot)


def rotate(points: np.ndarray, angle_rad: float) -> np.ndarray:
    """Rotate (n, 2) points counter-clockwise about the origin."""
    ca, sa = np.cos(angle_rad), np.sin(angle_rad)
    p = np.asarray(points, float)
    return np.stack([ca * p[..., 0] - sa * p[..., 1], sa * p[..., 0] + ca * p[..., 1]], axis=-1)


def gravity_vector(angle_rad: float = 0.0) -> np.ndarray:
    """Unit gravity direction: (0, -1) rotated counter-clockwise by ``angle_rad``."""
    return np.array([np.sin(angle_rad), -np.cos(angle_rad)])


@dataclass(frozen=True)
class RodShape:
    """Equilibrium of the rod elastica.

    Attributes
    ----------
    s_mm : (n,) ndarray, mm
    centerline_mm : (n, 2) ndarray, mm, lab frame
    theta_rad : (n,) ndarray, tangent angle
    dcenterline_dE : (n, 2) ndarray, mm/Pa (implicit-function derivative)
    root_moment_Nm_per_m : float
        Bending moment at the clamp per unit width (counter-clockwise +).
    kappa : float
        Heavy-elastica number w L^3 / EI.
    """

    s_mm: np.ndarray
    centerline_mm: np.ndarray
    theta_rad: np.ndarray
    dcenterline_dE: np.ndarray
    root_moment_Nm_per_m: float
    kappa: float


def _theta_residual(th, kappa, g, theta0, k0, d):
    """Second-order finite differences of theta'' = -kappa (1 - sig) (t x g), sig in [0, 1]."""
    n = th.size - 1
    sig = np.arange(n + 1) * d
    cross = np.cos(th) * g[1] - np.sin(th) * g[0]
    dcross = -np.sin(th) * g[1] - np.cos(th) * g[0]
    R = np.empty_like(th)
    R[0] = th[0] - theta0
    R[1:n] = (th[2:] - 2 * th[1:n] + th[:n - 1]) / d ** 2 + kappa * (1 - sig[1:n]) * cross[1:n]
    R[n] = (2 * th[n - 1] - 2 * th[n] + 2 * d * k0) / d ** 2
    ab = np.zeros((3, n + 1))                       # banded Jacobian (upper, diag, lower)
    ab[1, 0] = 1.0
    ab[1, 1:n] = -2 / d ** 2 + kappa * (1 - sig[1:n]) * dcross[1:n]
    ab[0, 2:] = 1 / d ** 2
    ab[2, :n - 1] = 1 / d ** 2
    ab[1, n] = -2 / d ** 2
    ab[2, n - 1] = 2 / d ** 2
    dR_dk = (1 - sig) * cross
    dR_dk[0] = 0.0
    return R, ab, dR_dk


def _newton_theta(kappa, g, theta0, k0, n, th):
    from scipy.linalg import solve_banded

    d = 1.0 / n
    for _ in range(60):
        R, ab, dR_dk = _theta_residual(th, kappa, g, theta0, k0, d)
        step = solve_banded((1, 1), ab, -R)
        lam = min(1.0, 0.5 / max(np.max(np.abs(step)), 1e-300))   # limit to 0.5 rad
        th = th + lam * step
        if np.max(np.abs(step)) < 1e-12:
            break
    else:
        return None
    R, ab, dR_dk = _theta_residual(th, kappa, g, theta0, k0, d)
    return th, ab, dR_dk


def _integrate(f, d):
    """Cumulative trapezoid of nodal values f with spacing d (starts at 0)."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * d)])


def elastica_sag(spec, E: float, *, gravity: float = 9.81, gravity_angle_rad: float = 0.0,
                 root_angle_rad: float = 0.0, kappa0_per_mm: float = 0.0,
                 n: int = 161, free_length_mm: float | None = None,
                 resolution: int = 800) -> RodShape:
    """Heavy cantilever elastica of the specimen's free length.

    Finite differences (``resolution`` intervals, second order, Richardson-
    extrapolated with half the intervals) and Newton with a step limit;
    stiff cases use continuation in the load.

    Parameters
    ----------
    spec : Specimen
        Geometry, density, Poisson ratio (plane strain / stress from the specimen).
    E : float, Pa
    gravity_angle_rad : float
        Gravity direction, (0, -1) rotated counter-clockwise.
    root_angle_rad : float
        Tangent angle at the clamp edge (0: along +x).
    kappa0_per_mm : float
        Uniform stress-free curvature, 1/mm (counter-clockwise +).
    n : int
        Output points (uniform in arc length).
    free_length_mm : float, optional
        Override of the specimen's free length.

    Returns
    -------
    RodShape
    """
    if not (E > 0 and np.isfinite(E)):
        raise InputError(f"E must be a positive number, got {E}")
    L = (free_length_mm if free_length_mm is not None else spec.geometry.free_length_mm)
    kappa = (spec.material.density_kg_m3 * gravity * spec.geometry.thickness_m
             * (L * 1e-3) ** 3 / spec.bending_stiffness_per_width(E))
    gv = gravity_vector(gravity_angle_rad)
    k0 = kappa0_per_mm * L
    out = []
    for N in (resolution // 2, resolution):
        sig = np.linspace(0.0, 1.0, N + 1)
        th = root_angle_rad + k0 * sig
        sol = None
        for kk in ([kappa] if kappa < 20 else list(np.geomspace(10.0, kappa, 8))):
            sol = _newton_theta(kk, gv, root_angle_rad, k0, N, th)
            if sol is None:
                raise ConvergenceError(f"rod elastica did not converge (wL^3/EI = {kappa:.3g})")
            th = sol[0]
        th, ab, dR_dk = sol
        from scipy.linalg import solve_banded
        dth_dk = solve_banded((1, 1), ab, -dR_dk)
        dth_dE = dth_dk * (-kappa / E)
        d = 1.0 / N
        xy = np.stack([_integrate(np.cos(th), d), _integrate(np.sin(th), d)], axis=1) * L
        dxy = np.stack([_integrate(-np.sin(th) * dth_dE, d),
                        _integrate(np.cos(th) * dth_dE, d)], axis=1) * L
        p0 = (-3 * th[0] + 4 * th[1] - th[2]) / (2 * d)
        sq = np.linspace(0.0, 1.0, n)
        out.append((np.stack([np.interp(sq, sig, xy[:, 0]), np.interp(sq, sig, xy[:, 1])], 1),
                    np.stack([np.interp(sq, sig, dxy[:, 0]), np.interp(sq, sig, dxy[:, 1])], 1),
                    np.interp(sq, sig, th), p0))
    (xa, da, ta, pa), (xb, db, tb, pb) = out
    xy, dxy, th, p0 = [(4 * b - a) / 3 for a, b in ((xa, xb), (da, db), (ta, tb), (pa, pb))]
    EI = spec.bending_stiffness_per_width(E)
    M0 = EI * (p0 / (L * 1e-3) - kappa0_per_mm * 1e3)
    return RodShape(np.linspace(0.0, L, n), xy, th, dxy, float(M0), float(kappa))
