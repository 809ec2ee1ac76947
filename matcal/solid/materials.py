"""Hyperelastic laws (total Lagrangian) for the strip: neo-Hookean and St. Venant–Kirchhoff.

Each law splits its strain energy into a part that is kept in the
displacement and a volumetric part ``lam/2 g(C)^2`` whose multiplier
``p = lam g`` may be an independent field (the mixed u–p formulation):

=================  ======================================  ==============
law                second Piola–Kirchhoff stress S          g(C), dg/dE
=================  ======================================  ==============
neo-Hookean        mu (I - C^-1) + p C^-1                   ln J, C^-1
St. Venant–K.      mu (C - I) + p I        (= 2 mu E + p I)  tr E, I
=================  ======================================  ==============

With ``p = lam g`` both are the usual compressible laws
(``W = mu/2 (I1 - 3) - mu ln J + lam/2 ln^2 J`` and
``W = mu E:E + lam/2 tr^2 E``). In the mixed formulation ``p`` is
interpolated separately and the constraint ``g(C) - p/lam = 0`` is imposed
weakly, which removes volumetric locking as ``nu -> 1/2``.

The laws are linear in their constants, and the constants are linear in E
at fixed Poisson ratio, so matcal builds the laws **for E = 1 Pa**
(:func:`unit_constants`) and scales assembled forces and tangents by E.

Plane stress is modelled with plane-strain kinematics and the
plane-stress-equivalent constants ``mu* = mu``,
``lam* = 2 mu lam / (lam + 2 mu)``: exact in linear elasticity (the
bending stiffness per unit width becomes E h^3/12) and a small-strain
approximation of the thin-sheet large-strain law. ``lam*`` stays
bounded as ``nu -> 1/2`` (``nu* = nu / (1 + nu) <= 1/3``), so a
plane-stress strip cannot lock.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .kinematics import check_plane, identity3, mul, tr

__all__ = ["NeoHookean", "StVenantKirchhoff", "neo_hookean", "saint_venant_kirchhoff",
           "unit_constants", "make_law", "MATERIALS", "FibreShell", "ShellFibres", "homogenised_bell_law"]

#: Material names accepted by :func:`make_law` (and StripModel).
MATERIALS = ("neo-hookean", "svk")


@dataclass(frozen=True)
class NeoHookean:
    """Compressible neo-Hookean law with ln J volumetric part.

    Parameters
    ----------
    mu, lam : float
        Lamé constants, Pa (or per unit E, see :func:`unit_constants`).
    """

    mu: float
    lam: float
    name: str = "neo-hookean"

    def constraint(self, C: np.ndarray, J: np.ndarray) -> np.ndarray:
        """Volumetric measure g = ln J, shape (nel, nqp)."""
        return np.log(J)

    def constraint_grad(self, C: np.ndarray, Cinv: np.ndarray) -> np.ndarray:
        """dg/dE = C^-1, shape (3, 3, nel, nqp)."""
        return Cinv

    def stress(self, C, Cinv, p):
        """Second Piola–Kirchhoff stress S(C, p), (3, 3, nel, nqp)."""
        return self.mu * (identity3(C) - Cinv) + p * Cinv

    def dstress(self, Cinv, p, dE):
        """dS/dE [dE] at fixed p (material tangent without the lam-term)."""
        return 2.0 * (self.mu - p) * mul(mul(Cinv, dE), Cinv)


@dataclass(frozen=True)
class StVenantKirchhoff:
    """St. Venant–Kirchhoff law, S = 2 mu E + lam tr(E) I.

    Parameters
    ----------
    mu, lam : float
        Lamé constants, Pa (or per unit E).
    """

    mu: float
    lam: float
    name: str = "svk"

    def constraint(self, C, J):
        """Volumetric measure g = tr E."""
        return 0.5 * (tr(C) - 3.0)

    def constraint_grad(self, C, Cinv):
        """dg/dE = I."""
        return identity3(C)

    def stress(self, C, Cinv, p):
        """Second Piola–Kirchhoff stress S(C, p)."""
        I = identity3(C)
        return self.mu * (C - I) + p * I

    def dstress(self, Cinv, p, dE):
        """dS/dE [dE] at fixed p."""
        return 2.0 * self.mu * dE


def neo_hookean(mu: float, lam: float) -> NeoHookean:
    """Neo-Hookean law factory (Lamé constants in Pa or per unit E)."""
    return NeoHookean(float(mu), float(lam))


def saint_venant_kirchhoff(mu: float, lam: float) -> StVenantKirchhoff:
    """St. Venant–Kirchhoff law factory (Lamé constants in Pa or per unit E)."""
    return StVenantKirchhoff(float(mu), float(lam))


def unit_constants(nu: float, plane: str) -> tuple[float, float]:
    """Lamé constants per unit Young's modulus, ``(mu/E, lam/E)``.

    Parameters
    ----------
    nu : float
        Poisson ratio, -1 < nu < 1/2.
    plane : {"strain", "stress", "axisymmetric"}
        ``"stress"`` returns the plane-stress-equivalent ``lam*``.
    """
    check_plane(plane)
    if not (-1.0 < nu < 0.5):
        raise InputError(f"poisson ratio must be in (-1, 0.5), got {nu}")
    mu = 1.0 / (2.0 * (1.0 + nu))
    lam = nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    if plane == "stress":
        lam = 2.0 * mu * lam / (lam + 2.0 * mu)
    return mu, lam


def make_law(material: str, nu: float, plane: str):
    """The law ``material`` for E = 1 Pa, Poisson ratio ``nu`` and kinematics ``plane``."""
    if material not in MATERIALS:
        raise InputError(f"material must be one of {list(MATERIALS)}, got {material!r}")
    mu, lam = unit_constants(nu, plane)
    return neo_hookean(mu, lam) if material == "neo-hookean" else saint_venant_kirchhoff(mu, lam)


# The homogenised six-fin bell law (transversely isotropic, tension-only hoop) lives in its
# own module; imported last because it builds on NeoHookean above.
from .bellmaterial import FibreShell, ShellFibres, homogenised_bell_law  # noqa: E402
