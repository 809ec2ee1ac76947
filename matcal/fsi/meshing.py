"""Triangle meshes for the FSI cases, generated with gmsh (headless).

Every generator returns a :class:`TaggedMesh`: a scikit-fem ``MeshTri`` in
metres with named subdomains (``"fluid"``, and ``"solid"`` for FSI cases) and
named boundaries, plus named mesh vertices (``"A"``: the benchmark's tip point).
gmsh is driven through its Python API with ``General.Terminal = 0``; nodes and
elements are read back from the API (no file round trip).

Boundary names
--------------
``dfg_channel``:  inlet, outlet, walls, cylinder.
``turek_hron``:   inlet, outlet, walls, cylinder (fluid side), interface
                  (fluid-flag), clamp (flag-cylinder).
``fin_tank``:     walls, open (the far end of the tank, traction-free), connector (fluid-connector), interface (fluid-fin),
                  clamp (fin-connector).
``bell_tank``:    axisymmetric (x = r, y = z): axis (fluid on r = 0), apex (the bell's own face on r = 0),
                  walls (side wall and top), open (bottom, traction-free), bell (fluid-bell), string
                  (the string-attachment line on the underside, also wetted); subdomains fluid, centre
                  (Mold Star 30), margin (Ecoflex 30) and solid (centre + margin).
"""
from __future__ import annotations

import logging
import threading
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError

__all__ = ["TaggedMesh", "dfg_channel", "turek_hron", "fin_tank", "FinGeometry", "BellGeometry", "bell_tank"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TaggedMesh:
    """A scikit-fem mesh with named parts.

    Attributes
    ----------
    mesh : skfem.MeshTri
        Vertices in metres; ``mesh.subdomains`` and ``mesh.boundaries`` named.
    points : dict of str -> int
        Named vertex indices (e.g. ``"A"``, the flag tip).
    info : dict
        Generation parameters (element sizes in m).
    """

    mesh: object
    points: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)


_GMSH_LOCK = threading.Lock()   # gmsh has one global session per process


class _Gmsh:
    """Context manager: an initialised, silent gmsh session (one at a time per process).

    Outside the main thread (e.g. a Dask worker's task thread) gmsh is started
    without its Ctrl-C handler: Python allows signal handlers only in the main thread.
    """

    def __enter__(self):
        import gmsh

        _GMSH_LOCK.acquire()
        try:
            gmsh.initialize(readConfigFiles=False,
                            interruptible=threading.current_thread() is threading.main_thread())
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.option.setNumber("General.NumThreads", 1)
        except BaseException:
            _GMSH_LOCK.release()
            raise
        self.gmsh = gmsh
        return gmsh

    def __exit__(self, *exc):
        try:
            self.gmsh.finalize()
        finally:
            _GMSH_LOCK.release()
        return False


def _curves_where(gmsh, test) -> list[int]:
    """Tags of model curves whose centre of mass satisfies ``test(x, y)``."""
    tags = []
    for dim, tag in gmsh.model.getEntities(1):
        x, y, _ = gmsh.model.occ.getCenterOfMass(dim, tag)
        if test(x, y):
            tags.append(tag)
    return tags


def _inside_box(gmsh, surface: int, box) -> bool:
    """True when the bounding box of ``surface`` lies inside ``box`` = (x0, x1, y0, y1)."""
    x0, y0, _, x1, y1, _ = gmsh.model.getBoundingBox(2, surface)
    tol = 1e-4  # OCC bounding boxes are padded by the geometric tolerance
    return x0 >= box[0] - tol and x1 <= box[1] + tol and y0 >= box[2] - tol and y1 <= box[3] + tol


