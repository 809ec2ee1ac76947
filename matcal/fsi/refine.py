"""Transfer of a converged FSI state onto another mesh of the same domain (mesh refinement).

A periodic state that took seconds of simulated start-up on one mesh is
continued on a finer (or coarser) mesh of the same reference geometry
instead of starting again from rest:

* the solid displacement and velocity are evaluated at the new solid dofs
  in the **reference** configuration, among the old solid elements (P2 on
  P2: exact where the new dof lies in an old element);
* the prescribed dofs take the motions' values at the state's time;
* the fluid mesh displacement is the new solver's own elastic extension
  of the solid and boundary displacements (so the first step sees no mesh
  jump, only the motion of the step);
* the fluid velocity (P2) and pressure (P1) are the L2 projections, at the
  new quadrature points placed in the **current** configuration, of the old
  fields there (:mod:`matcal.fsi.remesh`'s transfer), the velocity with the
  solid and prescribed dofs held.

:class:`TransferReport` gives the fluid mass, momentum and kinetic energy
before and after: the mass changes by the difference of the two polygons
approximating curved boundaries, the kinetic energy by what the old mesh
resolves differently.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .coupling import MonolithicFSI
from .remesh import _old_values, _project, locate, probes_at

__all__ = ["TransferReport", "fluid_integrals", "transfer_state"]


@dataclass(frozen=True)
class TransferReport:
    """Fluid integrals of a state before and after :func:`transfer_state` (current configuration).

    Attributes
    ----------
    mass_error : float       |M1 - M0| / M0
    momentum_error : float   |P1 - P0| / (M0 max|v|), P the fluid momentum vector (2,)
    kinetic_error : float    |K1 - K0| / K0
    dofs_before, dofs_after : int   unknowns of the two solvers
    """

    mass_error: float
    momentum_error: float
    kinetic_error: float
    dofs_before: int
    dofs_after: int


def fluid_integrals(bvf, u: np.ndarray, v: np.ndarray, rho: float) -> tuple[float, np.ndarray, float]:
    """Fluid mass (kg/m), momentum (2,) (kg/s per m) and kinetic energy (J/m) on the curved current mesh.

    Parameters
    ----------
    bvf : skfem.Basis   P2 vector basis on the fluid elements (reference mesh)
    u, v : (N,) ndarray   mesh displacement (m) and velocity (m/s) on its dofs
    rho : float, kg/m^3

    Planar problems only (per unit depth).
    """
    um = bvf.interpolate(u)
    g = np.asarray(um.grad)
    J = (1 + g[0, 0]) * (1 + g[1, 1]) - g[0, 1] * g[1, 0]
    w = J * bvf.dx
    v = np.asarray(bvf.interpolate(v))
    return rho * w.sum(), rho * (v * w).sum(axis=(1, 2)), 0.5 * rho * ((v ** 2).sum(axis=0) * w).sum()


def _solid_values(old: MonolithicFSI, field: np.ndarray, X: np.ndarray, comp: np.ndarray) -> np.ndarray:
    """Old P2 vector ``field`` at reference points X (2, n), component ``comp`` (n,) of each."""
    solid_el = np.setdiff1d(np.arange(old.tmesh.mesh.nelements), old.tmesh.mesh.subdomains["fluid"])
    P = probes_at(old.bv, X, locate(old.tmesh.mesh, X, solid_el))
    vals = (P @ field).reshape(2, -1)
    return vals[comp, np.arange(X.shape[1])]


def transfer_state(old: MonolithicFSI, new: MonolithicFSI) -> tuple[dict, TransferReport]:
    """The state of ``old`` (at a converged step) on the mesh of ``new``, for :meth:`MonolithicFSI.restore`.

    Parameters
    ----------
    old, new : MonolithicFSI
        Planar solvers on meshes of the same reference domain with subdomain
        ``fluid`` (the rest solid), the same motions and solid; no free body,
        no mixed solid pressure.

    Returns
    -------
    state : dict
        Keys ``t``, ``v``, ``vo`` (= ``v``), ``p``, ``ps``, ``u`` sized for ``new``.
    report : TransferReport
    """
    for s in (old, new):
        if s.axisymmetric or s.nps or getattr(s, "_ib", None) is not None:
            raise InputError("state transfer supports planar solvers without a free body or mixed solid pressure")
        if not len(s.solid_dofs):
            raise InputError("state transfer needs a solid region in both meshes")
    t = float(old.t)
    sd = new.solid_dofs
    X = new.bv.doflocs[:, sd]
    u = np.zeros(new.nv)
    v = np.zeros(new.nv)
    u[sd] = _solid_values(old, old.u, X, sd % 2)
    v[sd] = _solid_values(old, old.v, X, sd % 2)
    new._prescribe(t, v, u)
    u = new.mesh_motion.extend(u)
    # fluid: old fields at the new quadrature points in the current configuration, L2-projected
    xq = np.asarray(new.bvf.global_coordinates()) + np.asarray(new.bvf.interpolate(u))
    vq = _old_values(old, old.v, xq.reshape(2, -1), True).reshape(xq.shape)
    held = np.union1d(sd, new.fixed[new.fixed < new.nv])
    v = _project(new.bvf, vq, held, v[held], False)
    xp = np.asarray(new.bpf.global_coordinates()) + np.asarray(new.bvf.interpolate(u))
    pq = _old_values(old, old.p, xp.reshape(2, -1), False).reshape(xp.shape[1:])
    p_fixed = new.fixed[new.fixed >= new.nv] - new.nv
    p = _project(new.bpf, pq, p_fixed, np.zeros(len(p_fixed)), False)
    state = dict(t=np.float64(t), v=v, vo=v.copy(), p=p, ps=np.zeros(0), u=u)
    rho = old.fluid.rho
    m0, q0, k0 = fluid_integrals(old.bvf, old.u, old.v, rho)
    m1, q1, k1 = fluid_integrals(new.bvf, u, v, rho)
    vmax = max(float(np.abs(old.v).max()), 1e-12)
    rep = TransferReport(abs(m1 - m0) / m0, float(np.hypot(*(q1 - q0))) / (vmax * m0),
                         abs(k1 - k0) / max(k0, 1e-300), old.n_dofs, new.n_dofs)
    return state, rep

