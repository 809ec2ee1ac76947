"""Heavy elastica of a horizontal cantilever, integrated here (scipy ``solve_bvp``).

Inextensible Euler-Bernoulli strip under its own weight, per unit width:
bending stiffness ``D(s) = E h(s)^3 / (12 (1 - nu^2))`` in plane strain
(width/thickness >= 5, else without the 1/(1 - nu^2)), weight per area
``w(s) = rho g h(s)``. With theta the tangent angle (lab frame, y up) and
``M = D (theta' - kappa0)`` the bending moment,

    theta' = M / D + kappa0,      M' = W(s) cos(theta - a),
    theta(0) = theta_root,        M(L) = 0,

where ``W(s)`` is the weight beyond s and ``a`` the tilt of gravity from -y.
``theta_root`` < 0 is a root turned in the moment's direction
(clamp_rotation), ``kappa0`` a stress-free curvature (> 0 curls up),
``taper`` makes h linear in s with the declared thickness as its mean.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid, solve_bvp

__all__ = ["ElasticaShape", "heavy_elastica"]

G = 9.81


@dataclass(frozen=True)
class ElasticaShape:
    """Deformed mid-line: ``s_mm`` (n,), ``xy_mm`` (n, 2) lab frame, ``theta`` (n,) rad."""

    s_mm: np.ndarray
    xy_mm: np.ndarray
    theta: np.ndarray

    @property
    def tip_mm(self) -> np.ndarray:
        return self.xy_mm[-1].copy()


def _thickness(s, L, h0, taper):
    return h0 * (1.0 + taper * (0.5 - s / L))


def heavy_elastica(L_mm: float, h_mm: float, E: float, rho: float, nu: float,
                   plane_strain: bool = True, theta_root: float = 0.0, kappa0_per_mm: float = 0.0,
                   taper: float = 0.0, gravity_angle: float = 0.0, n: int = 801) -> ElasticaShape:
    """Solve the heavy elastica; returns the shape sampled at ``n`` arc lengths.

    Parameters
    ----------
    L_mm, h_mm : float
        Free length and (mean) thickness, mm.
    E : float
        Young's modulus, Pa.
    rho, nu : float
        Density kg/m^3, Poisson's ratio.
    theta_root : float
        Root angle, rad.
    kappa0_per_mm : float
        Stress-free curvature, 1/mm.
    taper : float
        Relative thickness change from root to tip (h(0) - h(L)) / h_mean.
    gravity_angle : float
        Gravity ``g (sin a, -cos a)``, rad.
    """
    L, h0, k0 = L_mm * 1e-3, h_mm * 1e-3, kappa0_per_mm * 1e3
    fac = 1.0 / (1.0 - nu * nu) if plane_strain else 1.0

    def D(s):
        return E * fac * _thickness(s, L, h0, taper) ** 3 / 12.0

    def W(s):       # weight beyond s: integral of rho g h over [s, L], per unit width
        hs, hL = _thickness(s, L, h0, taper), _thickness(L, L, h0, taper)
        return rho * G * 0.5 * (hs + hL) * (L - s)

    def rhs(s, y):
        return np.vstack([y[1] / D(s) + k0, W(s) * np.cos(y[0] - gravity_angle)])

    def bc(ya, yb):
        return np.array([ya[0] - theta_root, yb[1]])

    s = np.linspace(0.0, L, 201)
    # small-deflection start: M = -(moment of the weight beyond s)
    M0 = -rho * G * h0 * (L - s) ** 2 / 2.0
    th0 = theta_root + k0 * s + cumulative_trapezoid(M0 / D(s), s, initial=0.0)
    sol = None
    for scale in (1.0, 0.5, 0.25):
        y0 = np.vstack([theta_root + scale * (th0 - theta_root), scale * M0])
        sol = solve_bvp(rhs, bc, s, y0, tol=1e-9, max_nodes=200000)
        if sol.success:
            break
    if sol is None or not sol.success:
        raise RuntimeError(f"heavy elastica did not converge: {sol.message if sol else ''}")
    sf = np.linspace(0.0, L, n)
    th = sol.sol(sf)[0]
    s2 = np.linspace(0.0, L, 2 * n - 1)
    t2 = sol.sol(s2)[0]
    x = _simpson_cum(np.cos(t2), s2)
    y = _simpson_cum(np.sin(t2), s2)
    return ElasticaShape(sf * 1e3, np.column_stack([x, y]) * 1e3, th)


def _simpson_cum(f, s):
    """Cumulative Simpson integral at the even nodes of ``s`` (odd count)."""
    ds = s[1] - s[0]
    pieces = ds / 3.0 * (f[0:-1:2] + 4 * f[1::2] + f[2::2])
    return np.concatenate([[0.0], np.cumsum(pieces)])
