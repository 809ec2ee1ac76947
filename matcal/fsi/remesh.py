"""Remeshing of the ALE fluid mesh with gmsh and L2 transfer of the fluid fields.

When the body moves far, the elastic extension of :mod:`matcal.fsi.ale`
squeezes the fluid elements next to it until the quality guard stops the run.
:func:`remesh` replaces the fluid part of the mesh instead:

* the fluid region is meshed anew by gmsh in the **current** configuration;
  its boundary (the wetted body and the tank, every edge as it is now) is
  kept edge for edge, so the body's and the tank's named boundaries carry
  over exactly and the fluid domain is the same polygon before and after;
* the solid elements are kept (their topology, their reference
  configuration and their state): the new problem is a :class:`RemeshedFSI`
  whose solid regions are assembled on the solid's own reference mesh while
  the fluid and the mesh motion live on the new mesh. The state vector ``u``
  is the displacement from the new mesh (zero at the remesh); the solid adds
  the displacement it had at the remesh (``shift``), so its total
  Lagrangian strain, velocity and prescribed motions continue unchanged;
* the fluid velocity (P2) and pressure (P1) are transferred by L2
  projection onto the new spaces (r-weighted in axisymmetry), the velocity
  with the solid and prescribed dofs held at their exact values.

The new fluid mesh is straight-sided in the current configuration, while the
P2 solid edges on the interface are curved by their mid-edge displacement:
the fluid sees the chord of each wetted edge (a sagitta of order
h^2 / (8 R_curvature), micrometres on the bell). :class:`RemeshReport` gives
the fluid mass and momentum before and after (relative errors).
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
from skfem import Basis, ElementTriP1, ElementTriP2, ElementVector, MeshTri

from ..errors import InputError
from .coupling import MonolithicFSI
from .locate import locate, probes_at, solid_probes
from .meshing import TaggedMesh, _Gmsh

__all__ = ["RemeshSizes", "RemeshReport", "RemeshedFSI", "fluid_boundary_loops", "mesh_fluid_region",
           "remesh", "solid_reference", "total_displacement", "solid_probes", "locate", "probes_at"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RemeshSizes:
    """Element sizes of the new fluid mesh (m).

    Attributes
    ----------
    h_near : float   size on the wetted body
    h_far : float    far-field size
    d_min, d_max : float   the size grows from h_near to h_far between these distances from the body
    box : (5,) tuple or None   (x0, x1, y0, y1, h) refinement box in the current configuration
    """

    h_near: float
    h_far: float
    d_min: float = 0.004
    d_max: float = 0.15
    box: tuple | None = None


@dataclass(frozen=True)
class RemeshReport:
    """What a remesh did.

    Attributes
    ----------
    t : float, s
    jmin_before : float              smallest element Jacobian of the old mesh
    elements_before, elements_after : int   fluid elements
    mass_error : float               |fluid mass after - before| / before (before: on the curved P2 configuration)
    momentum_error : float           |axial fluid momentum after - before| / (rho |v|_max V): relative to a scale
    kinetic_error : float            relative change of the fluid kinetic energy
    wall_s : float
    """

    t: float
    jmin_before: float
    elements_before: int
    elements_after: int
    mass_error: float
    momentum_error: float
    kinetic_error: float
    wall_s: float


@dataclass
class RemeshedFSI(MonolithicFSI):
    """A :class:`MonolithicFSI` whose solid lives on its own reference mesh.

    Extra parameters
    ----------------
    solid_mesh : skfem.MeshTri
        Same topology as ``tmesh.mesh``; solid vertices at their reference
        (material) positions. The solid regions are assembled on it.
    shift : (nv,) ndarray, m
        Solid displacement at the remesh (zero off the solid): the solid's
        total displacement is ``u + shift``.
    """

    solid_mesh: object = None
    shift: np.ndarray = None

    def __post_init__(self):
        if self.solid_mesh is None or self.shift is None:
            raise InputError("RemeshedFSI needs solid_mesh and shift")
        if self.mixed:
            raise InputError("remeshing does not support the mixed u-p solid")
        super().__post_init__()

    def _init_solid(self, mesh, ev, sub):
        return super()._init_solid(self.solid_mesh, ev, sub)

    def _prescribe(self, t, v, u):
        super()._prescribe(t, v, u)
        if self.shift is not None:
            for dofs in self._bc.values():
                u[dofs] -= self.shift[dofs]

    def _solid_terms(self, v, vth, uth, jac, *body_u):
        return super()._solid_terms(v, vth, uth + self.shift, jac, *body_u)


def solid_reference(fsi) -> MeshTri:
    """The mesh whose solid vertices sit at their reference positions."""
    return fsi.solid_mesh if isinstance(fsi, RemeshedFSI) else fsi.tmesh.mesh


def total_displacement(fsi) -> np.ndarray:
    """Solid displacement from its reference configuration on the solid dofs, (nv,) (fluid: the mesh's)."""
    return fsi.u + fsi.shift if isinstance(fsi, RemeshedFSI) else fsi.u.copy()


# --------------------------------------------------------------------- geometry
def fluid_boundary_loops(mesh, fluid_elements) -> list:
    """Closed vertex loops bounding the fluid elements, the outer one first.

    Returns
    -------
    list of (k,) int arrays (vertex indices in order; the last vertex joins the first)
    """
    t = mesh.t[:, fluid_elements]
    edges = np.sort(np.hstack([t[[0, 1]], t[[1, 2]], t[[2, 0]]]), axis=0)
    key, count = np.unique(edges[0] * mesh.nvertices + edges[1], return_counts=True)
    bnd = key[count == 1]
    a, b = bnd // mesh.nvertices, bnd % mesh.nvertices
    nbr: dict = {}
    for x, y in zip(a.tolist(), b.tolist()):
        nbr.setdefault(x, []).append(y)
        nbr.setdefault(y, []).append(x)
    if any(len(v) != 2 for v in nbr.values()):
        raise InputError("fluid region boundary is not a set of simple closed loops")
    loops, seen = [], set()
    for start in nbr:
        if start in seen:
            continue
        loop, prev, cur = [start], None, start
        seen.add(start)
        while True:
            nxt = [n for n in nbr[cur] if n != prev][0] if prev is not None else nbr[cur][0]
            if nxt == start:
                break
            loop.append(nxt)
            seen.add(nxt)
            prev, cur = cur, nxt
        loops.append(np.array(loop))
    p = mesh.p

    def area(lp):
        x, y = p[0, lp], p[1, lp]
        return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))

    return sorted(loops, key=area, reverse=True)


