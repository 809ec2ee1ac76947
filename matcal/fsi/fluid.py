"""Incompressible Navier-Stokes, Taylor-Hood P2/P1, on a fixed or moving mesh.

The forms are written in the *reference* configuration of an arbitrary
Lagrangian-Eulerian (ALE) map x = X + u_m(X): with F = I + grad u_m and
J = det F, spatial gradients are ``grad(v) F^-1`` and every integral carries
the weight J.  A fixed mesh is the special case u_m = 0 (F = I, J = 1), so the
same forms serve DFG 2D-1 and the FSI cases.

Momentum (one-leg theta scheme, v_th = theta v + (1 - theta) v_old,
c = v_th - w the velocity relative to the mesh velocity w):

    rho J (v - v_old)/dt . phi + rho J (grad_x v_th c) . phi
      + 2 mu J sym(grad_x v_th) : grad_x phi - J p div_x phi
      + gamma J div_x v div_x phi  = 0
    -q J div_x v = 0

``gamma`` is an optional grad-div stabilisation (0 for the benchmarks).
Steady problems use ``dt = None`` (no time derivative, theta = 1).

Axisymmetric forms (``axisymmetric=True``): the mesh coordinates are
x = r >= 0 (radial) and y = z (axial), there is no swirl, and every integral
is per radian, dV = r dr dz with r the *current* radius X_r + u_m,r. The
cylindrical operators add the hoop terms to the planar ones:

    div v = dv_r/dr + v_r/r + dv_z/dz
    2 mu (eps(v) : eps(phi) + v_r phi_r / r^2)      (viscous)
    -p (div phi incl. phi_r / r)                    (pressure)

The convective term (grad v) c has no extra term without swirl. On the axis
r = 0 only the radial velocity is held at 0 (``symmetry`` boundaries).

Body forces (drag, lift) come from the volume-integral (Babuska-Miller)
method: the force the fluid exerts on a body is minus the momentum residual
tested with a velocity field equal to the unit direction on the body and
zero on the other Dirichlet boundaries (:func:`matcal.fsi.steady.body_force`;
the steady solver lives in :mod:`matcal.fsi.steady` and its names are also
importable from here).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from skfem import BilinearForm, LinearForm
from skfem.helpers import det, dot, grad, inv

__all__ = ["FluidProperties", "jacobian_forms", "residual_forms", "shape_forms", "shape_fields", "ale_geometry",
           "point_fields", "Interpolator",
           "parabolic_inflow", "radial_dofs"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FluidProperties:
    """Newtonian fluid.

    Attributes
    ----------
    rho : float, kg/m^3
    nu : float, m^2/s (kinematic viscosity)
    grad_div : float, kg/(m s)
        Grad-div stabilisation coefficient (0 = none).
    """

    rho: float = 1000.0
    nu: float = 1e-6
    grad_div: float = 0.0

    @property
    def mu(self) -> float:
        return self.rho * self.nu


def _mm(A, B):
    """Matrix-matrix product of (2, 2, ...) fields."""
    return np.einsum("ik...,kj...->ij...", A, B)


def _mv(A, x):
    return np.einsum("ij...,j...->i...", A, x)


def _tr(A):
    return A[0, 0] + A[1, 1]


def _ddot(A, B):
    return np.einsum("ij...,ij...->...", A, B)


class _Memo:
    """Per-basis-function tensors, reused while one assembly runs.

    scikit-fem calls a bilinear form once per (trial, test) pair with the same
    basis-function objects, so ``grad(phi) F^-1`` is computed once per function.
    """

    def __init__(self):
        self._w, self._store = None, {}

    def __call__(self, field, w, compute):
        if w is not self._w:
            self._w, self._store = w, {}
        hit = self._store.get(id(field))
        if hit is None or hit[0] is not field:
            hit = (field, compute(field, w))
            self._store[id(field)] = hit
        return hit[1]


def ale_geometry(grad_um: np.ndarray):
    """F^-1 and J at the quadrature points from the mesh-displacement gradient.

    Parameters
    ----------
    grad_um : (2, 2, nel, nq) ndarray

    Returns
    -------
    Finv : (2, 2, nel, nq) ndarray
    J : (nel, nq) ndarray
    """
    F = grad_um + np.eye(2)[:, :, None, None]
    return inv(F), det(F)


class Interpolator:
    """Sparse operators from dofs to quadrature-point values and gradients.

    Equivalent to ``basis.interpolate(x)`` for a vector basis but built once,
    so an interpolation is six sparse mat-vecs.

    Parameters
    ----------
    basis : skfem.Basis (ElementVector, 2D)
    """

    def __init__(self, basis):
        from scipy.sparse import csr_matrix

        nel, nq = basis.nelems, basis.X.shape[-1]
        dofs = basis.element_dofs  # (nloc, nel)
        rows = np.broadcast_to(np.arange(nel * nq).reshape(nel, nq)[None], (dofs.shape[0], nel, nq))
        cols = np.broadcast_to(dofs[:, :, None], rows.shape)
        shape = (nel * nq, basis.N)

        def op(get):
            data = np.stack([get(basis.basis[i][0]) for i in range(dofs.shape[0])])
            return csr_matrix((data.ravel(), (rows.ravel(), cols.ravel())), shape=shape)

        self.shape = (nel, nq)
        self.x = np.asarray(basis.global_coordinates())  # (2, nel, nq) reference positions
        self.val = [op(lambda f, c=c: np.asarray(f)[c]) for c in range(2)]
        self.grad = [[op(lambda f, c=c, d=d: f.grad[c, d]) for d in range(2)] for c in range(2)]

    def value(self, x: np.ndarray) -> np.ndarray:
        """(2, nel, nq) values of the dof vector ``x``."""
        return np.stack([(A @ x).reshape(self.shape) for A in self.val])

    def gradient(self, x: np.ndarray) -> np.ndarray:
        """(2, 2, nel, nq) gradients of the dof vector ``x``."""
        return np.stack([np.stack([(A @ x).reshape(self.shape) for A in row]) for row in self.grad])


def point_fields(basis_v, um, wm, v, vo, vth, interp: "Interpolator | None" = None,
                 axisymmetric: bool = False, old: tuple | None = None) -> dict:
    """Quadrature-point fields of one fluid state, computed once per assembly.

    Parameters
    ----------
    basis_v : skfem.Basis (P2 vector, fluid elements)
    um, wm, v, vo, vth : (N,) ndarray
        Mesh displacement (m), mesh velocity (m/s), new, old and
        theta-weighted velocity (m/s).
    interp : Interpolator, optional
        Prebuilt operators of ``basis_v`` (built here when missing).
    axisymmetric : bool
        Also return the current radius ``r`` (nel, nq), m, ``Jr = J r`` and the
        hoop rate ``hvth = vth_r / r`` (1/s); ``divv`` then includes ``v_r / r``.
    old : (theta, (2, nel, nq), (2, 2, nel, nq)) or None
        The value and reference gradient of ``vo`` (``interp.value(vo)``,
        ``interp.gradient(vo)``) kept over a time step, with ``vth = theta v +
        (1 - theta) vo``: grad vth is then combined from those of v and vo
        (two interpolations less per call; equal to round-off).

    Returns
    -------
    dict of ndarrays: ``Finv`` (2, 2, nel, nq), ``J``, ``c = vth - wm``,
    ``gvth = grad_x vth``, ``v``, ``vo``, ``divv = div_x v``
    (+ ``r``, ``Jr``, ``hvth`` when axisymmetric).
    """
    ip = Interpolator(basis_v) if interp is None else interp
    Finv, J = ale_geometry(ip.gradient(um))
    gv = ip.gradient(v)
    if old is None:
        gvth, val_vo = ip.gradient(vth), ip.value(vo)
    else:
        th, val_vo, gvo = old
        gvth = th * gv + (1.0 - th) * gvo
    out = dict(Finv=Finv, J=J, c=ip.value(vth - wm), gvth=_mm(gvth, Finv),
               v=ip.value(v), vo=val_vo, divv=_tr(_mm(gv, Finv)))
    if axisymmetric:
        r = ip.x[0] + (ip.val[0] @ um).reshape(ip.shape)
        out["r"], out["Jr"] = r, J * r
        out["hvth"] = (ip.val[0] @ vth).reshape(ip.shape) / r
        out["divv"] = out["divv"] + out["v"][0] / r
    return out


def jacobian_forms(props: FluidProperties, dt: float | None, theta: float = 1.0, axisymmetric: bool = False):
    """Bilinear forms of the Newton matrix (mesh map frozen).

    The forms read the fields of :func:`point_fields` (``Finv, J, c, gvth``,
    and ``r, Jr`` when ``axisymmetric``: the hoop terms are added and every
    integral carries the weight J r, per radian).

    Returns
    -------
    a_vv, b_pv : BilinearForm
        Momentum-velocity block and pressure (trial) - velocity (test) block;
        the continuity block is ``b_pv.T``.
    """
    if axisymmetric:
        return _axi_jacobian_forms(props, dt, theta)
    rho, mu, gam = props.rho, props.mu, props.grad_div
    th = 1.0 if dt is None else theta
    memo = _Memo()

    def gx(phi, w):
        return _mm(grad(phi), np.asarray(w["Finv"]))

    @BilinearForm
    def a_vv(du, phi, w):
        gdu, gphi = memo(du, w, gx), memo(phi, w, gx)
        conv = _mv(gdu, np.asarray(w["c"])) + _mv(np.asarray(w["gvth"]), np.asarray(du))
        out = th * rho * dot(conv, phi) + th * mu * _ddot(gdu + np.swapaxes(gdu, 0, 1), gphi)
        if dt is not None:
            out = out + rho / dt * dot(du, phi)
        if gam:
            out = out + gam * _tr(gdu) * _tr(gphi)
        return np.asarray(w["J"]) * out

    @BilinearForm
    def b_pv(p, phi, w):
        return -np.asarray(w["J"]) * p * _tr(gx(phi, w))

    return a_vv, b_pv


def _axi_jacobian_forms(props: FluidProperties, dt: float | None, theta: float):
    """Axisymmetric (r-weighted, hoop terms) version of :func:`jacobian_forms`."""
    rho, mu, gam = props.rho, props.mu, props.grad_div
    th = 1.0 if dt is None else theta
    memo, memo_h = _Memo(), _Memo()

    def gx(phi, w):
        return _mm(grad(phi), np.asarray(w["Finv"]))

    def hoop(phi, w):
        return np.asarray(phi)[0] / np.asarray(w["r"])

    @BilinearForm
    def a_vv(du, phi, w):
        gdu, gphi = memo(du, w, gx), memo(phi, w, gx)
        hdu, hphi = memo_h(du, w, hoop), memo_h(phi, w, hoop)
        conv = _mv(gdu, np.asarray(w["c"])) + _mv(np.asarray(w["gvth"]), np.asarray(du))
        out = th * rho * dot(conv, phi) + th * mu * (_ddot(gdu + np.swapaxes(gdu, 0, 1), gphi) + 2.0 * hdu * hphi)
        if dt is not None:
            out = out + rho / dt * dot(du, phi)
        if gam:
            out = out + gam * (_tr(gdu) + hdu) * (_tr(gphi) + hphi)
        return np.asarray(w["Jr"]) * out

    @BilinearForm
    def b_pv(p, phi, w):
        return -np.asarray(w["Jr"]) * p * (_tr(gx(phi, w)) + np.asarray(phi)[0] / np.asarray(w["r"]))

    return a_vv, b_pv


def residual_forms(props: FluidProperties, dt: float | None, theta: float = 1.0, axisymmetric: bool = False):
    """Linear forms of the residual.

    The forms read the fields of :func:`point_fields` and ``p`` (pressure
    values); with ``axisymmetric`` also ``r`` and ``hvth`` (the hoop terms are
    added and every integral carries the weight J r, per radian).

    Returns
    -------
    r_v, r_p : LinearForm
        Momentum residual (velocity test functions), continuity residual.
    """
    rho, mu, gam = props.rho, props.mu, props.grad_div
    axi = axisymmetric

    @LinearForm
    def r_v(phi, w):
        J, gv = np.asarray(w["J"]), np.asarray(w["gvth"])
        gphi = _mm(grad(phi), np.asarray(w["Finv"]))
        divphi = _tr(gphi)
        out = rho * dot(_mv(gv, np.asarray(w["c"])), phi) + mu * _ddot(gv + np.swapaxes(gv, 0, 1), gphi)
        if axi:
            r = np.asarray(w["r"])
            hphi = np.asarray(phi)[0] / r
            divphi = divphi + hphi
            out = out + 2.0 * mu * np.asarray(w["hvth"]) * hphi
            J = J * r
        out = out - np.asarray(w["p"]) * divphi
        if dt is not None:
            out = out + rho / dt * dot(np.asarray(w["v"]) - np.asarray(w["vo"]), phi)
        if gam:
            out = out + gam * np.asarray(w["divv"]) * divphi
        return J * out

    @LinearForm
    def r_p(q, w):
        J = np.asarray(w["J"]) * (np.asarray(w["r"]) if axi else 1.0)
        return -J * q * np.asarray(w["divv"])

    return r_v, r_p


def shape_forms(props: FluidProperties, dt: float | None, theta: float = 1.0, axisymmetric: bool = False):
    """Derivative of the residual forms with respect to the mesh displacement u_m.

    With D = grad(du) F^-1: dJ = J tr D, d(grad_x g) = -grad_x g D,
    d(div_x g) = -tr(grad_x g D), the mesh velocity w = (u_m - u_m,old)/dt
    changes by du/dt, and in axisymmetry the current radius by du_r. The forms
    read the fields of :func:`point_fields` plus ``p`` and ``gv = grad_x v``
    (the new velocity; :func:`shape_fields` adds it).

    Returns
    -------
    s_v, s_p : BilinearForm
        Trial du (mesh displacement, vector P2), test phi (momentum rows) or
        q (continuity rows).
    """
    rho, mu, gam = props.rho, props.mu, props.grad_div
    memo, memo_d = _Memo(), _Memo()
    axi = axisymmetric

    def gx(phi, w):
        return _mm(grad(phi), np.asarray(w["Finv"]))

    def sym2(A):
        return A + np.swapaxes(A, 0, 1)

    @BilinearForm
    def s_v(du, phi, w):
        D, gphi = memo_d(du, w, gx), memo(phi, w, gx)
        gv, c, pr = np.asarray(w["gvth"]), np.asarray(w["c"]), np.asarray(w["p"])
        trD, phi_ = _tr(D), np.asarray(phi)
        divphi = _tr(gphi)
        dgv, dgphi = -_mm(gv, D), -_mm(gphi, D)
        ddivphi = _tr(dgphi)
        out = rho * dot(_mv(gv, c), phi) + mu * _ddot(sym2(gv), gphi)  # the integrand, for dJ
        d_out = rho * dot(_mv(dgv, c), phi) + mu * (_ddot(sym2(dgv), gphi) + _ddot(sym2(gv), dgphi))
        if dt is not None:  # the mesh velocity (u_m - u_m,old)/dt moves with u_m
            out = out + rho / dt * dot(np.asarray(w["v"]) - np.asarray(w["vo"]), phi)
            d_out = d_out - rho / dt * dot(_mv(gv, np.asarray(du)), phi)
        divv, ddivv = np.asarray(w["divv"]), -_tr(_mm(np.asarray(w["gv"]), D))
        if axi:
            r, ur = np.asarray(w["r"]), np.asarray(du)[0]
            hphi, hv = phi_[0] / r, np.asarray(w["hvth"])
            dhphi, dhv = -hphi * ur / r, -hv * ur / r
            out = out + 2 * mu * hv * hphi
            d_out = d_out + 2 * mu * (dhv * hphi + hv * dhphi)
            divphi, ddivphi = divphi + hphi, ddivphi + dhphi
            ddivv = ddivv - np.asarray(w["v"])[0] * ur / r ** 2
        out = out - pr * divphi
        d_out = d_out - pr * ddivphi
        if gam:
            out = out + gam * divv * divphi
            d_out = d_out + gam * (ddivv * divphi + divv * ddivphi)
        J = np.asarray(w["J"])
        if axi:
            return J * (r * (trD * out + d_out) + ur * out)
        return J * (trD * out + d_out)

    @BilinearForm
    def s_p(du, q, w):
        D = memo_d(du, w, gx)
        divv, ddivv = np.asarray(w["divv"]), -_tr(_mm(np.asarray(w["gv"]), D))
        J = np.asarray(w["J"])
        if axi:
            r, ur = np.asarray(w["r"]), np.asarray(du)[0]
            ddivv = ddivv - np.asarray(w["v"])[0] * ur / r ** 2
            return -q * J * (r * (_tr(D) * divv + ddivv) + ur * divv)
        return -q * J * (_tr(D) * divv + ddivv)

    return s_v, s_p


def shape_fields(fields: dict, v: np.ndarray, interp: Interpolator) -> dict:
    """:func:`point_fields` plus ``gv = grad_x v`` (new velocity), for :func:`shape_forms`."""
    return dict(fields, gv=_mm(interp.gradient(v), fields["Finv"]))


def parabolic_inflow(y: np.ndarray, height: float, peak: float) -> np.ndarray:
    """Channel inflow profile u(y) = 4 peak y (H - y) / H^2, m/s."""
    return 4.0 * peak * y * (height - y) / height ** 2


def radial_dofs(basis, boundaries) -> np.ndarray:
    """Radial (x-component) velocity dofs of the named boundaries, sorted.

    Parameters
    ----------
    basis : skfem.Basis (ElementVector, components interleaved)
    boundaries : iterable of str
    """
    ix = [basis.get_dofs(name).all() for name in boundaries]
    ix = np.unique(np.concatenate(ix)) if ix else np.zeros(0, dtype=np.int64)
    return ix[ix % 2 == 0]


def __getattr__(name):
    """The steady solver lives in :mod:`matcal.fsi.steady`; its names stay importable from here."""
    if name in ("SteadyResult", "solve_steady", "body_force"):
        from . import steady

        return getattr(steady, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
