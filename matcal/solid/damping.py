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
import scipy.sparse.linalg as spla

from ..errors import InputError

__all__ = ["Rayleigh", "KelvinVoigt", "Maxwell", "DampingModel", "parse_maxwell", "from_parameters",
           "DAMPING_PARAMETERS",
           "complex_modulus_ratio", "complex_modal_frequency", "modal_damping_ratio",
           "MaterialRate", "ViscousOperators", "MaxwellBranches"]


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


#: record/fit parameter names of each damping model (Maxwell: branch i as G_i, tau_i)
DAMPING_PARAMETERS = {"rayleigh": ("alpha", "beta"), "kelvin-voigt": ("tau",),
                      "maxwell": ("G_i", "tau_i")}


def from_parameters(model: str | None, values, E: float | None = None):
    """The damping object of named parameters -- the one conversion of alpha/beta/tau/Maxwell.

    Parameters
    ----------
    model : {"rayleigh", "kelvin-voigt", "maxwell"} or None
    values : mapping name -> float
        ``alpha`` (1/s), ``beta`` (s); ``tau`` (s); ``G_i`` (Pa) and ``tau_i`` (s) per branch i.
        A missing Rayleigh coefficient is 0.
    E : float, Pa
        Long-term modulus (Maxwell only: ``g_i = G_i / E``).

    Returns
    -------
    Rayleigh, KelvinVoigt, Maxwell or None (``model`` None).
    """
    if model is None:
        return None
    if model == "rayleigh":
        return Rayleigh(float(values.get("alpha", 0.0)), float(values.get("beta", 0.0)))
    if model == "kelvin-voigt":
        if "tau" not in values:
            raise InputError("Kelvin-Voigt damping needs tau (s)")
        return KelvinVoigt(float(values["tau"]))
    if model == "maxwell":
        idx = sorted(int(k[2:]) for k in values
                     if k.startswith("G_") and k[2:].isdigit() and f"tau_{k[2:]}" in values)
        if not idx:
            raise InputError("Maxwell damping needs branches G_i (Pa) / tau_i (s)")
        if E is None or not E > 0:
            raise InputError("Maxwell damping needs E to turn G_i (Pa) into g = G_i / E")
        return Maxwell(tuple((float(values[f"G_{i}"]) / E, float(values[f"tau_{i}"])) for i in idx))
    raise InputError(f"unknown damping model {model!r}; use one of {list(DAMPING_PARAMETERS)}")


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


# ---------------------------------------------------------------- operators for the integrator
class MaterialRate:
    """Pressure-condensed material tangent ``S = K_dd - K_da K_aa^-1 K_ad`` (operator).

    ``S @ v`` is the rate of the material internal force for a displacement
    rate ``v`` with the pressure following the constraint, so
    ``phi_d^T S phi_d = phi^T K_mat phi`` for a mode phi: damping built on S
    is the damping the modal ``material_share`` predicts. ``S.sparse`` is its
    displacement block K_dd, used only in the (modified-Newton) Jacobian.
    """

    def __init__(self, Kmat, d):
        Kmat = Kmat.tocsr()
        a = ~d
        self.sparse = Kmat[d][:, d]
        self._lu = None
        if a.any():
            self.da, self.ad, self.aa = Kmat[d][:, a], Kmat[a][:, d], Kmat[a][:, a]
            self._lu = spla.splu(self.aa.tocsc())

    def __matmul__(self, v):
        out = self.sparse @ v
        if self._lu is not None:
            out = out - self.da @ self._lu.solve(self.ad @ v)
        return out


@dataclass
class ViscousOperators:
    """Per-step viscous operators of a damping model on the dynamic block."""

    model: object
    branches: object = None     # MaxwellBranches for Maxwell

    def operators(self, Mdd, S):
        """``(viscous, a, b)``: viscous(v) force = a M v + b S v."""
        m = self.model
        if isinstance(m, Rayleigh):
            return (lambda v: m.alpha * (Mdd @ v) + m.beta * (S @ v)), m.alpha, m.beta
        if isinstance(m, KelvinVoigt):
            return (lambda v: m.tau * (S @ v)), 0.0, m.tau
        if m is None or isinstance(m, Maxwell):
            return None, 0.0, 0.0
        raise InputError(f"unknown damping model {m!r}")


class MaxwellBranches:
    """Generalized-Maxwell branch stresses Q_i, kept at the balance points.

    ``dQ_i/dt + Q_i/tau_i = g_i dS_0/dt`` is integrated exactly for a linear
    S_0 between consecutive balance points ``t_{n+1-alpha_f}`` (Simo's
    recursive update ``Q+ = e Q + g (1 - e) tau/h (S_0+ - S_0)``, e = exp(-h/tau)).
    Stress level (Q at quadrature points, force ``int Q : delta E``) when
    the system provides ``elastic_stress``/``stress_force``; otherwise force
    level with ``S @ du`` (the condensed material tangent).
    """

    def __init__(self, system, maxwell, x0, d):
        self.system, self.br, self.d = system, maxwell.branches, d
        self.stress_level = system.elastic_stress is not None
        self.x_prev = np.array(x0, float)
        self.s_prev = system.elastic_stress(x0) if self.stress_level else None
        zero = np.zeros_like(self.s_prev) if self.stress_level else np.zeros(int(d.sum()))
        self.Q = [zero.copy() for _ in self.br]
        self.first = True

    def coefficients(self, dt, af):
        h = (1 - af) * dt if self.first else dt
        out = []
        for g, tau in self.br:
            e = np.exp(-h / tau)
            out.append((e, g * (1 - e) * tau / h))
        return out

    def force(self, xf, S, coef):
        """Branch force on the dynamic dofs at balance state ``xf``; (force, pending)."""
        if self.stress_level:
            s0 = self.system.elastic_stress(xf)
            Qn = [e * Q + h * (s0 - self.s_prev) for Q, (e, h) in zip(self.Q, coef)]
            return self.system.stress_force(xf, sum(Qn))[self.d], (xf, Qn, s0)
        du = S @ (xf[self.d] - self.x_prev[self.d])
        Qn = [e * Q + h * du for Q, (e, h) in zip(self.Q, coef)]
        return sum(Qn), (xf, Qn, None)

    def accept(self, pending):
        self.x_prev, self.Q, self.s_prev = pending[0].copy(), pending[1], pending[2]
        self.first = False