def _size_field(gmsh, near_curves, h_near, h_far, d0, d1, box=None):
    """Distance/threshold size field around ``near_curves`` (plus an optional box)."""
    f = gmsh.model.mesh.field
    dist = f.add("Distance")
    f.setNumbers(dist, "CurvesList", near_curves)
    f.setNumber(dist, "Sampling", 200)
    thr = f.add("Threshold")
    f.setNumber(thr, "InField", dist)
    f.setNumber(thr, "SizeMin", h_near)
    f.setNumber(thr, "SizeMax", h_far)
    f.setNumber(thr, "DistMin", d0)
    f.setNumber(thr, "DistMax", d1)
    fields = [thr]
    if box is not None:
        b = f.add("Box")
        (x0, x1, y0, y1, hb) = box
        for k, v in dict(VIn=hb, VOut=h_far, XMin=x0, XMax=x1, YMin=y0, YMax=y1).items():
            f.setNumber(b, k, v)
        fields.append(b)
    mn = f.add("Min")
    f.setNumbers(mn, "FieldsList", fields)
    f.setAsBackgroundMesh(mn)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)


def _extract(gmsh, surfaces: dict, curves: dict, points: dict) -> TaggedMesh:
    """Read the generated mesh back into a skfem MeshTri with tags."""
    from skfem import MeshTri

    gmsh.model.mesh.generate(2)
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    order = np.argsort(tags)
    tags = tags[order]
    xyz = xyz.reshape(-1, 3)[order]
    index = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    index[tags] = np.arange(len(tags))
    tris, sub = [], {}
    n = 0
    for name, ents in surfaces.items():
        block = []
        for e in ents:
            types, _, nodes = gmsh.model.mesh.getElements(2, e)
            for ty, nd in zip(types, nodes):
                if ty != 2:
                    raise InputError(f"gmsh produced element type {ty}, expected triangles")
                block.append(index[nd.astype(np.int64)].reshape(-1, 3))
        block = np.vstack(block)
        sub[name] = np.arange(n, n + len(block))
        n += len(block)
        tris.append(block)
    t = np.vstack(tris).T
    used = np.unique(t)
    remap = np.full(len(xyz), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    p = xyz[used, :2].T.copy()
    mesh = MeshTri(np.ascontiguousarray(p), np.ascontiguousarray(remap[t]))
    fkey = {}
    f = mesh.facets
    keys = np.minimum(f[0], f[1]) * mesh.nvertices + np.maximum(f[0], f[1])
    lookup = dict(zip(keys.tolist(), range(f.shape[1])))
    bnd = {}
    for name, ents in curves.items():
        idx = []
        for e in ents:
            _, _, nodes = gmsh.model.mesh.getElements(1, e)
            for nd in nodes:
                seg = remap[index[nd.astype(np.int64)]].reshape(-1, 2)
                seg = seg[(seg >= 0).all(axis=1)]  # skip curves left over by boolean ops
                k = np.minimum(seg[:, 0], seg[:, 1]) * mesh.nvertices + np.maximum(seg[:, 0], seg[:, 1])
                idx.extend(lookup[int(kk)] for kk in k if int(kk) in lookup)
        bnd[name] = np.unique(np.asarray(idx, dtype=np.int64))
        fkey[name] = len(idx)
    named = {}
    for name, xy in points.items():
        d = np.hypot(mesh.p[0] - xy[0], mesh.p[1] - xy[1])
        named[name] = int(np.argmin(d))
    mesh = mesh.with_boundaries(bnd).with_subdomains(sub)
    return TaggedMesh(mesh=mesh, points=named)


def dfg_channel(h_cyl: float = 0.006, h_far: float = 0.04) -> TaggedMesh:
    """DFG 2D-1 channel: 2.2 x 0.41 m, cylinder r = 0.05 m at (0.2, 0.2).

    Parameters
    ----------
    h_cyl, h_far : float, m
        Element size on the cylinder and far from it.
    """
    with _Gmsh() as gmsh:
        gmsh.model.add("dfg")
        occ = gmsh.model.occ
        rect = occ.addRectangle(0.0, 0.0, 0.0, 2.2, 0.41)
        disk = occ.addDisk(0.2, 0.2, 0.0, 0.05, 0.05)
        (surf,), _ = occ.cut([(2, rect)], [(2, disk)])
        occ.synchronize()
        cyl = _curves_where(gmsh, lambda x, y: abs(x - 0.2) < 0.06 and abs(y - 0.2) < 0.06)
        _size_field(gmsh, cyl, h_cyl, h_far, 0.02, 0.4, box=(0.1, 1.0, 0.1, 0.3, min(2.5 * h_cyl, h_far)))
        tm = _extract(
            gmsh, {"fluid": [surf[1]]},
            {"inlet": _curves_where(gmsh, lambda x, y: x < 1e-9),
             "outlet": _curves_where(gmsh, lambda x, y: x > 2.2 - 1e-9),
             "walls": _curves_where(gmsh, lambda x, y: y < 1e-9 or y > 0.41 - 1e-9),
             "cylinder": cyl},
            {"front": (0.15, 0.2), "back": (0.25, 0.2)})
    return TaggedMesh(tm.mesh, tm.points, {"h_cyl": h_cyl, "h_far": h_far})


def turek_hron(h_solid: float = 0.005, h_fluid: float = 0.04, h_near: float | None = None) -> TaggedMesh:
    """Turek-Hron FSI channel 2.5 x 0.41 m, cylinder + elastic flag 0.35 x 0.02 m.

    Subdomains ``fluid`` and ``solid`` (the flag); point ``A`` = (0.6, 0.2).

    Parameters
    ----------
    h_solid : float, m
        Element size on the flag and the cylinder.
    h_fluid : float, m
        Far-field fluid element size.
    h_near : float, m, optional
        Size in the wake box behind the flag (default 2·h_solid).
    """
    h_near = 2.0 * h_solid if h_near is None else h_near
    x0 = 0.2 + np.sqrt(0.05 ** 2 - 0.01 ** 2)
    with _Gmsh() as gmsh:
        gmsh.model.add("turek_hron")
        occ = gmsh.model.occ
        rect = occ.addRectangle(0.0, 0.0, 0.0, 2.5, 0.41)
        disk = occ.addDisk(0.2, 0.2, 0.0, 0.05, 0.05)
        pts = [occ.addPoint(*xy, 0.0) for xy in
               [(0.19, 0.19), (0.6, 0.19), (0.6, 0.2), (0.6, 0.21), (0.19, 0.21)]]
        lines = [occ.addLine(pts[i], pts[(i + 1) % 5]) for i in range(5)]
        flag = occ.addPlaneSurface([occ.addCurveLoop(lines)])
        (fl,), _ = occ.cut([(2, flag)], [(2, disk)], removeTool=False)
        (fluid,), _ = occ.cut([(2, rect)], [(2, disk), fl], removeTool=False, removeObject=True)
        occ.remove([(2, disk)], recursive=True)
        occ.fragment([fluid], [fl])
        occ.synchronize()
        surfs = [t for _, t in gmsh.model.getEntities(2)]
        solid = [s for s in surfs if _inside_box(gmsh, s, (0.19, 0.6 + 1e-9, 0.19 - 1e-9, 0.21 + 1e-9))]
        fluid_s = [s for s in surfs if s not in solid]
        on_cyl = lambda x, y: np.hypot(x - 0.2, y - 0.2) < 0.0501  # noqa: E731  (arc centres of mass)
        clamp = _curves_where(gmsh, lambda x, y: on_cyl(x, y) and x > 0.245 and abs(y - 0.2) < 0.011)
        cyl = [c for c in _curves_where(gmsh, on_cyl) if c not in clamp]
        iface = _curves_where(gmsh, lambda x, y: (x0 - 1e-6 < x < 0.6 + 1e-9 and abs(abs(y - 0.2) - 0.01) < 1e-9)
                              or (abs(x - 0.6) < 1e-9 and abs(y - 0.2) < 0.0101))
        _size_field(gmsh, cyl + clamp + iface, h_solid, h_fluid, 0.01, 0.3,
                    box=(0.15, 1.2, 0.1, 0.31, h_near))
        tm = _extract(
            gmsh, {"fluid": fluid_s, "solid": solid},
            {"inlet": _curves_where(gmsh, lambda x, y: x < 1e-9),
             "outlet": _curves_where(gmsh, lambda x, y: x > 2.5 - 1e-9),
             "walls": _curves_where(gmsh, lambda x, y: y < 1e-9 or y > 0.41 - 1e-9),
             "cylinder": cyl, "interface": iface, "clamp": clamp},
            {"A": (0.6, 0.2), "front": (0.15, 0.2)})
    return TaggedMesh(tm.mesh, tm.points, {"h_solid": h_solid, "h_fluid": h_fluid, "h_near": h_near})


@dataclass(frozen=True)
class FinGeometry:
    """The flapping-fin tank, in metres (planar, horizontal plane).

    Lab frame: origin at the clamp edge on the fin's mid-line at rest, x along
    the fin towards its free end.

    Attributes
    ----------
    free_length : float, m
        Fin length outside the connector (105 mm strip minus the clamped part).
    thickness : float, m
    clamp_length : float, m
        Length held between the rigid connectors (modelled as rigid).
    connector_thickness : float, m
        Overall width of the connector block (two tongue depressors + fin).
    axis : (2,) tuple, m
        Servo rotation axis in the lab frame.
    tank : (4,) tuple, m
        x0, x1, y0, y1 of the tank region.
    """

    free_length: float = 0.090
    thickness: float = 0.002
    clamp_length: float = 0.015
    connector_thickness: float = 0.006
    axis: tuple = (-0.015, 0.0)
    tank: tuple = (-0.12, 0.30, -0.16, 0.16)


def fin_tank(geom: FinGeometry = FinGeometry(), h_fin: float = 0.001, h_far: float = 0.02,
             h_wake: float | None = None) -> TaggedMesh:
    """Tank with a rigid connector block and the elastic fin attached to it.

    Parameters
    ----------
    geom : FinGeometry
    h_fin : float, m
        Element size on the fin (the fin gets about thickness/h_fin elements
        across).
    h_far : float, m
        Far-field size.
    h_wake : float, m, optional
        Size in the box around the fin's swept region (default 2·h_fin).
    """
    g = geom
    if g.free_length <= 0 or g.thickness <= 0 or g.connector_thickness <= g.thickness:
        raise InputError("fin geometry: need free_length > 0 and connector thicker than the fin")
    h_wake = 2.5 * h_fin if h_wake is None else h_wake
    L, t2, c2 = g.free_length, g.thickness / 2, g.connector_thickness / 2
    with _Gmsh() as gmsh:
        gmsh.model.add("fin")
        occ = gmsh.model.occ
        x0, x1, y0, y1 = g.tank
        tank = occ.addRectangle(x0, y0, 0.0, x1 - x0, y1 - y0)
        conn = occ.addRectangle(-g.clamp_length - 0.005, -c2, 0.0, g.clamp_length + 0.005, 2 * c2)
        pts = [occ.addPoint(*xy, 0.0) for xy in [(0, -t2), (L, -t2), (L, 0.0), (L, t2), (0, t2)]]
        lines = [occ.addLine(pts[i], pts[(i + 1) % 5]) for i in range(5)]
        fin = occ.addPlaneSurface([occ.addCurveLoop(lines)])
        (fluid,), _ = occ.cut([(2, tank)], [(2, conn), (2, fin)], removeTool=False)
        occ.remove([(2, conn)], recursive=True)
        occ.fragment([fluid], [(2, fin)])
        occ.synchronize()
        surfs = [t for _, t in gmsh.model.getEntities(2)]
        solid = [s for s in surfs if _inside_box(gmsh, s, (-1e-9, L + 1e-9, -t2 - 1e-9, t2 + 1e-9))]
        fluid_s = [s for s in surfs if s not in solid]
        eps = 1e-9
        clamp = _curves_where(gmsh, lambda x, y: abs(x) < eps and abs(y) < t2 + eps)
        iface = _curves_where(gmsh, lambda x, y: (0 < x < L + eps and abs(abs(y) - t2) < eps)
                              or (abs(x - L) < eps and abs(y) < t2 + eps))
        connector = _curves_where(gmsh, lambda x, y: -g.clamp_length - 0.005 - eps < x < eps
                                  and abs(y) < c2 + eps and not (abs(x) < eps and abs(y) < t2 + eps))
        walls = _curves_where(gmsh, lambda x, y: min(abs(x - x0), abs(y - y0), abs(y - y1)) < eps)
        opening = _curves_where(gmsh, lambda x, y: abs(x - x1) < eps)
        reach = L * np.sin(np.radians(25)) + 0.01
        _size_field(gmsh, iface + connector, h_fin, h_far, 0.003, 0.12,
                    box=(-0.01, L + 0.06, -reach, reach, h_wake))
        tm = _extract(gmsh, {"fluid": fluid_s, "solid": solid},
                      {"walls": walls, "open": opening, "connector": connector, "interface": iface, "clamp": clamp},
                      {"A": (L, 0.0)})
    return TaggedMesh(tm.mesh, tm.points, {"h_fin": h_fin, "h_far": h_far, "h_wake": h_wake,
                                           "geometry": g})


@dataclass(frozen=True)
class BellGeometry:
    """Cross-section of the jellyfish-like bell in r-z (m), axisymmetric.

    The mid-surface is the paraboloid ``z = -height (r / radius)^2`` (apex at
    the origin, margin ``height`` below it), the shell has a uniform
    ``thickness`` and a flat margin face. Diameter 0.21 m is the thesis'
    value; the profile, height, thickness, centre radius and tank are
    assumptions (the fabricated bell has six fin-like segments joined by thin
    membranes; an axisymmetric shell smears them out).

    Attributes
    ----------
    radius : float, m          bell radius (D / 2)
    height : float, m          apex-to-margin drop of the mid-surface (CAD shape)
    thickness : float, m
    centre_radius : float, m   Mold Star 30 for r < centre_radius, Ecoflex 30 beyond
    string_r : float, m        radial position of the string attachment (thesis: 35.4 mm)
    string_half : float, m     half length of the attachment line
    tank : (3,) tuple, m       r_max, z_min, z_max of the water
    """

    radius: float = 0.105
    height: float = 0.04
    thickness: float = 0.003
    centre_radius: float = 0.05
    string_r: float = 0.0354
    string_half: float = 0.002
    tank: tuple = (0.30, -0.35, 0.20)

    def mid(self, r):
        """Mid-surface points (2, n) and unit upward normals (2, n) at radii ``r`` (m)."""
        r = np.asarray(r, float)
        z = -self.height * (r / self.radius) ** 2
        dz = -2 * self.height * r / self.radius ** 2
        n = np.array([-dz, np.ones_like(r)]) / np.hypot(dz, 1.0)
        return np.array([r, z]), n

    def surface(self, r, side: int):
        """Upper (side = +1) or lower (-1) surface points (2, n) at mid-surface radii ``r``."""
        x, n = self.mid(r)
        return x + side * 0.5 * self.thickness * n

    def lower_param(self, r_target: float) -> float:
        """Mid-surface radius whose lower-surface point lies at radius ``r_target``."""
        s = np.linspace(0.0, self.radius, 4001)
        return float(np.interp(r_target, self.surface(s, -1)[0], s))

    def check(self):
        s0, s1 = self.string_r - self.string_half, self.string_r + self.string_half
        z0, z1 = self.tank[1], self.tank[2]
        ok = (0 < self.thickness < 0.2 * self.radius and self.height >= 0 and self.string_half > 0
              and 2 * self.thickness < s0 and s1 < self.centre_radius < self.radius - 2 * self.thickness
              and self.tank[0] > self.radius + 0.02 and z0 < -self.height - 0.02 and z1 > 0.02)
        if not ok:
            raise InputError("bell geometry: need 0 < thickness << radius, the string line inside the centre "
                             "region, and the tank larger than the bell")


def _spline_through(geo, pts, first=None, last=None):
    """A geo spline through (2, n) points, reusing given end point tags; returns (curve, first, last)."""
    tags = [geo.addPoint(x, y, 0.0) for x, y in pts.T[1 if first else 0: -1 if last else None]]
    tags = ([first] if first else []) + tags + ([last] if last else [])
    return geo.addSpline(tags) if len(tags) > 2 else geo.addLine(*tags), tags[0], tags[-1]


def bell_tank(geom: BellGeometry = BellGeometry(), h_bell: float = 0.0015, h_far: float = 0.03,
              h_wake: float | None = None, n_curve: int = 24) -> TaggedMesh:
    """The bell cross-section in a water tank (r-z half plane, r >= 0).

    Parameters
    ----------
    geom : BellGeometry
    h_bell : float, m
        Element size on the bell (about thickness / h_bell elements across).
    h_far : float, m
        Far-field size.
    h_wake : float, m, optional
        Size in the box around the bell and under it (default 3·h_bell).
    n_curve : int
        Spline points per bell surface segment.

    Returns
    -------
    TaggedMesh
        Points ``A`` (margin, mid-surface), ``string`` (centre of the
        attachment line), ``apex`` (mid-surface on the axis).
    """
    g = geom
    g.check()
    h_wake = 3.0 * h_bell if h_wake is None else h_wake
    R, t = g.radius, g.thickness
    s_a, s_b = g.lower_param(g.string_r - g.string_half), g.lower_param(g.string_r + g.string_half)
    rc = g.centre_radius
    seg = lambda a, b, side: g.surface(np.linspace(a, b, n_curve), side)  # noqa: E731
    rt, z0, z1 = g.tank
    with _Gmsh() as gmsh:
        gmsh.model.add("bell")
        geo = gmsh.model.geo
        # bell: lower surface (axis -> string -> centre split -> margin), upper surface, faces
        lo = [seg(0, s_a, -1), seg(s_a, s_b, -1), seg(s_b, rc, -1), seg(rc, R, -1)]
        up = [seg(0, rc, +1), seg(rc, R, +1)]
        c_lo, p = [], None
        for k, pts in enumerate(lo):
            c, a, p = _spline_through(geo, pts, first=p)
            c_lo.append(c)
            if k == 0:
                p_lo0 = a
            if k == 2:
                p_lo_rc = p
        p_lo_R = p
        c_up0, p_up0, p_up_rc = _spline_through(geo, up[0])
        c_up1, _, p_up_R = _spline_through(geo, up[1], first=p_up_rc)
        apex = geo.addLine(p_lo0, p_up0)
        split = geo.addLine(p_lo_rc, p_up_rc)
        tip = geo.addPoint(*g.mid(np.array([R]))[0][:, 0], 0.0)  # the margin point A is a vertex
        cap = [geo.addLine(p_lo_R, tip), geo.addLine(tip, p_up_R)]
        centre = geo.addPlaneSurface([geo.addCurveLoop([c_lo[0], c_lo[1], c_lo[2], split, -c_up0, -apex])])
        margin = geo.addPlaneSurface([geo.addCurveLoop([c_lo[3], *cap, -c_up1, -split])])
        # tank around it
        q = [geo.addPoint(*xy, 0.0) for xy in [(0, z0), (rt, z0), (rt, z1), (0, z1)]]
        bottom, side, top = geo.addLine(q[0], q[1]), geo.addLine(q[1], q[2]), geo.addLine(q[2], q[3])
        ax_hi, ax_lo = geo.addLine(q[3], p_up0), geo.addLine(p_lo0, q[0])
        loop = geo.addCurveLoop([bottom, side, top, ax_hi, c_up0, c_up1, -cap[1], -cap[0], -c_lo[3], -c_lo[2],
                                 -c_lo[1], -c_lo[0], ax_lo])
        fluid = geo.addPlaneSurface([loop])
        geo.synchronize()
        wet = [c_lo[0], c_lo[2], c_lo[3], *cap, c_up0, c_up1]
        zb = -g.height - 0.5 * t
        _size_field(gmsh, wet + [c_lo[1]], h_bell, h_far, 0.004, 0.15,
                    box=(0.0, R + 0.03, zb - 0.07, 0.5 * t + 0.03, h_wake))
        xs = g.surface(np.array([0.5 * (s_a + s_b)]), -1)[:, 0]
        tm = _extract(gmsh, {"fluid": [fluid], "centre": [centre], "margin": [margin]},
                      {"axis": [ax_hi, ax_lo], "apex": [apex], "walls": [side, top], "open": [bottom],
                       "bell": wet, "string": [c_lo[1]]},
                      {"A": tuple(g.mid(np.array([R]))[0][:, 0]), "string": tuple(xs), "apex": (0.0, 0.0)})
    m = tm.mesh
    sub = dict(m.subdomains)
    sub["solid"] = np.concatenate([sub["centre"], sub["margin"]])
    mesh = m.with_subdomains(sub)
    return TaggedMesh(mesh, tm.points, {"h_bell": h_bell, "h_far": h_far, "h_wake": h_wake, "geometry": g})
