"""Where points lie in a triangle mesh, and point-evaluation matrices there.

:func:`locate` finds each point's element with a k-d tree of element
centroids (memory O(n k), also for a whole mesh's quadrature points);
:func:`probes_at` and :func:`solid_probes` build the sparse matrices that
evaluate a finite-element field at those points, like ``skfem``'s
``Basis.probes`` but without its all-candidates search. The remesh transfer
and the bell's shape output use them.
"""
from __future__ import annotations

import numpy as np

__all__ = ["locate", "probes_at", "solid_probes"]


def locate(mesh, points, elements=None, k: int = 8) -> np.ndarray:
    """The element of ``mesh`` (among ``elements``, default all) holding each point, (n,) int.

    Candidates are the ``k`` elements with the nearest centroids (a k-d tree);
    the one in which the point lies deepest (largest smallest barycentric
    coordinate) is taken. A point inside none of its candidates is looked up
    among all ``elements`` (in chunks), so the answer is the element it lies
    in, or the one it is nearest to being in. Memory is O(n k), unlike
    ``skfem``'s element finder, which evaluates every point in the union of
    all points' candidates (n x n_candidates arrays: gigabytes when the
    points are a whole mesh's quadrature points).
    """
    from scipy.spatial import cKDTree

    x = np.asarray(points, float)
    els = np.arange(mesh.nelements) if elements is None else np.asarray(elements)
    t = mesh.t[:, els]
    p = mesh.p

    def depth(cand, xx):
        """smallest barycentric coordinate of points xx (2, n, 1) in elements cand (n, m) (indices into els)."""
        a, b, c = (p[:, t[j][cand]] for j in range(3))
        det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
        l1 = ((xx[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (xx[1] - a[1])) / det
        l2 = ((b[0] - a[0]) * (xx[1] - a[1]) - (xx[0] - a[0]) * (b[1] - a[1])) / det
        return np.minimum(np.minimum(l1, l2), 1.0 - l1 - l2)

    tree = cKDTree(p[:, t].mean(axis=1).T)
    kk = min(k, len(els))
    cand = tree.query(x.T, kk)[1].reshape(x.shape[1], kk)
    w = depth(cand, x[:, :, None])
    best = np.argmax(w, axis=1)
    rows = np.arange(x.shape[1])
    local = cand[rows, best]
    miss = np.flatnonzero(w[rows, best] < -1e-9)
    allc = np.arange(len(els))
    for s in range(0, len(miss), 256):
        m = miss[s:s + 256]
        wm = depth(np.broadcast_to(allc, (len(m), len(els))), x[:, m, None])
        local[m] = np.argmax(wm, axis=1)
    return els[local]


def probes_at(basis, points, cells):
    """Point-evaluation matrix (scipy CSR, (ncomp n, N)) of ``basis`` at ``points`` (2, n) lying in ``cells`` (n,)."""
    from scipy.sparse import coo_matrix

    x = np.asarray(points, float)
    pts = basis.mapping.invF(x[:, :, np.newaxis], tind=cells)
    phis = np.array([basis.elem.gbasis(basis.mapping, pts, k, tind=cells)[0]
                     for k in range(basis.Nbfun)]).flatten()
    comp = int(np.prod(basis._base_tensor_order))
    rows = np.tile(np.arange(comp * x.shape[1], dtype=np.int32), basis.Nbfun)
    cols = basis.element_dofs[:, np.tile(cells, comp)].flatten()
    return coo_matrix((phis, (rows, cols)), shape=(comp * x.shape[1], basis.N)).tocsr()


def solid_probes(basis, elements, points):
    """Point-evaluation matrix of ``basis`` at ``points`` (2, n), looked up among ``elements`` only.

    On a remeshed solver's reference mesh the fluid elements overlap the solid
    (their vertices sit where the fluid is now), so the lookup must not see
    them. Returns a sparse (ncomp n, N) matrix like ``Basis.probes``.
    """
    return probes_at(basis, points, locate(basis.mesh, points, elements))
