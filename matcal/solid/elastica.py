"""Inextensible elastica of the strip mid-line: Newton predictor for the FE solve.

With ``theta(s)`` the mid-line angle in the model frame, a dead distributed
load ``q`` (N/m per unit width) and a dead tip force ``P``, moment balance of
the part beyond ``s`` gives

    EI theta'' = -(t x N),   N(s) = q (L - s) + P,   t = (cos theta, sin theta),

with ``theta(0) = 0`` at the clamp and ``theta'(L) = kappa0`` (stress-free tip).
The FE model starts Newton from this shape (rigid cross-sections placed along
the elastica), which replaces most of the load stepping. This is only a
starting guess; the FE solution is what matcal reports.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_bvp

__all__ = ["solve_elastica", "elastica_guess", "straight_coordinates"]

_MAX_KAPPA = 1.0e5  # beyond this load number no predictor is attempted


def solve_elastica(L: float, EI: float, q, P=(0.0, 0.0), kappa0: float = 0.0,
                   n: int = 41, tol: float = 1e-5):
    """Solve the planar elastica of a clamped strip under dead loads.

    Parameters
    ----------
    L : float
        Length, m.
    EI : float
        Bending stiffness per unit width, N m.
    q, P : (2,) array_like
        Distributed load, N/m^2 (per unit width), and tip force, N/m.
    kappa0 : float
        Stress-free curvature, 1/m.

    Returns
    -------
    scipy ``OdeSolution``-like callable ``sol(s) -> (4, m)`` rows
    ``theta, theta', x, y`` (m), or None if the BVP solver failed or the
    load number ``(|q| L + |P|) L^2 / EI`` exceeds 1e5.
    """
    q, P = np.asarray(q, float), np.asarray(P, float)
    s = np.linspace(0.0, L, n)
    y = np.zeros((4, n))
    y[0], y[1] = kappa0 * s, kappa0
    y[2], y[3] = _arc(s, kappa0)
    # continuation in the load number (|q| L + |P|) L^2 / EI: up to 8, then doubling
    kappa_eff = (np.linalg.norm(q) * L + np.linalg.norm(P)) * L ** 2 / EI
    if not np.isfinite(kappa_eff) or kappa_eff > _MAX_KAPPA:
        return None
    levels = [kappa_eff]
    while levels[-1] > 8.0:
        levels.append(levels[-1] / 2.0)
    sol = None
    for level in reversed(levels):
        f = level / kappa_eff
        sol = _solve(L, EI, f * q, f * P, kappa0, s, y, tol)
        if sol is None:
            return None
        s = np.linspace(0.0, L, n)
        y = sol(s)
    return sol


def _solve(L, EI, q, P, kappa0, s, y0, tol):
    def rhs(s, y):
        th = y[0]
        Nx = q[0] * (L - s) + P[0]
        Ny = q[1] * (L - s) + P[1]
        torque = np.cos(th) * Ny - np.sin(th) * Nx
        return np.vstack([y[1], -torque / EI, np.cos(th), np.sin(th)])

    def bc(a, b):
        return np.array([a[0], b[1] - kappa0, a[2], a[3]])

    sol = solve_bvp(rhs, bc, s, y0, tol=tol, max_nodes=20000)
    return sol.sol if sol.success else None


def _arc(s, kappa0):
    if kappa0 == 0.0:
        return s, np.zeros_like(s)
    return np.sin(kappa0 * s) / kappa0, (1.0 - np.cos(kappa0 * s)) / kappa0


def elastica_guess(X: np.ndarray, Y: np.ndarray, sol, kappa0: float = 0.0) -> np.ndarray:
    """Positions of reference points (X along, Y across) on the elastica, (2, m), m.

    Each cross-section stays straight and normal to the mid-line.
    """
    th, _, x, y = sol(X)
    return np.vstack([x - Y * np.sin(th), y + Y * np.cos(th)])


def straight_coordinates(points: np.ndarray, kappa0: float) -> tuple[np.ndarray, np.ndarray]:
    """Invert the arc map of :mod:`matcal.solid.mesh`: model points (2, m) -> (X, Y)."""
    if kappa0 == 0.0:
        return points[0], points[1]
    R = 1.0 / kappa0
    X = R * np.arctan2(points[0] / R, 1.0 - points[1] / R)
    Y = R - np.sign(R) * np.hypot(points[0], R - points[1])
    return X, Y
