"""Mixed u–p solid rows of the monolithic FSI: a solid-only P1 pressure per region.

The monolithic P1 fluid pressure is continuous across the fluid–solid
interface, while the fluid pressure and the solid's volumetric multiplier
jump there, so the mixed solid cannot share it. Each solid region gets its
own P1 multiplier ``p`` (per unit E, :mod:`matcal.solid.materials`), one dof
per vertex of the region's elements, numbered locally (``vertices`` maps a
local dof to its mesh vertex). Interface vertices thus carry a fluid
pressure dof *and* a solid pressure dof of every region they touch.

Rows of one region (``u_th = u_old + theta dt v_th``, matcal.solid's
``make_forms(law, axisymmetric, mixed=True)`` unchanged, scaled by E):

* velocity rows ``M (v - v_old)/dt + E r_u(u_th, p) + C v_th - f_g``
* pressure rows ``E r_p(u_th, p) = E ∫ (g(u_th) - p/lam) q w dX``

The multiplier is an algebraic unknown *at the theta point*: it is the
multiplier of the constraint evaluated at ``u_th``, so the scheme is the
displacement scheme of the pressure-condensed energy (no pressure history,
no algebraic oscillation of an extrapolated pressure).

Damping acts through the pressure-condensed material tangent
``S = K_uu - K_up K_pp^-1 K_pu`` (as in :mod:`matcal.solid.transient`),
kept sparse by an auxiliary rate multiplier ``q_d`` per damped region:
``beta E (K_uu v_th + K_up q_d)`` in the velocity rows and
``beta E (K_pu v_th + K_pp q_d) = 0`` as its own rows, which eliminates to
``beta E S v_th`` exactly.

Newton blocks (``d u_th / d v = theta^2 dt``, ``d v_th / d v = theta``)::

    vv: M/dt + theta^2 dt E K_T + theta (alpha M + beta E K_uu)
    vp: E K_up           pv: theta^2 dt E K_pu      pp: E K_pp
    vq: beta E K_up      qv: theta beta E K_pu      qq: beta E K_pp
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from skfem import Basis, ElementTriP1

__all__ = ["PressureBlock", "pressure_blocks", "mixed_region_terms"]


@dataclass(frozen=True)
class PressureBlock:
    """Solid-only P1 pressure unknowns of one solid region.

    Attributes
    ----------
    name : str                 solid subdomain name
    basis : skfem.Basis        P1 on the region's elements, the region's quadrature (global vertex numbering)
    vertices : (m,) ndarray    mesh vertex of each local pressure dof
    offset : int               first index of the multiplier ``p`` in the solid-pressure vector
    rate_offset : int          first index of the damping rate multiplier, -1 if the region is undamped
    """

    name: str
    basis: object
    vertices: np.ndarray
    offset: int
    rate_offset: int

    @property
    def n(self) -> int:
        """Pressure dofs of the region (m)."""
        return len(self.vertices)


def pressure_blocks(mesh, regions) -> tuple:
    """One :class:`PressureBlock` per solid region, laid out one after the other.

    Parameters
    ----------
    mesh : skfem.MeshTri
    regions : sequence of matcal.fsi.coupling.SolidRegion

    Returns
    -------
    tuple of PressureBlock; the total length of the solid-pressure vector is
    ``sum(b.n * (2 if b.rate_offset >= 0 else 1))``.
    """
    out, k = [], 0
    for reg in regions:
        pb = Basis(mesh, ElementTriP1(), elements=reg.basis.tind, quadrature=reg.basis.quadrature)
        verts = np.unique(pb.element_dofs)
        damped = bool(reg.beta)
        out.append(PressureBlock(reg.name, pb, verts, k, k + len(verts) if damped else -1))
        k += len(verts) * (2 if damped else 1)
    return tuple(out)


def _restrict(blk: PressureBlock, K):
    """Columns of a (rows, n_vertices) matrix at the region's vertices."""
    return K.tocsc()[:, blk.vertices]


