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

Body forces (drag, lift) come from the volume-integral (Babuska-Miller)
method: the force the fluid exerts on a body is minus the momentum residual
tested with a velocity field equal to the unit direction on the body and
zero on the other Dirichlet boundaries (:func:`body_force`).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from skfem import BilinearForm, LinearForm
from skfem.helpers import det, dot, grad, inv, trace

__all__ = ["FluidProperties", "jacobian_forms", "residual_forms", "ale_geometry",
           "SteadyResult", "solve_steady", "body_force", "parabolic_inflow"]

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


def _tr(A):
    return np.einsum("ii...->...", A)


def ale_geometry(w):
    """F^-1 and J at the quadrature points from the mesh displacement ``w['um']``.

    Returns
    -------
    Finv : (2, 2, nel, nq) ndarray
    J : (nel, nq) ndarray
    """
    gu = grad(w["um"])
    F = gu + np.eye(2)[:, :, None, None]
    return inv(F), det(F)


def jacobian_forms(props: FluidProperties, dt: float | None, theta: float = 1.0):
    """Bilinear forms of the Newton matrix (mesh map frozen).

    Fields expected in ``w``: ``um`` (mesh displacement), ``vth`` (v_theta),
    ``wm`` (mesh velocity).

    Returns
    -------
    a_vv, b_pv : BilinearForm
        Momentum-velocity block and pressure (trial) - velocity (test) block;
        the continuity block is ``b_pv.T``.
    """
    rho, mu, gam = props.rho, props.mu, props.grad_div
    th = 1.0 if dt is None else theta

    @BilinearForm
    def a_vv(du, phi, w):
        Finv, J = ale_geometry(w)
        gdu, gphi = _mm(grad(du), Finv), _mm(grad(phi), Finv)
        gv = _mm(grad(w["vth"]), Finv)
        c = w["vth"] - w["wm"]
        conv = np.einsum("ij...,j...->i...", gdu, c) + np.einsum("ij...,j...->i...", gv, du)
        out = th * rho * dot(conv, phi) + th * mu * np.einsum("ij...,ij...->...", gdu + np.swapaxes(gdu, 0, 1), gphi)
        if dt is not None:
            out = out + rho / dt * dot(du, phi)
        if gam:
            out = out + gam * _tr(gdu) * _tr(gphi)
        return J * out

    @BilinearForm
    def b_pv(p, phi, w):
        Finv, J = ale_geometry(w)
        return -J * p * _tr(_mm(grad(phi), Finv))

    return a_vv, b_pv


def residual_forms(props: FluidProperties, dt: float | None, theta: float = 1.0):
    """Linear forms of the residual.

    Fields expected in ``w``: ``um``, ``wm``, ``v`` (new velocity), ``vth``
    (theta-weighted velocity, = v when steady), ``vo`` (old velocity; ignored
    when steady), ``p`` (pressure).

    Returns
    -------
    r_v, r_p : LinearForm
        Momentum residual (velocity test functions), continuity residual.
    """
    rho, mu, gam = props.rho, props.mu, props.grad_div
    th = 1.0 if dt is None else theta

    @LinearForm
    def r_v(phi, w):
        Finv, J = ale_geometry(w)
        v, vth = w["v"], w["vth"]
        gv = _mm(grad(vth), Finv)
        gphi = _mm(grad(phi), Finv)
        conv = np.einsum("ij...,j...->i...", gv, vth - w["wm"])
        out = rho * dot(conv, phi) + mu * np.einsum("ij...,ij...->...", gv + np.swapaxes(gv, 0, 1), gphi)
        out = out - w["p"] * _tr(gphi)
        if dt is not None:
            out = out + rho / dt * dot(v - w["vo"], phi)
        if gam:
            out = out + gam * _tr(_mm(grad(v), Finv)) * _tr(gphi)
        return J * out

    @LinearForm
    def r_p(q, w):
        Finv, J = ale_geometry(w)
        return -J * q * _tr(_mm(grad(w["v"]), Finv))

    return r_v, r_p


def parabolic_inflow(y: np.ndarray, height: float, peak: float) -> np.ndarray:
    """Channel inflow profile u(y) = 4 peak y (H - y) / H^2, m/s."""
    return 4.0 * peak * y * (height - y) / height ** 2


