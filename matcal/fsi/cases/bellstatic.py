"""The bell's solid-only static solves: the rest shape under net weight, a static string pull.

Both solve the solid's equilibrium without water by Newton iterations over
load steps (:func:`solid_newton`), with the apex face and the string line
held; the fluid mesh follows the solid only in :func:`preload`, whose result
becomes the FSI's starting state.
"""
from __future__ import annotations

import logging

import numpy as np

from ...errors import ConvergenceError

__all__ = ["solid_newton", "held_free", "preload", "static_pull"]

log = logging.getLogger(__name__)


def solid_newton(fsi, u, free, lf, held=None, target=None, tol=1e-10, maxiter=30):
    """Newton iterations of the solid's static equilibrium at load fraction ``lf``.

    ``held`` dofs are moved to ``target`` (same length) in the first
    iteration through the tangent (a lifted Dirichlet increment), so a
    prescribed jump does not distort the elements next to it.
    """
    from scipy.sparse.linalg import spsolve
    from ...solid.forms import point_fields

    scale = max(float(np.abs(u).max()), 1e-6)
    for it in range(1, maxiter + 1):
        r, K = np.zeros(fsi.nv), None
        for reg in fsi.regions:
            fl = point_fields(reg.law, reg.basis.interpolate(u), None, reg.X, True, False)
            kw = {k: a for k, a in fl.items() if isinstance(a, np.ndarray) and a.ndim >= 2}
            r += reg.props.E * reg.forms.residual_u.assemble(reg.basis, **kw) - lf * reg.gravity_load
            Kr = reg.props.E * reg.forms.tangent_uu.assemble(reg.basis, **kw)
            K = Kr if K is None else K + Kr
        K = K.tocsr()
        rhs = -r[free]
        if held is not None:
            jump = target - u[held]
            rhs -= K[free][:, held] @ jump
            u[held] = target
        du = spsolve(K[free][:, free].tocsc(), rhs)
        u[free] += du
        scale = max(scale, float(np.abs(u).max()))
        log.debug("solid static lf=%.3f it=%d |r|=%.3e |du|=%.3e", lf, it, np.linalg.norm(rhs), np.abs(du).max())
        if np.abs(du).max() <= tol * scale + 1e-15:
            return u, it
    raise ConvergenceError(f"bell static solve did not converge at load fraction {lf:.2f}")


def held_free(fsi):
    held = np.concatenate(list(fsi.motion_dofs.values()) + [fsi.symmetry_dofs])
    return np.setdiff1d(fsi.solid_dofs, held)


def preload(fsi, steps: int = 3) -> dict:
    """Apply the net weight to the CAD shape: solid-only static solve, then the ALE extension.

    The apex and the string line are held; the result is written into
    ``fsi.u`` (solid displacement + fluid mesh), so the time stepping starts
    from this prestressed equilibrium.

    Returns
    -------
    dict with ``newton_iterations`` (per load step) and ``max_displacement_mm``.
    """
    free = held_free(fsi)
    u = np.zeros(fsi.nv)
    its = []
    for lf in np.linspace(1.0 / steps, 1.0, steps):
        u, it = solid_newton(fsi, u, free, lf)
        its.append(it)
    um, _ = fsi.mesh_motion.update(u, fsi.t)
    fsi.u = um
    return {"newton_iterations": its, "max_displacement_mm": 1e3 * float(np.abs(u[fsi.solid_dofs]).max())}


def static_pull(fsi, points: dict, string_mm, steps: int = 10) -> dict:
    """Solid-only static response (no water, net weight on) to a string displacement.

    Parameters
    ----------
    fsi : MonolithicFSI
        A built bell case (its state is not changed).
    points : dict of str -> int
        Named vertices to report (e.g. ``tmesh.points``).
    string_mm : (2,) array, mm
        (r, z) displacement of the attachment line, reached in ``steps`` increments.

    Returns
    -------
    dict name -> (2,) displacement in mm of each named vertex, relative to the
    rest shape (net weight only).
    """
    free = held_free(fsi)
    bc = fsi.motion_dofs
    sd = bc["string" if "string" in bc else "point:string"]
    u, _ = solid_newton(fsi, np.zeros(fsi.nv), free, 1.0)
    rest = u.copy()
    for f in np.linspace(1.0 / steps, 1.0, steps):
        target = 1e-3 * f * np.asarray(string_mm, float)[sd % 2]
        u, _ = solid_newton(fsi, u, free, 1.0, held=sd, target=target)
    nd = fsi.bv.nodal_dofs
    return {k: 1e3 * (u - rest)[nd[:, v]] for k, v in points.items()}