def mixed_region_terms(reg, blk: PressureBlock, v, vo, vth, uth, ps, dt: float, theta: float,
                       axisymmetric: bool, jac: bool):
    """Residual and Newton blocks of one mixed solid region.

    Parameters
    ----------
    reg : SolidRegion        with ``forms = make_forms(law, axisymmetric, mixed=True)``
    blk : PressureBlock
    v, vo, vth, uth : (nv,) ndarray
        New / old / theta-point velocity (m/s) and theta-point displacement (m).
    ps : (n_ps,) ndarray
        All solid-pressure unknowns (this region's at ``blk.offset`` / ``blk.rate_offset``).

    Returns
    -------
    r_v : (nv,) ndarray, N        velocity rows
    r_p : (n_ps,) ndarray         this region's pressure rows (zero elsewhere)
    blocks : tuple or None        ``(A_vv (nv, nv), A_vp (nv, n_ps), A_pv (n_ps, nv), A_pp (n_ps, n_ps))``
    """
    from ..solid.forms import point_fields as solid_fields

    n_ps, E, m = len(ps), reg.props.E, blk.n
    p_vert = np.zeros(blk.basis.N)
    p_vert[blk.vertices] = ps[blk.offset: blk.offset + m]
    fl = solid_fields(reg.law, reg.basis.interpolate(uth), np.asarray(blk.basis.interpolate(p_vert)),
                      reg.X, axisymmetric, True)
    kw = {k: a for k, a in fl.items() if isinstance(a, np.ndarray) and a.ndim >= 2}
    f = reg.forms
    r_v = reg.mass @ ((v - vo) / dt) + E * f.residual_u.assemble(reg.basis, **kw) - reg.gravity_load
    r_p = np.zeros(n_ps)
    r_p[blk.offset: blk.offset + m] = E * f.residual_p.assemble(blk.basis, **kw)[blk.vertices]
    if reg.alpha:
        r_v += reg.alpha * (reg.mass @ vth)
    damped = blk.rate_offset >= 0
    if damped:  # beta E (K_uu v_th + K_up q_d) and beta E (K_pu v_th + K_pp q_d), as the matrices' actions
        q_vert = np.zeros(blk.basis.N)
        q_vert[blk.vertices] = ps[blk.rate_offset: blk.rate_offset + m]
        qd, du = np.asarray(blk.basis.interpolate(q_vert)), reg.basis.interpolate(vth)
        r_v += reg.beta * E * (f.material_action.assemble(reg.basis, du=du, **kw)
                               + f.coupling_action_u.assemble(reg.basis, q=qd, **kw))
        r_q = f.coupling_action_p.assemble(blk.basis, du=du, **kw) + f.pressure_action.assemble(blk.basis, q=qd, **kw)
        r_p[blk.rate_offset: blk.rate_offset + m] = reg.beta * E * r_q[blk.vertices]
    if not jac:
        return r_v, r_p, None
    Kup = _restrict(blk, f.coupling_up.assemble(blk.basis, reg.basis, **kw))          # (nv, m)
    Kpp = f.pressure_pp.assemble(blk.basis, **kw).tocsc()[blk.vertices][:, blk.vertices]
    Kuu = f.material_uu.assemble(reg.basis, **kw) if damped else None
    Kt = f.tangent_uu.assemble(reg.basis, **kw)
    th = theta
    A_vv = reg.mass / dt + (th * th * dt * E) * Kt + (th * reg.alpha) * reg.mass
    cols = [(blk.offset, E * Kup, th * th * dt * E * Kup.T, E * Kpp)]
    if damped:
        A_vv = A_vv + (th * reg.beta * E) * Kuu
        b = reg.beta * E
        cols.append((blk.rate_offset, b * Kup, th * b * Kup.T, b * Kpp))
    return r_v, r_p, (A_vv,) + _embed(cols, len(v), n_ps, m)


def _embed(cols, nv: int, n_ps: int, m: int):
    """Place (offset, K_vp, K_pv, K_pp) sub-blocks of width m into (nv, n_ps), (n_ps, nv), (n_ps, n_ps)."""
    A_vp = sp.csr_matrix((nv, n_ps))
    A_pv = sp.csr_matrix((n_ps, nv))
    A_pp = sp.csr_matrix((n_ps, n_ps))
    for off, Kvp, Kpv, Kpp in cols:
        P = sp.csr_matrix((np.ones(m), (np.arange(m), off + np.arange(m))), shape=(m, n_ps))  # local -> global
        A_vp = A_vp + sp.csr_matrix(Kvp) @ P
        A_pv = A_pv + P.T @ sp.csr_matrix(Kpv)
        A_pp = A_pp + P.T @ sp.csr_matrix(Kpp) @ P
    return A_vp.tocsr(), A_pv.tocsr(), A_pp.tocsr()