@dataclass(frozen=True)
class SteadyResult:
    """Steady Navier-Stokes solution.

    Attributes
    ----------
    v : (nv,) ndarray, m/s        velocity dofs (P2 vector basis ``basis_v``)
    p : (np,) ndarray, Pa         pressure dofs (P1 basis ``basis_p``)
    basis_v, basis_p : skfem.Basis
    iterations : int
    residual_norms : tuple of float
    """

    v: np.ndarray
    p: np.ndarray
    basis_v: object
    basis_p: object
    iterations: int
    residual_norms: tuple


def _zero_fields(basis_v, nv):
    z = basis_v.interpolate(np.zeros(nv))
    return dict(um=z, wm=z, vo=z)


def solve_steady(mesh, props: FluidProperties, dirichlet: dict, tol: float = 1e-10,
                 maxiter: int = 25) -> SteadyResult:
    """Steady Navier-Stokes by Newton's method, Taylor-Hood P2/P1.

    Parameters
    ----------
    mesh : skfem.MeshTri (with named boundaries)
    props : FluidProperties
    dirichlet : dict of boundary name -> callable ``f(x, y) -> (2, n) ndarray`` (m/s)
        Velocity on each Dirichlet boundary; the others are traction-free.
    tol : float
        Stop when the residual norm falls below ``tol`` times its first value.

    Raises
    ------
    ConvergenceError
        Newton did not converge in ``maxiter`` iterations.
    """
    from scipy.sparse import bmat
    from scipy.sparse.linalg import splu
    from skfem import Basis, ElementTriP1, ElementTriP2, ElementVector

    from ..errors import ConvergenceError

    bv = Basis(mesh, ElementVector(ElementTriP2()))
    bp = Basis(mesh, ElementTriP1(), quadrature=bv.quadrature)
    nv, npr = bv.N, bp.N
    v = np.zeros(nv)
    fixed = []
    for name, fun in dirichlet.items():
        ix = bv.get_dofs(name).all()
        xy = bv.doflocs[:, ix]
        vals = np.asarray(fun(xy[0], xy[1]), dtype=float)
        comp = np.arange(nv) % 2  # ElementVector interleaves components
        v[ix] = vals[comp[ix], np.arange(len(ix))]
        fixed.append(ix)
    fixed = np.unique(np.concatenate(fixed))
    free = np.setdiff1d(np.arange(nv + npr), fixed)
    p = np.zeros(npr)
    a_vv, b_pv = jacobian_forms(props, None)
    r_v, r_p = residual_forms(props, None)
    norms = []
    for it in range(maxiter):
        base = _zero_fields(bv, nv)
        fv = dict(base, vth=bv.interpolate(v), v=bv.interpolate(v), p=bp.interpolate(p))
        R = np.concatenate([r_v.assemble(bv, **fv), r_p.assemble(bp, v=fv["v"], um=base["um"])])
        norms.append(float(np.linalg.norm(R[free])))
        log.info("steady NS: iteration %d, residual %.3e", it, norms[-1])
        if norms[-1] <= tol * max(norms[0], 1e-300) or norms[-1] < 1e-14:
            return SteadyResult(v, p, bv, bp, it, tuple(norms))
        A = a_vv.assemble(bv, **fv)
        B = b_pv.assemble(bp, bv, **base)
        K = bmat([[A, B], [B.T, None]], format="csc")
        dx = np.zeros(nv + npr)
        dx[free] = splu(K[free][:, free].tocsc()).solve(-R[free])
        v += dx[:nv]
        p += dx[nv:]
    raise ConvergenceError(f"steady Navier-Stokes did not converge in {maxiter} Newton iterations "
                           f"(residual {norms[-1]:.2e})")


def body_force(result: SteadyResult, props: FluidProperties, boundary: str) -> np.ndarray:
    """Force of the fluid on the body bounded by ``boundary`` (N per unit depth).

    Volume-integral method: F_k = -R_v(v, p; phi_k), phi_k = e_k on the body's
    boundary dofs and 0 on all other dofs.

    Returns
    -------
    force : (2,) ndarray, N/m
    """
    bv, bp = result.basis_v, result.basis_p
    base = _zero_fields(bv, bv.N)
    r_v, _ = residual_forms(props, None)
    vf = bv.interpolate(result.v)
    R = r_v.assemble(bv, **dict(base, v=vf, vth=vf, p=bp.interpolate(result.p)))
    ix = bv.get_dofs(boundary).all()
    comp = ix % 2
    return np.array([-R[ix[comp == k]].sum() for k in (0, 1)])
