"""Homogenised six-fin bell: a transversely isotropic shell law with tension-only hoop membranes.

The fabricated bell is ``n`` fin-like sections of thickness ``h`` joined
along their sides by thin membranes of thickness ``t_m``. Smeared over the
circumference at mid-surface radius ``r`` the fins fill the fraction
``phi(r) = min(1, n w(r) / (2 pi r))`` (``w`` the fin width). The law adds
three terms, all written in the Green strain ``E = (C - I)/2`` and the
orthonormal reference frame ``a`` (meridional tangent of the mid-surface,
in the r-z plane), ``n`` (its normal, in the r-z plane), ``b = e_theta``:

* **matrix**: an isotropic compressible neo-Hookean law of Young's
  modulus ``E_r = f_w E_0`` and Poisson ratio ``nu_0``, where
  ``E_0 = E_m t_m / h`` is the membrane sheet smeared over the shell
  thickness and ``f_w`` the share of its stiffness a wrinkled membrane keeps
  (it is all that resists hoop compression, and it regularises the law);
* **in-plane phase** (fins and membranes in parallel, free sides: plane
  stress in the hoop direction): ``c`` times the plane-stress
  St. Venant–Kirchhoff energy of the fin rubber in the (a, n) plane,
  ``W_f = c [Q11 E_aa^2/2 + Q12 E_aa E_nn + Q11 E_nn^2/2 + 2 G E_an^2]``,
  ``Q11 = 1/(1 - nu_f^2)``, ``Q12 = nu_f Q11``, ``G = 1/(2 (1 + nu_f))``
  (per unit E_f), with ``c = phi + (1 - phi) E_0/E_f - E_r/E_f`` so that the
  meridional modulus (at sigma_nn = 0) is the rule of mixtures
  ``phi E_f + (1 - phi) E_0``: the fins carry the shell's meridional stretch,
  bending and transverse shear;
* **hoop** (fins and membranes in series): a tension modulus ``k_t`` with
  ``E_r + k_t = 1 / (phi/E_f + (1 - phi)/E_0)``; in compression the thin
  membranes wrinkle, so only the matrix resists, except
  where the fins close the circumference (``phi = 1``, the cap by the apex)
  and the ring is continuous (``k_c = k_t`` there, else 0).
  ``S_bb = k_t m(E_bb) + k_c (E_bb - m(E_bb))`` with the smooth ramp
  ``m(e) = (e + sqrt(e^2 + e0^2))/2 - e0/2`` (``m(0) = 0``, slope 1 in
  tension, slope -> 0 in compression, where the hoop stress saturates at
  ``-k_t e0 / 2``): C-infinity, so Newton converges through e = 0; ``e0`` is
  the smoothing strain.

Everything is per unit Young's modulus of the fin material (the FSI scales a
region's forces by its ``E``), like the isotropic laws of
:mod:`matcal.solid.materials`. The position-dependent part (frame and
coefficients) is :class:`ShellFibres`; the forms of :mod:`matcal.solid.forms`
call :meth:`FibreShell.fibre_fields` and :meth:`FibreShell.fibre_dstress`.
In axisymmetry (no swirl) the shears E_ab and E_nb vanish, so the fin
phase's hoop-plane shears do not enter.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .kinematics import identity3
from .materials import NeoHookean

__all__ = ["ShellFibres", "FibreShell", "smooth_ramp", "smooth_ramp_slope", "smooth_ramp_energy",
           "fill_fraction", "homogenised_bell_law"]


def smooth_ramp(e, e0: float):
    """Smooth positive part ``m(e) = (e + sqrt(e^2 + e0^2))/2 - e0/2`` (m(0) = 0)."""
    return 0.5 * (e + np.sqrt(e * e + e0 * e0)) - 0.5 * e0


def smooth_ramp_slope(e, e0: float):
    """``dm/de = (1 + e / sqrt(e^2 + e0^2)) / 2``, in (0, 1)."""
    return 0.5 * (1.0 + e / np.sqrt(e * e + e0 * e0))


def smooth_ramp_energy(e, e0: float):
    """``Psi(e) = int_0^e m(s) ds`` (closed form; Psi' = m)."""
    s = np.sqrt(e * e + e0 * e0)
    return 0.25 * e * e + 0.25 * (e * s + e0 * e0 * np.arcsinh(e / e0)) - 0.5 * e0 * e


def fill_fraction(r, fins: int, width_r, width):
    """Circumferential fraction of fin material at mid-surface radius ``r``.

    Parameters
    ----------
    r : array, m
    fins : int                         number of fins
    width_r, width : (k,) arrays, m    fin width table (linear interpolation, held beyond the ends)

    Returns
    -------
    phi : array like ``r``, in (0, 1]; 1 on the axis.
    """
    r = np.asarray(r, float)
    w = np.interp(r, width_r, width)
    with np.errstate(divide="ignore"):
        phi = np.where(r > 0, fins * w / (2 * np.pi * np.maximum(r, 1e-300)), 1.0)
    return np.minimum(phi, 1.0)


@dataclass(frozen=True)
class ShellFibres:
    """Reference frame and phase coefficients of the homogenised bell.

    The mid-surface is the paraboloid ``z = -height (r / radius)^2`` of
    :class:`matcal.fsi.meshing.BellGeometry` (``height = 0``: a flat disc);
    a point takes the frame of the mid-surface at its own radius. The
    coefficients are tabulated in the radius (linear interpolation, held
    beyond the ends), per unit E of the fin material.

    Attributes
    ----------
    radius, height : float, m
    r : (k,) tuple, m          table radii, increasing
    fin : (k,) tuple           c_f, fin-phase factor
    hoop_tension : (k,) tuple  k_t
    hoop_compression : (k,) tuple  k_c
    """

    radius: float
    height: float
    r: tuple
    fin: tuple
    hoop_tension: tuple
    hoop_compression: tuple

    def frame(self, x: np.ndarray):
        """Unit meridional ``a`` and normal ``n`` vectors as (3, ...) arrays at points ``x`` (2, ...)."""
        slope = -2.0 * self.height * x[0] / self.radius ** 2
        norm = np.sqrt(1.0 + slope * slope)
        zero = np.zeros_like(slope)
        a = np.array([1.0 / norm, slope / norm, zero])
        n = np.array([-slope / norm, 1.0 / norm, zero])
        return a, n

    def coefficients(self, x: np.ndarray):
        """``(c_f, k_t, k_c)`` at points ``x`` (2, ...), each shaped like ``x[0]``."""
        r = x[0]
        return tuple(np.interp(r, self.r, tab) for tab in (self.fin, self.hoop_tension, self.hoop_compression))


def _frame_parts(a, n, E):
    """E_aa, E_nn, E_an and E_bb of a (3, 3, ...) strain in the frame (a, n, e_theta)."""
    Ea = np.einsum("ij...,j...->i...", E, a)
    return (np.einsum("i...,i...->...", a, Ea), np.einsum("i...,ij...,j...->...", n, E, n),
            np.einsum("i...,i...->...", n, Ea), E[2, 2])


def _outer(u, v):
    return np.einsum("i...,j...->ij...", u, v)


@dataclass(frozen=True)
class FibreShell:
    """Transversely isotropic bell law: neo-Hookean matrix + fin phase + tension-only hoop.

    Parameters
    ----------
    matrix : NeoHookean       isotropic matrix, Lamé constants per unit E_f
    fibres : ShellFibres      frame and coefficients
    nu_fin : float            Poisson ratio of the fin material
    e0 : float                hoop smoothing strain (> 0)

    The matrix's ``mu``, ``lam``, ``constraint`` (ln J) and its multiplier
    ``p = lam ln J`` are those of the forms; the fin and hoop terms are purely
    displacement terms, so the mixed u–p formulation keeps working.
    """

    matrix: NeoHookean
    fibres: ShellFibres
    nu_fin: float
    e0: float = 2e-3
    name: str = "bell-fibre-shell"

    def __post_init__(self):
        if not self.e0 > 0:
            raise InputError(f"hoop smoothing strain must be > 0, got {self.e0}")
        if not -1.0 < self.nu_fin < 0.5:
            raise InputError(f"fin Poisson ratio must be in (-1, 0.5), got {self.nu_fin}")

    @property
    def mu(self) -> float:
        return self.matrix.mu

    @property
    def lam(self) -> float:
        return self.matrix.lam

    def constraint(self, C, J):
        return self.matrix.constraint(C, J)

    def constraint_grad(self, C, Cinv):
        return self.matrix.constraint_grad(C, Cinv)

    def stress(self, C, Cinv, p):
        """Matrix part of S; the fin and hoop parts come from :meth:`fibre_fields`."""
        return self.matrix.stress(C, Cinv, p)

    def dstress(self, Cinv, p, dE):
        return self.matrix.dstress(Cinv, p, dE)

    def _plane(self):
        q11 = 1.0 / (1.0 - self.nu_fin ** 2)
        return q11, self.nu_fin * q11, 0.5 / (1.0 + self.nu_fin)

    def _fin_hoop_stress(self, a, n, cf, E, hoop_s):
        """Fin-phase stress of the strain E plus the hoop stress ``hoop_s`` on e_theta (x) e_theta."""
        q11, q12, g = self._plane()
        eaa, enn, ean, _ = _frame_parts(a, n, E)
        S = (cf * (q11 * eaa + q12 * enn) * _outer(a, a) + cf * (q12 * eaa + q11 * enn) * _outer(n, n)
             + (2.0 * g * cf * ean) * (_outer(a, n) + _outer(n, a)))
        S[2, 2] = S[2, 2] + hoop_s
        return S

    def fibre_fields(self, C: np.ndarray, x: np.ndarray) -> dict:
        """Fin and hoop stress and the point data of their tangent.

        Parameters
        ----------
        C : (3, 3, nel, nqp) ndarray     right Cauchy–Green tensor
        x : (2, nel, nqp) ndarray, m     reference coordinates

        Returns
        -------
        dict with ``fib_S`` (3, 3, nel, nqp) (added to S by the forms),
        ``fib_a``, ``fib_n`` (3, nel, nqp), ``fib_cf`` and ``fib_dbb``
        (d S_bb / d E_bb), (nel, nqp).
        """
        a, n = self.fibres.frame(x)
        cf, kt, kc = self.fibres.coefficients(x)
        E = 0.5 * (C - identity3(C))
        ebb = E[2, 2]
        m = smooth_ramp(ebb, self.e0)
        dm = smooth_ramp_slope(ebb, self.e0)
        S = self._fin_hoop_stress(a, n, cf, E, kt * m + kc * (ebb - m))
        return {"fib_S": S, "fib_a": a, "fib_n": n, "fib_cf": cf, "fib_dbb": kt * dm + kc * (1.0 - dm)}

    def fibre_dstress(self, w, dE: np.ndarray) -> np.ndarray:
        """dS/dE [dE] of the fin and hoop terms from the point data ``w`` of :meth:`fibre_fields`."""
        a, n = np.asarray(w["fib_a"]), np.asarray(w["fib_n"])
        return self._fin_hoop_stress(a, n, np.asarray(w["fib_cf"]), dE, np.asarray(w["fib_dbb"]) * dE[2, 2])

    def energy(self, C: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Strain energy per unit reference volume and unit E_f (displacement formulation), (nel, nqp)."""
        mu, lam = self.matrix.mu, self.matrix.lam
        J = np.sqrt(np.linalg.det(np.moveaxis(C, (0, 1), (-2, -1))))
        lnJ = np.log(J)
        w = 0.5 * mu * (C[0, 0] + C[1, 1] + C[2, 2] - 3.0) - mu * lnJ + 0.5 * lam * lnJ ** 2
        a, n = self.fibres.frame(x)
        cf, kt, kc = self.fibres.coefficients(x)
        q11, q12, g = self._plane()
        eaa, enn, ean, ebb = _frame_parts(a, n, 0.5 * (C - identity3(C)))
        psi = smooth_ramp_energy(ebb, self.e0)
        w = w + cf * (0.5 * q11 * (eaa ** 2 + enn ** 2) + q12 * eaa * enn + 2.0 * g * ean ** 2)
        return w + kt * psi + kc * (0.5 * ebb ** 2 - psi)


def homogenised_bell_law(*, fins: int, width_r, width, thickness: float, membrane_thickness: float,
                         E_fin: float, nu_fin: float, E_membrane: float, radius: float, height: float,
                         nu_matrix: float = 0.0, wrinkled_fraction: float = 0.1, e0: float = 2e-3,
                         n_table: int = 211) -> FibreShell:
    """The bell law of one fin material, per unit ``E_fin`` (module docstring for the rules).

    Parameters
    ----------
    fins : int
    width_r, width : (k,) arrays, m       fin width vs mid-surface radius
    thickness, membrane_thickness : float, m   fin (= shell) and membrane thickness
    E_fin, nu_fin : float                 fin material (Pa, -)
    E_membrane : float, Pa                membrane material
    radius, height : float, m             paraboloid mid-surface
    nu_matrix : float                     Poisson ratio of the matrix, in [0, 0.5)
    wrinkled_fraction : float             f_w in (0, 1]: matrix modulus / (E_m t_m / h)
    e0 : float                            hoop smoothing strain
    n_table : int                         radii of the coefficient table (0 .. radius)

    Raises
    ------
    InputError
        A value outside its range, or a membrane stiffer than the fins
        (E_m t_m / h >= E_f).
    """
    if not (fins >= 1 and thickness > 0 and 0 < membrane_thickness <= thickness and E_fin > 0
            and E_membrane > 0 and radius > 0 and height >= 0):
        raise InputError("bell law: need fins >= 1, 0 < membrane thickness <= fin thickness, E > 0, radius > 0")
    if not 0.0 <= nu_matrix < 0.5:
        raise InputError(f"bell law: matrix Poisson ratio must be in [0, 0.5), got {nu_matrix}")
    if not 0.0 < wrinkled_fraction <= 1.0:
        raise InputError(f"bell law: wrinkled fraction must be in (0, 1], got {wrinkled_fraction}")
    e_m = E_membrane * membrane_thickness / thickness / E_fin
    if not e_m < 1.0:
        raise InputError(f"bell law: the smeared membrane (E_m t_m / h = {e_m * E_fin:.4g} Pa) must be softer "
                         f"than the fins (E_f = {E_fin:.4g} Pa)")
    r = np.linspace(0.0, radius, n_table)
    phi = fill_fraction(r, fins, width_r, width)
    e_r = wrinkled_fraction * e_m
    cf = phi + (1.0 - phi) * e_m - e_r
    hoop = 1.0 / (phi + (1.0 - phi) / e_m)
    kt = np.maximum(hoop - e_r, 0.0)
    kc = np.where(phi >= 1.0, kt, 0.0)
    mu0 = e_r / (2.0 * (1.0 + nu_matrix))
    lam0 = e_r * nu_matrix / ((1.0 + nu_matrix) * (1.0 - 2.0 * nu_matrix))
    fib = ShellFibres(float(radius), float(height), tuple(r), tuple(cf), tuple(kt), tuple(kc))
    return FibreShell(NeoHookean(mu0, lam0), fib, float(nu_fin), float(e0))
