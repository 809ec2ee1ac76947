"""The fluid forms of :mod:`matcal.fsi.fluid` assembled from cached quadrature data.

scikit-fem assembles a form by calling it once per local basis function (a
residual) or per pair of them (a matrix: 144 calls for the P2 velocity) and
then sorts the element entries into a sparse matrix. The ALE Navier-Stokes
forms are the same at every Newton iterate except for the quadrature-point
fields (``F^-1``, ``J``, ``c``, ...), so everything that depends on the mesh
alone is computed once here:

* the reference values and gradients of the basis functions at the
  quadrature points, and the quadrature weights ``dx``;
* the residual's test side as one sparse operator: with the integrand
  written ``f0 . phi + F1 : grad(phi)`` (``grad`` in the reference
  configuration; ``F1`` carries ``F^-T``), the residual is
  ``Phi^T (f0 dx) + Grad^T (F1 dx)`` — one sparse product instead of a call
  per basis function;
* the sparsity pattern of the matrices and the position of every element
  entry in it, so a new matrix is one batched product per element block and
  one ``bincount``.

The integrands are those of :func:`matcal.fsi.fluid.residual_forms` and
:func:`matcal.fsi.fluid.jacobian_forms` term by term (planar and
axisymmetric, grad-div included); ``tests/test_fsi_fluidasm.py`` checks the
vectors and matrices against the scikit-fem assembly of those forms to
round-off.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .fluid import FluidProperties, Interpolator

__all__ = ["FluidAssembler"]

#: elements per block of the matrix assembly (bounds the temporary arrays to ~50 MB)
_BLOCK = 2048


class _Pattern:
    """CSR pattern of an element-by-element assembled matrix and each entry's place in it.

    Parameters
    ----------
    rows, cols : (nloc_r, nel), (nloc_c, nel) int arrays
        Global row (test) and column (trial) dofs of every element.
    shape : (int, int)
    """

    def __init__(self, rows, cols, shape):
        nel = rows.shape[1]
        r = np.broadcast_to(rows.T[:, :, None], (nel, rows.shape[0], cols.shape[0]))
        c = np.broadcast_to(cols.T[:, None, :], r.shape)
        key = r.astype(np.int64).ravel() * shape[1] + c.ravel()
        uniq, self.where = np.unique(key, return_inverse=True)
        self.where = self.where.ravel()
        self.indices = (uniq % shape[1]).astype(np.int32)
        self.indptr = np.searchsorted(uniq // shape[1], np.arange(shape[0] + 1)).astype(np.int32)
        self.shape = shape

    def matrix(self, local: np.ndarray) -> sp.csr_matrix:
        """The assembled matrix of element entries ``local`` (nel, nloc_r, nloc_c)."""
        data = np.bincount(self.where, weights=local.ravel(), minlength=len(self.indices))
        return sp.csr_matrix((data, self.indices, self.indptr), shape=self.shape)


class FluidAssembler:
    """Residual and Newton blocks of the ALE Navier-Stokes forms on one fluid mesh.

    Parameters
    ----------
    basis_v : skfem.Basis      P2 vector basis on the fluid elements
    basis_p : skfem.Basis      P1 basis on the fluid elements, the same quadrature
    interp : Interpolator      of ``basis_v`` (shared with the point fields)
    """

    def __init__(self, basis_v, basis_p, interp: Interpolator):
        self.nv, self.np_ = basis_v.N, basis_p.N
        self.ip = interp
        self.dx = np.asarray(basis_v.dx)  # (nel, nq)
        nel, nq = self.dx.shape
        # reference values / gradients of the local functions: (nloc, 2, nel, nq), (nloc, 2, 2, nel, nq)
        self.phi = np.stack([np.asarray(f[0]) for f in basis_v.basis])
        self.gphi = np.stack([f[0].grad for f in basis_v.basis])
        self.psi = np.stack([np.asarray(f[0]) for f in basis_p.basis])  # (3, nel, nq)
        vd, pd = basis_v.element_dofs, basis_p.element_dofs
        rows = np.broadcast_to(np.arange(nel * nq).reshape(nel, nq)[None], (pd.shape[0], nel, nq))
        self._Pp = sp.csr_matrix((self.psi.ravel(), (rows.ravel(), np.broadcast_to(pd[:, :, None], rows.shape).ravel())),
                                 shape=(nel * nq, self.np_))
        # residual test side: [value_0, value_1, grad_00, grad_01, grad_10, grad_11]^T, (nv, 6 nel nq)
        self._test_v = sp.vstack(interp.val + [g for row in interp.grad for g in row]).T.tocsr()
        self._test_p = self._Pp.T.tocsr()
        self._A = _Pattern(vd, vd, (self.nv, self.nv))
        self._B = _Pattern(vd, pd, (self.nv, self.np_))

    # ------------------------------------------------------------ residual
    def pressure(self, p: np.ndarray) -> np.ndarray:
        """(nel, nq) pressure at the quadrature points of the P1 dof vector ``p``."""
        return (self._Pp @ p).reshape(self.dx.shape)

    def residual(self, props: FluidProperties, dt, fw: dict, p_q: np.ndarray, axisymmetric: bool):
        """Momentum (nv,) and continuity (np,) residuals, as ``residual_forms(...).assemble``.

        Parameters
        ----------
        props : FluidProperties
        dt : float or None         time step (s); None: steady (no time derivative)
        fw : dict                  :func:`matcal.fsi.fluid.point_fields`
        p_q : (nel, nq) ndarray    pressure at the quadrature points (:meth:`pressure`)
        """
        rho, mu, gam = props.rho, props.mu, props.grad_div
        J, Finv, gv, c = fw["J"], fw["Finv"], fw["gvth"], fw["c"]
        W = J * fw["r"] if axisymmetric else J
        f0 = rho * np.einsum("ijeq,jeq->ieq", gv, c)
        if dt is not None:
            f0 = f0 + rho / dt * (fw["v"] - fw["vo"])
        f0 = f0 * W
        s = p_q - gam * fw["divv"] if gam else p_q
        S = mu * (gv + np.swapaxes(gv, 0, 1))
        S[0, 0] -= s
        S[1, 1] -= s
        F1 = np.einsum("ikeq,jkeq->ijeq", S, Finv) * W  # S F^-T: the test gradient is grad(phi) F^-1
        if axisymmetric:
            f0[0] += J * (2.0 * mu * fw["hvth"] - s)
        dx = self.dx
        rv = self._test_v @ np.concatenate([(f0 * dx).ravel(), (F1 * dx).ravel()])
        rp = self._test_p @ (-(W * fw["divv"]) * dx).ravel()
        return rv, rp

    # ------------------------------------------------------------ matrices
    def jacobian(self, props: FluidProperties, dt, theta: float, fw: dict, axisymmetric: bool):
        """Newton blocks ``A`` (nv, nv) and ``B`` (nv, np), as ``jacobian_forms(...)`` assembled."""
        rho, mu, gam = props.rho, props.mu, props.grad_div
        th = 1.0 if dt is None else theta
        nel = self.dx.shape[0]
        A_loc, B_loc = [], []
        for e0 in range(0, nel, _BLOCK):
            sl = slice(e0, min(e0 + _BLOCK, nel))
            A_e, B_e = self._blocks(rho, mu, gam, dt, th, {k: a[..., sl, :] for k, a in fw.items()}, sl, axisymmetric)
            A_loc.append(A_e)
            B_loc.append(B_e)
        return self._A.matrix(np.concatenate(A_loc)), self._B.matrix(np.concatenate(B_loc))

    def _blocks(self, rho, mu, gam, dt, th, fw, sl, axi):
        """Element matrices (nel_b, 12, 12) and (nel_b, 12, 3) of the elements ``sl``."""
        phi, G, psi = self.phi[:, :, sl], self.gphi[:, :, :, sl], self.psi[:, sl]
        Finv, c, gvth = fw["Finv"], fw["c"], fw["gvth"]
        W = (fw["J"] * fw["r"] if axi else fw["J"]) * self.dx[sl]
        gx = np.einsum("nikeq,kjeq->nijeq", G, Finv)  # grad_x of every local function
        T = th * rho * (np.einsum("nkleq,leq->nkeq", gx, c) + np.einsum("kleq,nleq->nkeq", gvth, phi))
        if dt is not None:
            T = T + rho / dt * phi
        S = th * mu * (gx + np.swapaxes(gx, 1, 2))
        div = gx[:, 0, 0] + gx[:, 1, 1]
        test = [phi, gx.reshape(len(gx), 4, *gx.shape[3:])]
        trial = [T, S.reshape(len(S), 4, *S.shape[3:])]
        if axi:
            h = phi[:, 0] / fw["r"]
            test.append(h[:, None])
            trial.append(2.0 * th * mu * h[:, None])
            div = div + h
        if gam:
            test.append(div[:, None])
            trial.append(gam * div[:, None])  # grad-div acts on the new velocity (no theta)
        X = np.concatenate(test, axis=1)  # (n, K, nel_b, nq)
        Y = np.concatenate(trial, axis=1) * W
        A = np.matmul(_by_element(X), np.swapaxes(_by_element(Y), 1, 2))  # (nel_b, test, trial)
        Bq = -(psi * W)  # (3, nel_b, nq): trial pressure times the weight
        B = np.einsum("neq,meq->enm", div, Bq)
        return A, B


def _by_element(X: np.ndarray) -> np.ndarray:
    """(n, K, nel, nq) -> (nel, n, K nq), contiguous."""
    n, K, nel, nq = X.shape
    return np.ascontiguousarray(np.transpose(X, (2, 0, 1, 3)).reshape(nel, n, K * nq))
