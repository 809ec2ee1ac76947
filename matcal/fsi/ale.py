"""ALE mesh motion: a Jacobian-stiffened elastic extension and a quality guard.

The fluid mesh follows the solid: its displacement u_m (P2, like the solid
displacement) equals the solid displacement in solid elements and on the
fluid-solid interface, the prescribed motion on the outer boundaries, and
inside the fluid solves linear elasticity whose stiffness grows as the
reference element shrinks,

    div( E_e (lam' tr(eps) I + 2 mu' eps) ) = 0,   E_e = (A_ref / A_e)^chi,

so the small elements next to the body move almost rigidly and the large
ones far away absorb the deformation (Stein, Tezduyar & Benney 2003,
"Jacobian-based stiffening", chi = 1 by default). The operator is linear and
fixed, so it is factorised once and every mesh update is one back-solve.

:func:`min_jacobian` evaluates J = det(I + grad u_m) at the quadrature points
of every element (the P2 map) and at the vertices (the straight-sided
triangle areas); :class:`MeshMotion.update` raises
:class:`~matcal.errors.ConvergenceError` naming the time when the smallest
value falls below the guard, so a run never continues on inverted elements.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from skfem import BilinearForm, Basis
from skfem.helpers import ddot, sym_grad, trace

from ..errors import ConvergenceError

__all__ = ["MeshMotion", "min_jacobian", "vertex_area_ratio", "rigid_motion"]

log = logging.getLogger(__name__)


def _areas(p, t):
    return 0.5 * ((p[0, t[1]] - p[0, t[0]]) * (p[1, t[2]] - p[1, t[0]])
                  - (p[0, t[2]] - p[0, t[0]]) * (p[1, t[1]] - p[1, t[0]]))


def vertex_area_ratio(mesh, u_vertices: np.ndarray) -> np.ndarray:
    """Signed area of every straight triangle after / before the motion.

    Parameters
    ----------
    mesh : skfem.MeshTri
    u_vertices : (2, nvertices) ndarray, m

    Returns
    -------
    ratio : (nelements,) ndarray (<= 0 means an inverted triangle)
    """
    return _areas(mesh.p + u_vertices, mesh.t) / _areas(mesh.p, mesh.t)


def min_jacobian(basis, u: np.ndarray, interp=None) -> float:
    """Smallest det(I + grad u) over the quadrature points of ``basis``."""
    g = basis.interpolate(u).grad if interp is None else interp.gradient(u)
    J = (1 + g[0, 0]) * (1 + g[1, 1]) - g[0, 1] * g[1, 0]
    return float(J.min())


def rigid_motion(angle: float, omega: float, axis, X: np.ndarray):
    """Displacement and velocity of points rotating rigidly about ``axis``.

    Parameters
    ----------
    angle : float, rad       rotation angle (counter-clockwise)
    omega : float, rad/s     angular velocity
    axis : (2,) array, m
    X : (2, n) ndarray, m    reference positions

    Returns
    -------
    disp, vel : (2, n) ndarray, m and m/s
    """
    a = np.asarray(axis, float)[:, None]
    r = X - a
    c, s = np.cos(angle), np.sin(angle)
    x = np.array([c * r[0] - s * r[1], s * r[0] + c * r[1]])
    vel = omega * np.array([-x[1], x[0]])
    return x - r, vel


@dataclass
class MeshMotion:
    """Elastic extension of boundary/solid displacements into the fluid.

    Parameters
    ----------
    basis : skfem.Basis
        P2 vector basis on the whole mesh (shares dof numbering with the
        solid and mesh displacement).
    fluid_elements : (nf,) ndarray
        Indices of fluid elements.
    fixed : (k,) ndarray
        Dofs whose displacement is given (solid dofs and outer boundaries).
    chi : float
        Stiffening exponent (0 = plain elasticity).
    guard : float
        Smallest admissible J (area ratio) before the run is stopped.
    solver : {"auto", "superlu", "pardiso"} or None
        Sparse direct solver of the extension (:mod:`matcal.fsi.linsolve`).
        SuperLU by default: the extension matrix is factorised once and then
        only back-solved, where PARDISO was not faster (docs/fsi.md, Speed).
    """

    basis: object
    fluid_elements: np.ndarray
    fixed: np.ndarray
    chi: float = 1.0
    guard: float = 0.05
    solver: str | None = "superlu"

    def __post_init__(self):
        from .linsolve import factorize

        mesh = self.basis.mesh
        fb = Basis(mesh, self.basis.elem, elements=self.fluid_elements)
        area = np.abs(_areas(mesh.p, mesh.t[:, self.fluid_elements]))
        stiff = (area.max() / area) ** self.chi
        nq = fb.X.shape[-1]
        k = np.repeat(stiff[:, None], nq, axis=1)

        @BilinearForm
        def elastic(u, v, w):
            eu, ev = sym_grad(u), sym_grad(v)
            return w["k"] * (2.0 * ddot(eu, ev) + trace(eu) * trace(ev))

        K = elastic.assemble(fb, k=k).tocsr()
        dofs = np.unique(fb.element_dofs)
        self.interior = np.setdiff1d(dofs, self.fixed)
        self._K_IB = K[self.interior]
        self._lu = factorize(K[self.interior][:, self.interior].tocsc(), self.solver)
        #: rows of the interior dofs (all columns) and their square block, for a Newton matrix
        self.K_IB, self.K_II = self._K_IB, K[self.interior][:, self.interior].tocsc()
        self._fluid_basis = fb
        self._all_basis = self.basis
        from .fluid import Interpolator

        self._ip = Interpolator(self.basis)

    def extend(self, u: np.ndarray) -> np.ndarray:
        """Return ``u`` with the interior fluid dofs replaced by the extension.

        Parameters
        ----------
        u : (N,) ndarray, m
            Displacement with the fixed dofs set (the others are ignored).
        """
        out = u.copy()
        out[self.interior] = 0.0
        out[self.interior] = self._lu.solve(-(self._K_IB @ out))
        return out

    def quality(self, u: np.ndarray) -> float:
        """Smallest of det(I + grad u) at quadrature points and the vertex area ratios."""
        uv = u[self.basis.nodal_dofs]  # (2, nvertices)
        return min(min_jacobian(self._all_basis, u, self._ip),
                   float(vertex_area_ratio(self.basis.mesh, uv).min()))

    def update(self, u: np.ndarray, t: float) -> tuple[np.ndarray, float]:
        """Extend ``u`` and check the mesh; raise ConvergenceError below the guard.

        Returns
        -------
        u_mesh : (N,) ndarray, m
        jmin : float
        """
        um = self.extend(u)
        q = self.quality(um)
        if not q > self.guard:
            raise ConvergenceError(
                f"mesh quality guard: smallest element Jacobian {q:.3g} <= {self.guard:g} "
                f"at t = {t:.4f} s; stopped before the mesh inverts (refine or reduce the motion)")
        return um, q
