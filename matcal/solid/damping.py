"""Damping models of the strip and their modal damping-ratio predictions.

Three models, all frozen dataclasses, all acting on the *material* part of
the stiffness (never on the geometric, gravity-prestress part):

``Rayleigh(alpha, beta)``
    C = alpha * M + beta * K_material (the project's contract convention).
``KelvinVoigt(tau)``
    Viscous stress = tau x rate of the elastic (second Piola-Kirchhoff)
    stress, S_v = tau * dS_e/dt. In the weak form this is
    ``int tau * (dS_e/dE : dE/dt) : delta E dV = tau * K_material(u) @ v``
    identically, so the transient uses C(u) = tau * K_material(u).
``Maxwell(branches=((g_1, tau_1), ...))``
    Generalized Maxwell / standard linear solid (Simo 1987):
    S = S_0(E) + sum_i Q_i with  dQ_i/dt + Q_i / tau_i = g_i dS_0/dt,
    where S_0 is the elastic stress with the *long-term* (relaxed, static)
    modulus E. A static test measures E; the instantaneous modulus is
    E (1 + sum g_i). Small-strain limit: the complex modulus
    E*(w) = E [1 + sum_i g_i i w tau_i / (1 + i w tau_i)].

Modal predictions (what a fitted decay maps to)
-----------------------------------------------
For a mode with undamped angular frequency ``omega`` (rad/s) and material
share ``s = phi^T K_mat phi / phi^T K phi``:

* Rayleigh: ``zeta = alpha / (2 omega) + beta * s * omega / 2``
  (i.e. ``beta * omega_mat^2 / (2 omega)`` with ``omega_mat^2 = s omega^2``).
* Kelvin-Voigt and Maxwell: the single-mode complex eigenvalue
  ``lam^2 = omega^2 [(1 - s) + s E*(lam)/E]`` is solved by complex Newton
  (``x ~ exp(i lam t)``, ``lam = omega_d + i sigma``) and
  ``zeta = Im(lam) / |lam|``; for Kelvin-Voigt this is exact for the
  one-mode system (zeta = tau s omega / 2 to first order).

All predictions are vectorised over ``omega`` and ``material_share``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Union

import numpy as np

from ..errors import InputError

__all__ = ["Rayleigh", "KelvinVoigt", "Maxwell", "DampingModel", "parse_maxwell",
           "complex_modulus_ratio", "complex_modal_frequency", "modal_damping_ratio"]


@dataclass(frozen=True)
class Rayleigh:
    """C = alpha M + beta K_material. ``alpha`` in 1/s, ``beta`` in s."""

    alpha: float = 0.0
    beta: float = 0.0

    def __post_init__(self):
        if not (np.isfinite(self.alpha) and self.alpha >= 0):
            raise InputError(f"Rayleigh alpha must be >= 0 (1/s), got {self.alpha}")
        if not (np.isfinite(self.beta) and self.beta >= 0):
            raise InputError(f"Rayleigh beta must be >= 0 (s), got {self.beta}")


@dataclass(frozen=True)
class KelvinVoigt:
    """Viscous stress tau * dS_e/dt; ``tau`` in s."""

    tau: float

    def __post_init__(self):
        if not (np.isfinite(self.tau) and self.tau >= 0):
            raise InputError(f"Kelvin-Voigt tau must be >= 0 (s), got {self.tau}")

    def modulus_ratio(self, omega):
        """E*(omega)/E = 1 + i omega tau (omega may be complex)."""
        return 1.0 + 1j * omega * self.tau

    def modulus_ratio_derivative(self, omega):
        """d(E*/E)/d omega."""
        return 1j * self.tau + 0 * omega


@dataclass(frozen=True)
class Maxwell:
    """Generalized Maxwell branches ``((g_i, tau_i), ...)``.

    ``g_i`` (dimensionless) is branch modulus / long-term modulus E;
    ``tau_i`` (s) its relaxation time.
    """

    branches: tuple = ()

    def __post_init__(self):
        br = tuple((float(g), float(t)) for g, t in self.branches)
        if not br:
            raise InputError("Maxwell damping needs at least one branch (g:tau)")
        for g, t in br:
            if not (np.isfinite(g) and g >= 0):
                raise InputError(f"Maxwell branch modulus ratio g must be >= 0, got {g}")
            if not (np.isfinite(t) and t > 0):
                raise InputError(f"Maxwell branch relaxation time tau must be > 0 (s), got {t}")
        object.__setattr__(self, "branches", br)

    def modulus_ratio(self, omega):
        """E*(omega)/E = 1 + sum g i omega tau / (1 + i omega tau)."""
        out = 1.0 + 0j * np.asarray(omega)
        for g, t in self.branches:
            iwt = 1j * np.asarray(omega) * t
            out = out + g * iwt / (1.0 + iwt)
        return out

    def modulus_ratio_derivative(self, omega):
        """d(E*/E)/d omega = sum g i tau / (1 + i omega tau)^2."""
        out = 0j * np.asarray(omega)
        for g, t in self.branches:
            out = out + g * 1j * t / (1.0 + 1j * np.asarray(omega) * t) ** 2
        return out


DampingModel = Union[Rayleigh, KelvinVoigt, Maxwell, None]


def parse_maxwell(items) -> Maxwell:
    """``["0.5:0.01", "0.2:0.1"]`` -> Maxwell(((0.5, 0.01), (0.2, 0.1)))."""
    branches = []
    for it in items:
        try:
            g, t = (float(v) for v in str(it).split(":"))
        except ValueError:
            raise InputError(f"Maxwell branch must be G:TAU (two numbers), got {it!r}") from None
        branches.append((g, t))
    return Maxwell(tuple(branches))


def complex_modulus_ratio(damping: DampingModel, omega) -> np.ndarray:
    """E*(omega)/E of the material part; Rayleigh has none (raises)."""
    if damping is None:
        return np.ones_like(np.asarray(omega), dtype=complex)
    if isinstance(damping, Rayleigh):
        raise InputError("Rayleigh damping is not a complex modulus")
    return damping.modulus_ratio(omega)


def complex_modal_frequency(damping, omega, material_share, tol=1e-12, maxit=50):
    """Complex frequency ``lam`` (rad/s) of a viscoelastic mode.

    Solves ``lam^2 = omega^2 [(1 - s) + s E*(lam)/E]`` by Newton, starting
    from ``lam = omega``; ``x(t) ~ Re exp(i lam t)``.

    Parameters
    ----------
    damping : KelvinVoigt or Maxwell
    omega : (k,) array_like, rad/s
        Undamped (elastic, long-term modulus) modal angular frequencies.
    material_share : (k,) array_like
        Material share s of each mode's stiffness, 0-1.

    Returns
    -------
    lam : (k,) complex ndarray, rad/s; ``Re`` = damped angular frequency,
        ``Im`` = envelope decay rate sigma (1/s).
    """
    w2 = np.asarray(omega, dtype=float) ** 2
    s = np.asarray(material_share, dtype=float)
    lam = np.sqrt(w2).astype(complex)
    for _ in range(maxit):
        F = lam ** 2 - w2 * ((1 - s) + s * damping.modulus_ratio(lam))
        dF = 2 * lam - w2 * s * damping.modulus_ratio_derivative(lam)
        step = F / dF
        lam = lam - step
        if np.all(np.abs(step) <= tol * np.abs(lam)):
            break
    return lam


def modal_damping_ratio(damping: DampingModel, omega, material_share=1.0) -> np.ndarray:
    """Predicted modal damping ratio zeta of each mode (dimensionless).

    Parameters
    ----------
    damping : Rayleigh, KelvinVoigt, Maxwell or None
    omega : float or (k,) array_like, rad/s
        Undamped modal angular frequencies about the (prestressed) equilibrium.
    material_share : float or (k,) array_like
        phi^T K_mat phi / phi^T (K_mat + K_geo) phi of each mode.

    Returns
    -------
    zeta : ndarray, same shape as ``omega``. For the viscoelastic models
        zeta = sigma / |lam| of the complex modal frequency, the quantity a
        log-decrement / envelope fit of x(t) measures.
    """
    w = np.asarray(omega, dtype=float)
    s = np.broadcast_to(np.asarray(material_share, dtype=float), w.shape)
    if damping is None:
        return np.zeros_like(w)
    if isinstance(damping, Rayleigh):
        return damping.alpha / (2 * w) + damping.beta * s * w / 2
    lam = complex_modal_frequency(damping, w, s)
    return lam.imag / np.abs(lam)