def mesh_fluid_region(p: np.ndarray, loops: list, near: np.ndarray, sizes: RemeshSizes):
    """Triangulate the polygon ``loops`` (outer first, then holes) with gmsh, keeping every boundary edge.

    Parameters
    ----------
    p : (2, n) ndarray, m          vertex positions
    loops : list of (k,) int arrays
    near : (m,) int array          vertices the size field refines towards (the wetted body)
    sizes : RemeshSizes

    Returns
    -------
    points : (2, N) ndarray        new vertices
    tris : (3, M) int ndarray      triangles into ``points``
    origin : (N,) int ndarray      index into ``p`` of the boundary vertices, -1 for new ones
    """
    with _Gmsh() as gmsh:
        gmsh.model.add("remesh")
        geo = gmsh.model.geo
        tag_of, curves = {}, []
        for lp in loops:
            for v in lp.tolist():
                tag_of[v] = geo.addPoint(float(p[0, v]), float(p[1, v]), 0.0)
        for lp in loops:
            ls = [geo.addLine(tag_of[a], tag_of[b]) for a, b in zip(lp.tolist(), np.roll(lp, -1).tolist())]
            curves.append(geo.addCurveLoop(ls))
        surf = geo.addPlaneSurface(curves)
        geo.synchronize()
        for _, c in gmsh.model.getEntities(1):
            gmsh.model.mesh.setTransfiniteCurve(c, 2)
        f = gmsh.model.mesh.field
        dist = f.add("Distance")
        f.setNumbers(dist, "PointsList", [tag_of[int(v)] for v in near if int(v) in tag_of])
        thr = f.add("Threshold")
        f.setNumber(thr, "InField", dist)
        for k, v in dict(SizeMin=sizes.h_near, SizeMax=sizes.h_far, DistMin=sizes.d_min,
                         DistMax=sizes.d_max).items():
            f.setNumber(thr, k, v)
        fields = [thr]
        if sizes.box is not None:
            bx = f.add("Box")
            x0, x1, y0, y1, hb = sizes.box
            for k, v in dict(VIn=hb, VOut=sizes.h_far, XMin=x0, XMax=x1, YMin=y0, YMax=y1).items():
                f.setNumber(bx, k, v)
            fields.append(bx)
        mn = f.add("Min")
        f.setNumbers(mn, "FieldsList", fields)
        f.setAsBackgroundMesh(mn)
        for k in ("Mesh.MeshSizeExtendFromBoundary", "Mesh.MeshSizeFromPoints", "Mesh.MeshSizeFromCurvature"):
            gmsh.option.setNumber(k, 0)
        gmsh.model.mesh.generate(2)
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        types, _, nodes = gmsh.model.mesh.getElements(2, surf)
        point_tags = {t: v for v, t in tag_of.items()}
        vert_of_node = {}
        for pt, v in point_tags.items():
            nt, _, _ = gmsh.model.mesh.getNodes(0, pt)
            for n in nt.tolist():
                vert_of_node[n] = v
    if list(types) != [2]:
        raise InputError(f"gmsh produced element types {list(types)}, expected triangles")
    index = {int(tg): k for k, tg in enumerate(tags.tolist())}
    xyz = xyz.reshape(-1, 3)
    tri = np.vectorize(index.get)(nodes[0].astype(np.int64)).reshape(-1, 3).T
    used = np.unique(tri)
    remap = np.full(len(tags), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    origin = np.full(len(used), -1, dtype=np.int64)
    for n, v in vert_of_node.items():
        if remap[index[n]] >= 0:
            origin[remap[index[n]]] = v
    pts = xyz[used, :2].T.copy()
    pts[:, origin >= 0] = p[:, origin[origin >= 0]]   # exactly the old boundary positions
    return pts, remap[tri], origin


def _facet_lookup(mesh):
    f = mesh.facets
    key = np.minimum(f[0], f[1]) * mesh.nvertices + np.maximum(f[0], f[1])
    return dict(zip(key.tolist(), range(f.shape[1])))


def _new_mesh(old_mesh, p_cur, p_ref, fluid_name, sizes):
    """The new mesh (current configuration), its solid reference twin and the vertex/facet maps."""
    sub = old_mesh.subdomains
    fe = sub[fluid_name]
    solid_el = np.setdiff1d(np.arange(old_mesh.nelements), fe)
    solid_v = np.unique(old_mesh.t[:, solid_el])
    loops = fluid_boundary_loops(replace_p(old_mesh, p_cur), fe)
    bnd_v = np.unique(np.concatenate(loops))
    pts, tri, origin = mesh_fluid_region(p_cur, loops, np.intersect1d(bnd_v, solid_v), sizes)
    # new vertices: the old solid vertices first, then the gmsh ones not among them
    vmap = np.full(old_mesh.nvertices, -1, dtype=np.int64)
    vmap[solid_v] = np.arange(len(solid_v))
    extra = ~np.isin(origin, solid_v)
    gnew = np.empty(pts.shape[1], dtype=np.int64)
    gnew[~extra] = vmap[origin[~extra]]
    gnew[extra] = len(solid_v) + np.arange(int(extra.sum()))
    vmap[origin[(origin >= 0) & extra]] = gnew[(origin >= 0) & extra]
    P = np.hstack([p_cur[:, solid_v], pts[:, extra]])
    Pref = P.copy()
    Pref[:, : len(solid_v)] = p_ref[:, solid_v]
    T = np.hstack([vmap[old_mesh.t[:, solid_el]], gnew[tri]])
    new_sub = {}
    pos = {e: k for k, e in enumerate(solid_el.tolist())}
    for name, els in sub.items():
        if name != fluid_name:
            new_sub[name] = np.array([pos[e] for e in els.tolist()], dtype=np.int64)
    new_sub[fluid_name] = len(solid_el) + np.arange(tri.shape[1])
    mesh = MeshTri(np.ascontiguousarray(P), np.ascontiguousarray(T))
    look = _facet_lookup(mesh)
    of = old_mesh.facets
    bnds = {}
    for name, facets in (old_mesh.boundaries or {}).items():
        a, b = vmap[of[0, facets]], vmap[of[1, facets]]
        if (a < 0).any() or (b < 0).any():
            raise InputError(f"remesh: boundary {name!r} is not on the kept polygon")
        keys = np.minimum(a, b) * mesh.nvertices + np.maximum(a, b)
        bnds[name] = np.array([look[int(k)] for k in keys.tolist()], dtype=np.int64)
    mesh = mesh.with_boundaries(bnds).with_subdomains(new_sub)
    ref = MeshTri(np.ascontiguousarray(Pref), np.ascontiguousarray(T)).with_boundaries(bnds).with_subdomains(new_sub)
    return mesh, ref, vmap, solid_el


def replace_p(mesh, p):
    """``mesh`` with its vertices moved to ``p`` (same topology)."""
    return MeshTri(np.ascontiguousarray(p), mesh.t)


# --------------------------------------------------------------------- transfer
def _dof_map(old_bv, new_bv, vmap, old_mesh, new_mesh, solid_el):
    """Old -> new dof indices of the P2 vector dofs on the kept solid elements."""
    ov = np.unique(old_mesh.t[:, solid_el])
    old = [old_bv.nodal_dofs[:, ov].ravel()]
    new = [new_bv.nodal_dofs[:, vmap[ov]].ravel()]
    of = np.unique(old_mesh.t2f[:, solid_el])
    look = _facet_lookup(new_mesh)
    a, b = vmap[old_mesh.facets[0, of]], vmap[old_mesh.facets[1, of]]
    nf = np.array([look[int(k)] for k in (np.minimum(a, b) * new_mesh.nvertices + np.maximum(a, b)).tolist()])
    old.append(old_bv.facet_dofs[:, of].ravel())
    new.append(new_bv.facet_dofs[:, nf].ravel())
    return np.concatenate(old), np.concatenate(new)


def _project(new_basis, values, fixed, fixed_values, axisymmetric):
    """L2 projection of point values at ``new_basis``' quadrature points, ``fixed`` dofs held."""
    from skfem import BilinearForm, LinearForm
    from skfem.helpers import dot
    from scipy.sparse.linalg import spsolve

    vector = values.ndim == 3

    @BilinearForm
    def mass(u, v, w):
        return (dot(u, v) if vector else u * v) * (w.x[0] if axisymmetric else 1.0)

    @LinearForm
    def rhs(v, w):
        return (dot(w["f"], v) if vector else w["f"] * v) * (w.x[0] if axisymmetric else 1.0)

    M = mass.assemble(new_basis).tocsr()
    b = rhs.assemble(new_basis, f=values)
    dofs = np.unique(new_basis.element_dofs)
    free = np.setdiff1d(dofs, fixed)
    x = np.zeros(new_basis.N)
    x[fixed] = fixed_values
    x[free] = spsolve(M[free][:, free].tocsc(), b[free] - M[free] @ x)
    return x


def _old_values(fsi, field, points, vector, fluid_name="fluid"):
    """Old field (P2 vector velocity or P1 pressure) at points (2, n) of the current configuration."""
    mesh = fsi.tmesh.mesh
    um = fsi.u[fsi.bv.nodal_dofs]
    cur = replace_p(mesh, mesh.p + um)
    b = Basis(cur, ElementVector(ElementTriP2())) if vector else Basis(cur, ElementTriP1())
    vals = probes_at(b, points, locate(cur, points, mesh.subdomains[fluid_name])) @ field
    return vals.reshape(2, -1) if vector else vals


def _fluid_integrals(fsi, rho):
    """Mass, axial momentum and kinetic energy of the fluid (per radian in axisymmetry) on the curved mesh."""
    bvf = fsi.bvf
    um = bvf.interpolate(fsi.u)
    g = np.asarray(um.grad)
    J = (1 + g[0, 0]) * (1 + g[1, 1]) - g[0, 1] * g[1, 0]
    x = np.asarray(bvf.global_coordinates()) + np.asarray(um)
    w = J * bvf.dx * (x[0] if fsi.axisymmetric else 1.0)
    v = np.asarray(bvf.interpolate(fsi.v))
    return rho * w.sum(), rho * (v[1] * w).sum(), 0.5 * rho * ((v ** 2).sum(axis=0) * w).sum()


def remesh(fsi, sizes: RemeshSizes, fluid_name: str = "fluid", points: dict | None = None):
    """Remesh the fluid of ``fsi`` in its current configuration and transfer the state.

    Parameters
    ----------
    fsi : MonolithicFSI or RemeshedFSI
        At a converged step.
    sizes : RemeshSizes
    fluid_name : str
        The fluid subdomain.
    points : dict, optional
        Named vertices to carry over (default ``fsi.tmesh.points``).

    Returns
    -------
    new_fsi : RemeshedFSI
        Same fluid, solids, motions, time step and settings; its ``tmesh`` is
        the new mesh (current configuration) with the named vertices mapped.
    report : RemeshReport
    """
    t0 = time.perf_counter()
    old_mesh = fsi.tmesh.mesh
    p_cur = old_mesh.p + fsi.u[fsi.bv.nodal_dofs]
    p_ref = solid_reference(fsi).p
    mesh, ref, vmap, solid_el = _new_mesh(old_mesh, p_cur, p_ref, fluid_name, sizes)
    pts = {}
    for name, v in (fsi.tmesh.points if points is None else points).items():
        pts[name] = int(vmap[v]) if vmap[v] >= 0 else int(np.argmin(np.hypot(*(mesh.p - p_cur[:, [v]]))))
    tm = TaggedMesh(mesh, pts, dict(getattr(fsi.tmesh, "info", {}), remeshed_at=fsi.t))
    ev = ElementVector(ElementTriP2())
    new_bv = Basis(mesh, ev)
    od, nd = _dof_map(fsi.bv, new_bv, vmap, old_mesh, mesh, solid_el)
    shift = np.zeros(new_bv.N)
    shift[nd] = total_displacement(fsi)[od]
    kw = {k: getattr(fsi, k) for k in ("dt", "theta", "pin_pressure", "chi", "guard", "rtol", "maxiter", "vscale",
                                       "anderson", "max_halvings", "refactor_after", "axisymmetric", "symmetry",
                                       "shape_derivative", "solver", "predictor", "assembly", "t")}
    body = getattr(fsi, "body", None)
    if body is not None:  # the free frame carries on from its state; the new mesh sits at its Z
        from dataclasses import replace as _replace
        kw["body"] = _replace(body, u0=fsi.body_state.U)
    new = RemeshedFSI(tm, fsi.fluid, fsi.solid, fsi.motion, solid_mesh=ref, shift=shift, **kw)
    if body is not None:
        new.body_state.Z = fsi.body_state.Z
        new._frame_origin = fsi.body_state.Z
    # velocity: solid dofs exact, prescribed/fixed as the motions give them, fluid by L2 projection
    v = np.zeros(new.nv)
    v[nd] = fsi.v[od]
    new._prescribe(new.t, v, np.zeros(new.nv))
    if body is not None:
        v[new._cdofs] += new.body_state.U  # carried dofs: relative motion + the frame's
    held = np.union1d(nd, new.fixed[new.fixed < new.nv])
    xq = np.asarray(new.bvf.global_coordinates())
    vq = _old_values(fsi, fsi.v, xq.reshape(2, -1), True, fluid_name).reshape(xq.shape)
    new.v = _project(new.bvf, vq, held, v[held], new.axisymmetric)
    new.vo = new.v.copy()
    xp = np.asarray(new.bpf.global_coordinates())
    pq = _old_values(fsi, fsi.p, xp.reshape(2, -1), False, fluid_name).reshape(xp.shape[1:])
    p_fixed = new.fixed[new.fixed >= new.nv] - new.nv
    new.p = _project(new.bpf, pq, p_fixed, np.zeros(len(p_fixed)), new.axisymmetric)
    new.u = np.zeros(new.nv)
    new._stale = True
    new.jmin = new.mesh_motion.quality(new.u)
    rho = fsi.fluid.rho
    m0, q0, k0 = _fluid_integrals(fsi, rho)
    m1, q1, k1 = _fluid_integrals(new, rho)
    vmax = max(float(np.abs(fsi.v).max()), 1e-12)
    rep = RemeshReport(float(fsi.t), float(fsi.jmin), len(old_mesh.subdomains[fluid_name]),
                       len(mesh.subdomains[fluid_name]), abs(m1 - m0) / m0, abs(q1 - q0) / (vmax * m0),
                       abs(k1 - k0) / max(k0, 1e-300), time.perf_counter() - t0)
    log.info("remesh at t=%.4f: %s", fsi.t, rep)
    return new, rep
