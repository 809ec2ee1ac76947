"""Weak forms of the total-Lagrangian strip: residual and split tangent.

Unknowns: displacement ``u`` (vector, m) and, in the mixed formulation, the
volumetric multiplier ``p`` (per unit E, see :mod:`matcal.solid.materials`).
With ``dE(v) = sym(F^T grad v)`` the weak forms are

* residual, displacement rows:  ``r_u(v) = ∫ S : dE(v) w dX``
* residual, pressure rows:      ``r_p(q) = ∫ (g(C) - p/lam) q w dX``
* material tangent:             ``K_mat(du, v) = ∫ dE(v) : dS[dE(du)] w dX``
  (+ ``lam (G:dE(v)) (G:dE(du))`` in the displacement-only formulation)
* geometric (initial-stress) tangent: ``K_geo(du, v) = ∫ S : (grad v^T grad du) w dX``
* coupling ``K_up(q, v) = ∫ q G : dE(v) w dX``, ``K_pp(q, r) = -∫ q r / lam w dX``

with ``w = r`` in axisymmetry, else 1. The tangent of the full system is
``K_mat + K_geo`` (the pressure blocks belong to ``K_mat``).

Quadrature-point quantities (F, C^-1, S, ...) are computed once per state by
:func:`point_fields` and handed to the forms as extra fields, so each form is a
few tensor contractions.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from skfem import BilinearForm, LinearForm

from ..errors import ConvergenceError, InputError
from .kinematics import det3, ddot, gradient3, identity3, inv3, mul, weight

__all__ = ["InvertedElementError", "point_fields", "make_forms", "mass_form", "body_force_form", "traction_form"]


class InvertedElementError(ConvergenceError, FloatingPointError):
    """A state with J <= 0 at some quadrature point (an inverted element).

    Also a FloatingPointError, which is what callers caught before it existed.
    """


def point_fields(law, u_field, p_field, x, axisymmetric: bool, mixed: bool) -> dict:
    """Kinematic and stress fields at the quadrature points of a state.

    Parameters
    ----------
    law : NeoHookean or StVenantKirchhoff
    u_field : DiscreteField
        Interpolated displacement (value (2, nel, nqp), grad (2, 2, nel, nqp)), m.
    p_field : (nel, nqp) ndarray or None
        Interpolated pressure multiplier (mixed formulation), else None.
    x : (2, nel, nqp) ndarray
        Reference coordinates, m.

    Returns
    -------
    dict with ``F``, ``S``, ``Cinv``, ``G`` (dg/dE), ``P = F S w`` and ``FG = F G w``
    (w the integration weight) as (3, 3, nel, nqp) arrays and ``p``, ``g``, ``J``
    as (nel, nqp) arrays; an anisotropic law (one with ``fibre_fields``, e.g.
    :class:`matcal.solid.bellmaterial.FibreShell`) adds its ``fib_*`` point
    data, and its fibre stress is included in ``S``.
    """
    H = gradient3(u_field, x, axisymmetric)
    F = identity3(H) + H
    C = mul(np.swapaxes(F, 0, 1), F)
    J = det3(F)
    if np.any(J <= 0.0):
        n_bad = int(np.count_nonzero(np.any(J <= 0.0, axis=1)))
        raise InvertedElementError(f"deformation inverts {n_bad} element(s) (J <= 0)")
    Cinv = inv3(C)
    g = law.constraint(C, J)
    p = p_field if mixed else law.lam * g
    S = law.stress(C, Cinv, p)
    extra = law.fibre_fields(C, x) if hasattr(law, "fibre_fields") else {}
    if extra:
        S = S + extra["fib_S"]
    G = law.constraint_grad(C, Cinv)
    wt = weight(x, axisymmetric)
    return {"F": F, "S": S, "Cinv": Cinv, "G": G, "p": p, "g": g, "J": J,
            "P": mul(F, S) * wt, "FG": mul(F, G) * wt, **extra}


def _dE(F, Gv):
    """Variation of the Green strain, sym(F^T grad v)."""
    A = mul(np.swapaxes(F, 0, 1), Gv)
    return 0.5 * (A + np.swapaxes(A, 0, 1))


class _PerFunction:
    """Per-basis-function tensors, reused while one ``asm`` call runs.

    scikit-fem calls a bilinear form once per (trial j, test i) pair with the
    same basis-function objects, so the trial-side tensor ``dP[du]`` and the
    test gradient are computed once per function instead of once per pair.
    Entries hold strong references and are matched by identity (``is``), so
    they cannot leak from one assembly (or state) into the next.
    """

    def __init__(self):
        self._w = None
        self._store = {}

    def __call__(self, tag, field, w, compute):
        if w is not self._w:
            self._w, self._store = w, {}
        hit = self._store.get((tag, id(field)))
        if hit is None or hit[0] is not field:
            hit = (field, compute(field, w))
            self._store[(tag, id(field))] = hit
        return hit[1]


def make_forms(law, axisymmetric: bool, mixed: bool) -> SimpleNamespace:
    """Decorated forms of one law / kinematics / formulation.

    The forms read the quadrature fields of :func:`point_fields` from the
    keyword arguments ``F, S, Cinv, G, p, P, FG`` given to ``asm`` (``P = F S``
    and ``FG = F dg/dE``, both already multiplied by the integration weight).

    Written with the first Piola–Kirchhoff stress ``P = F S``:
    ``K(du, v) = ∫ grad v : dP[du]`` with ``dP = grad du S + F dS[dE(du)]``
    (geometric + material part).

    Returns
    -------
    SimpleNamespace with ``residual_u``, ``residual_p`` (LinearForm),
    ``tangent_uu`` (material + geometric, one pass), ``material_uu``,
    ``geometric_uu``, ``coupling_up``, ``pressure_pp`` (BilinearForm), and
    the actions of three of them on a given field as LinearForms (the
    matrix-vector products without the matrix): ``material_action``
    (``K_mat du``, field ``du``), ``coupling_action_u`` (``K_up q``, field
    ``q``), ``coupling_action_p`` (``K_up^T du``) and ``pressure_action``
    (``K_pp q``).
    """
    lam = law.lam
    if mixed and not lam > 0:
        raise InputError(f"the mixed u-p formulation needs a law with lam > 0 (got {lam}); "
                         "use the displacement formulation")
    fibres = hasattr(law, "fibre_dstress")
    memo = _PerFunction()

    def grad_of(v, w):
        return gradient3(v, w.x, axisymmetric)

    def grad_v(v, w):
        return memo("grad", v, w, grad_of)

    def dP_mat(u, w):
        F = np.asarray(w["F"])
        dEu = _dE(F, grad_of(u, w))
        dS = law.dstress(np.asarray(w["Cinv"]), np.asarray(w["p"]), dEu)
        if not mixed:
            G = np.asarray(w["G"])
            dS = dS + lam * ddot(G, dEu) * G
        if fibres:
            dS = dS + law.fibre_dstress(w, dEu)
        return mul(F, dS) * weight(w.x, axisymmetric)

    def dP_geo(u, w):
        return mul(grad_of(u, w), np.asarray(w["S"])) * weight(w.x, axisymmetric)

    def dP_all(u, w):
        return dP_mat(u, w) + dP_geo(u, w)

    @LinearForm
    def residual_u(v, w):
        return ddot(grad_v(v, w), np.asarray(w["P"]))

    @LinearForm
    def residual_p(q, w):
        return (np.asarray(w["g"]) - np.asarray(w["p"]) / lam) * q * weight(w.x, axisymmetric)

    @BilinearForm
    def tangent_uu(u, v, w):
        return ddot(grad_v(v, w), memo("all", u, w, dP_all))

    @BilinearForm
    def material_uu(u, v, w):
        return ddot(grad_v(v, w), memo("mat", u, w, dP_mat))

    @BilinearForm
    def geometric_uu(u, v, w):
        return ddot(grad_v(v, w), memo("geo", u, w, dP_geo))

    @BilinearForm
    def coupling_up(q, v, w):
        return q * ddot(grad_v(v, w), np.asarray(w["FG"]))

    @BilinearForm
    def pressure_pp(q, r, w):
        return -q * r / lam * weight(w.x, axisymmetric)

    # actions of the matrices on a given field (one call per test function instead of one per pair)
    @LinearForm
    def material_action(v, w):
        return ddot(grad_v(v, w), memo("mat", w["du"], w, dP_mat))

    @LinearForm
    def coupling_action_u(v, w):
        return np.asarray(w["q"]) * ddot(grad_v(v, w), np.asarray(w["FG"]))

    @LinearForm
    def coupling_action_p(q, w):
        return q * memo("cpl", w["du"], w, lambda du, w: ddot(grad_of(du, w), np.asarray(w["FG"])))

    @LinearForm
    def pressure_action(r, w):
        return -np.asarray(w["q"]) * r / lam * weight(w.x, axisymmetric)

    return SimpleNamespace(residual_u=residual_u, residual_p=residual_p,
                           tangent_uu=tangent_uu, material_uu=material_uu,
                           geometric_uu=geometric_uu, coupling_up=coupling_up,
                           pressure_pp=pressure_pp, material_action=material_action,
                           coupling_action_u=coupling_action_u, coupling_action_p=coupling_action_p,
                           pressure_action=pressure_action)


def mass_form(rho: float, axisymmetric: bool) -> BilinearForm:
    """Consistent mass ``∫ rho u·v w dX`` (kg per unit width, or per radian)."""

    @BilinearForm
    def mass(u, v, w):
        u, v = np.asarray(u), np.asarray(v)
        return rho * (u[0] * v[0] + u[1] * v[1]) * weight(w.x, axisymmetric)

    return mass


def body_force_form(axisymmetric: bool) -> LinearForm:
    """Dead body load ``∫ b·v w dX``; pass ``b`` = (bx, by) force per volume, N/m^3."""

    @LinearForm
    def body(v, w):
        v = np.asarray(v)
        return (w["bx"] * v[0] + w["by"] * v[1]) * weight(w.x, axisymmetric)

    return body


def traction_form(axisymmetric: bool) -> LinearForm:
    """Dead surface load ``∫ t·v w dA`` on a facet basis; ``t`` = (tx, ty), N/m^2."""

    @LinearForm
    def traction(v, w):
        v = np.asarray(v)
        return (w["tx"] * v[0] + w["ty"] * v[1]) * weight(w.x, axisymmetric)

    return traction
