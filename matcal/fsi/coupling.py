"""Monolithic ALE fluid-structure interaction (velocity-based, one Newton loop).

Unknowns on one triangle mesh with ``fluid`` and ``solid`` subdomains:

* ``v`` — P2 velocity on the *whole* mesh: fluid velocity in the fluid,
  solid velocity in the solid. Being one continuous field, velocity
  continuity on the interface holds by shared dofs, and the momentum rows
  of interface dofs add the fluid and solid contributions, so the traction
  balance is the weak form itself (no interface terms).
* ``p`` — P1 fluid pressure (dofs touched by fluid elements only).
* ``u`` — P2 displacement, *not* an unknown of the linear systems: in the
  solid it follows from the velocity through the time-stepping rule
  ``u = u_old + dt v_th`` and in the fluid it is the mesh extension of
  :mod:`matcal.fsi.ale` (one back-solve per Newton iterate).

Time stepping: the one-leg theta scheme (theta = 1/2 is the implicit
midpoint rule, second order; theta slightly above 1/2 damps the highest
frequencies). Solid rows (total Lagrangian, matcal.solid's laws and forms
reused unchanged, displacement formulation):

    M_s (v - v_old)/dt + E r_u(u_th) + C v_th - f_grav = 0,
    u_th = u_old + theta dt v_th,     v_th = theta v + (1 - theta) v_old,

with the damping ``C = alpha M_s + beta E K_mat(u_th)`` (Rayleigh) or
``tau E K_mat(u_th)`` (Kelvin-Voigt). Fluid rows: :mod:`matcal.fsi.fluid` on
the new mesh configuration with mesh velocity ``w = (u_m - u_m,old)/dt``.

Axisymmetric problems (``axisymmetric=True``): x = r >= 0, y = z, no swirl.
Fluid and solid integrals are per radian (weight r: the current radius in
the fluid, the reference radius in the total-Lagrangian solid, whose hoop
stretch is 1 + u_r/R); ``symmetry`` names the boundaries on the axis, where
only the radial velocity and the radial mesh displacement are held at 0.
The solid may be several subdomains with their own properties
(``solid={name: SolidProperties}``); every solid region moves its dofs.

Mixed u-p solid (``mixed=True``): each solid region gets its own P1
multiplier unknowns (:mod:`matcal.fsi.solidblock`), a dof block after the
fluid pressure, and its rows come from ``make_forms(law, axisymmetric,
mixed=True)``; this removes the volumetric locking of the displacement
formulation at nu -> 1/2. Off by default.

Newton: exact Jacobian in (v, p) for fixed mesh geometry; the derivative of
the fluid forms with respect to the mesh position is left out (the mesh is
updated at every iterate, so the converged state is the fully coupled
one). The factorised Jacobian is reused across iterations and time steps
while the residual contracts fast enough.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from skfem import Basis, ElementTriP1, ElementTriP2, ElementVector

from ..errors import ConvergenceError, InputError
from .ale import MeshMotion
from .fluidasm import FluidAssembler
from .linsolve import factorize, resolve_backend
from .solidregion import SolidProperties, SolidRegion, StepInfo, solid_region
from .fluid import (FluidProperties, Interpolator, jacobian_forms, point_fields, radial_dofs, residual_forms,
                    shape_fields, shape_forms)

__all__ = ["SolidProperties", "StepInfo", "MonolithicFSI", "SolidRegion"]

log = logging.getLogger(__name__)


def _clock() -> tuple:
    """(wall s, process CPU s) now, for :attr:`MonolithicFSI.timing`."""
    return time.perf_counter(), time.process_time()


@dataclass
class MonolithicFSI:
    """Time stepper of the monolithic ALE FSI problem.

    Parameters
    ----------
    tmesh : TaggedMesh
        Mesh with subdomains ``fluid`` (and optionally ``solid``).
    fluid : FluidProperties
    solid : SolidProperties, dict of subdomain name -> SolidProperties, or None
        A plain SolidProperties is the subdomain ``solid``; a dict gives a
        multi-material body (each named subdomain must exist in the mesh).
    motion : dict of boundary name -> callable ``f(t, X) -> (disp, vel)``
        Prescribed displacement (m) and velocity (m/s), each (2, n), of the
        boundary dofs at reference positions ``X`` (2, n). A key
        ``"point:NAME"`` prescribes the two dofs of the named vertex
        ``tmesh.points[NAME]`` only (e.g. a string acting at one point, the
        body free to rotate about it). Fluid velocity and
        mesh displacement are set there (solid boundaries: the solid's).
        Boundaries not named are traction-free for the fluid; the mesh is held
        fixed on every outer boundary.
    dt : float, s
    theta : float
        One-leg theta (0.5 = midpoint rule).
    pin_pressure : bool
        Fix one pressure dof (closed domains without a traction-free boundary).
    axisymmetric : bool
        x = r >= 0, y = z; fluid and solid forms r-weighted (per radian), solid
        kinematics with the hoop stretch; :meth:`force` is then in N.
    symmetry : tuple of str
        Boundaries on the axis r = 0: only the radial velocity and the radial
        mesh displacement are held at 0, the axial ones are free (fluid and
        solid dofs alike). A named boundary off the axis gets v_r = 0 only
        (a slip wall r = const, or a parallel outflow z = const) and its mesh
        stays fully held. Planar problems may use it for a symmetry plane x = 0.
    shape_derivative : bool
        Newton matrix with the derivative of the fluid forms with respect to
        the mesh (through the solid velocity and the mesh extension, whose
        interior dofs join the linear systems as extra unknowns). Off by
        default: the systems are then those of the frozen-mesh matrix.
    mixed : bool
        Mixed u-p solid: a solid-only P1 pressure per solid region
        (:mod:`matcal.fsi.solidblock`; multiplier per unit E at the theta
        point, in ``ps``) and the forms of ``make_forms(..., mixed=True)``.
        Off by default (displacement formulation).
    body : matcal.fsi.body.AxialBody or None
        A rigid frame free to move along the axis: one extra unknown (its
        velocity U, last in the Newton vector) carrying the dofs of
        ``body.carried`` and, with ``translate_mesh``, the whole mesh
        (:mod:`matcal.fsi.body`). ``self.body_state`` holds U and Z.
    predictor : {"constant", "linear"}
        Start of each step's Newton iteration: the last converged velocity and
        pressure ("constant", default) or their linear extrapolation from the
        last two steps ("linear"; the first step of a solver, and the first after
        a step of another size, start constant). Prescribed and fixed dofs are set
        exactly either way; the converged state differs only within ``rtol``.
    solver : {"auto", "superlu", "pardiso"} or None
        Sparse direct solver of the Newton systems (:mod:`matcal.fsi.linsolve`);
        None: ``MATCAL_SPARSE_SOLVER`` or ``"auto"`` (MKL PARDISO when
        ``pypardiso`` is installed, else SuperLU). The mesh extension, factorised
        once, keeps SuperLU (:class:`matcal.fsi.ale.MeshMotion`).
    assembly : {"cached", "forms"}
        Fluid residual and Newton blocks from the mesh's cached quadrature data
        (:class:`matcal.fsi.fluidasm.FluidAssembler`, default) or by scikit-fem from
        the forms of :mod:`matcal.fsi.fluid` (the definition; equal to round-off).

    Attributes
    ----------
    timing : dict of str -> float, s
        Wall time spent so far in ``assembly`` (residuals and Newton matrices),
        ``factorize``, ``solve`` (Newton back-solves) and ``mesh`` (mesh
        extension and quality check), and the counts ``residuals``,
        ``factorizations``, ``solves``; for benchmarks/fsi.py.
    """

    tmesh: object
    fluid: FluidProperties
    solid: SolidProperties | None
    motion: dict
    dt: float
    theta: float = 0.5
    pin_pressure: bool = False
    chi: float = 1.0
    guard: float = 0.05
    rtol: float = 1e-7
    maxiter: int = 25
    vscale: float = 1e-4
    anderson: int = 8
    max_halvings: int = 3
    refactor_after: int = 10
    predictor: str = "constant"
    axisymmetric: bool = False
    symmetry: tuple = ()
    shape_derivative: bool = False
    mixed: bool = False
    body: object = None
    solver: str | None = None
    assembly: str = "cached"
    t: float = 0.0
    _lu: object = field(default=None, repr=False)

    def __post_init__(self):
        mesh = self.tmesh.mesh
        sub = mesh.subdomains
        fe = sub["fluid"]
        ev = ElementVector(ElementTriP2())
        self.bv = Basis(mesh, ev)
        self.bvf = Basis(mesh, ev, elements=fe)
        self.bpf = Basis(mesh, ElementTriP1(), elements=fe, quadrature=self.bvf.quadrature)
        self.nv, self.np_ = self.bv.N, self.bpf.N
        self._ip = Interpolator(self.bvf)
        if self.assembly not in ("cached", "forms"):
            raise InputError(f"fluid assembly must be 'cached' or 'forms', got {self.assembly!r}")
        self._fa = FluidAssembler(self.bvf, self.bpf, self._ip) if self.assembly == "cached" else None
        self.symmetry = tuple(self.symmetry)
        self.solver = resolve_backend(self.solver)
        if self.predictor not in ("constant", "linear"):
            raise InputError(f"Newton predictor must be 'constant' or 'linear', got {self.predictor!r}")
        self.timing = dict(assembly=0.0, factorize=0.0, solve=0.0, mesh=0.0, residuals=0, factorizations=0,
                           solves=0, cpu=dict(assembly=0.0, factorize=0.0, solve=0.0, mesh=0.0))
        if self.axisymmetric and mesh.p[0].min() < -1e-9 * float(np.ptp(mesh.p[0])):
            raise InputError(f"axisymmetric mesh has nodes at r = x < 0 (smallest x {mesh.p[0].min():.3g} m)")
        points = getattr(self.tmesh, "points", None) or {}
        for name in list(self.motion) + list(self.symmetry):
            if name.startswith("point:") and name in self.motion:
                if name[6:] not in points:
                    raise InputError(f"named vertex {name[6:]!r} is not in the mesh (has {sorted(points)})")
            elif name not in (mesh.boundaries or {}):
                raise InputError(f"boundary {name!r} is not in the mesh (has {sorted(mesh.boundaries or {})})")
        self.regions = self._init_solid(mesh, ev, sub)
        self.pblocks = ()
        if self.mixed and self.regions:
            from .solidblock import pressure_blocks
            self.pblocks = pressure_blocks(mesh, self.regions)
        self.nps = sum(b.n * (2 if b.rate_offset >= 0 else 1) for b in self.pblocks)
        # Dirichlet sets
        self._bc = {name: (self.bv.nodal_dofs[:, points[name[6:]]] if name.startswith("point:")
                           else self.bv.get_dofs(name).all()) for name in self.motion}
        bc_v = np.unique(np.concatenate([d for d in self._bc.values()] or [np.zeros(0, int)]))
        self.symmetry_dofs = np.setdiff1d(radial_dofs(self.bv, self.symmetry), bc_v)
        p_fluid = np.unique(self.bpf.element_dofs)
        p_fixed = np.setdiff1d(np.arange(self.np_), p_fluid)
        if self.pin_pressure:
            p_fixed = np.union1d(p_fixed, p_fluid[:1])
        self.fixed = np.concatenate([np.union1d(bc_v, self.symmetry_dofs), self.nv + p_fixed])
        self.free = np.setdiff1d(np.arange(self.nv + self.np_ + self.nps), self.fixed)
        mesh_fixed = np.unique(np.concatenate([self.solid_dofs, self._outer_mesh_dofs(mesh), bc_v,
                                               self.symmetry_dofs]))
        self.mesh_motion = MeshMotion(self.bv, fe, mesh_fixed, chi=self.chi, guard=self.guard)
        self.v = np.zeros(self.nv)
        self.vo = np.zeros(self.nv)
        self.u = np.zeros(self.nv)
        self.p = np.zeros(self.np_)
        self.ps = np.zeros(self.nps)
        self.jmin = 1.0
        self._rf = np.zeros(self.nv)
        self._stale = True
        self._prescribe(self.t, self.v, self.u)
        self._init_body(mesh_fixed)

    @property
    def motion_dofs(self) -> dict:
        """Velocity dofs (indices into ``v``) each ``motion`` key prescribes, ``{key: (n,) int array}``."""
        return dict(self._bc)

    def _init_body(self, mesh_fixed) -> None:
        """The free body's dofs: carried axial velocity dofs, translated mesh dofs, its unknown."""
        from .body import BodyState, carried_dofs

        self._rv = np.zeros(self.nv)
        self.body_state = None
        if self.body is None:
            self._ib = None
            return
        self.body.check(self.motion, self.shape_derivative)
        if self.pblocks and any(r.alpha for r in self.regions):
            raise InputError("a free body with a mixed u-p solid and Rayleigh alpha damping is not implemented")
        self.body_state = BodyState(float(self.body.u0))
        self._cdofs = carried_dofs(self._bc, self.body.carried)
        moved = np.concatenate([self._bc[k] for k in self.body.carried])
        if self.body.translate_mesh:
            outer = np.setdiff1d(mesh_fixed, np.setdiff1d(self.solid_dofs, np.concatenate(list(self._bc.values()))))
            moved = np.union1d(moved, outer)
        self._frame = np.setdiff1d(moved[moved % 2 == 1], self.symmetry_dofs)
        #: frame position at which this mesh was made (a remeshed solver: Z at the remesh); the
        #: translated non-solid dofs move by Z - origin, the carried solid dofs by Z (their
        #: prescribed displacement is from the solid's reference configuration)
        self._frame_origin = 0.0
        self._frame_solid = np.intersect1d(self._frame, self.solid_dofs)
        self._ib = self.nv + self.np_ + self.nps
        self.free = np.append(self.free, self._ib)
        self.v[self._cdofs] += self.body_state.U

    def _body_z(self, U) -> float:
        """Frame position (m) at the end of the step for the end velocity U."""
        b = self.body_state
        return b.Z + self.dt * (self.theta * U + (1 - self.theta) * b.U)

    # ------------------------------------------------------------------ setup
    def _init_solid(self, mesh, ev, sub) -> tuple:
        """Build the solid regions; set ``solid_dofs``, ``bvs`` and ``Ms`` (all regions together)."""
        if isinstance(self.solid, dict):
            spec = dict(self.solid)
            for name in spec:
                if name not in sub:
                    raise InputError(f"solid subdomain {name!r} is not in the mesh (has {sorted(sub)})")
        else:
            spec = {"solid": self.solid} if "solid" in sub and len(sub["solid"]) else {}
            if spec and self.solid is None:
                raise InputError("mesh has a solid subdomain but no solid properties were given")
        regions = tuple(solid_region(mesh, ev, name, props, sub[name], self.axisymmetric, self.mixed)
                        for name, props in spec.items() if len(sub[name]))
        self.solid_dofs = np.zeros(0, dtype=np.int64)
        if regions:
            elems = np.unique(np.concatenate([sub[r.name] for r in regions]))
            self.bvs = regions[0].basis if len(regions) == 1 else Basis(mesh, ev, elements=elems)
            self.solid_dofs = np.unique(self.bvs.element_dofs)
            self.Ms = regions[0].mass if len(regions) == 1 else sum(r.mass for r in regions).tocsr()
        return regions

    def _outer_mesh_dofs(self, mesh) -> np.ndarray:
        """Dofs of the outer boundary where the mesh is held: all, except the axial dofs of
        symmetry facets lying on x = 0 (there the mesh slides along the axis)."""
        outer = self.bv.get_dofs().all()
        if not self.symmetry:
            return outer
        sym_f = np.unique(np.concatenate([mesh.boundaries[n] for n in self.symmetry]))
        tol = 1e-9 * float(np.ptp(mesh.p[0]))
        on_axis = np.abs(mesh.p[0, mesh.facets[:, sym_f]]).max(axis=0) <= tol
        axis_f = sym_f[on_axis]
        rest = np.setdiff1d(mesh.boundary_facets(), axis_f)
        held = self.bv.get_dofs(facets=rest).all() if len(rest) else np.zeros(0, dtype=np.int64)
        axis_dofs = self.bv.get_dofs(facets=axis_f).all() if len(axis_f) else np.zeros(0, dtype=np.int64)
        return np.union1d(held, axis_dofs[axis_dofs % 2 == 0])

    def _prescribe(self, t, v, u):
        """Write the prescribed boundary velocity/displacement at time t into v, u."""
        for name, dofs in self._bc.items():
            X = self.bv.doflocs[:, dofs]
            disp, vel = self.motion[name](t, X)
            comp = dofs % 2
            k = np.arange(len(dofs))
            v[dofs] = np.asarray(vel)[comp, k]
            u[dofs] = np.asarray(disp)[comp, k]
        v[self.symmetry_dofs] = 0.0
        u[self.symmetry_dofs] = 0.0

    def _tick(self, phase: str, t0) -> None:
        """Add the wall and process CPU time since ``t0 = _clock()`` to ``timing[phase]``."""
        w, c = _clock()
        self.timing[phase] += w - t0[0]
        self.timing["cpu"][phase] += c - t0[1]

    # ------------------------------------------------------------ residuals
    def _kinematics(self, v, t_new, U=None):
        th, dt = self.theta, self.dt
        vth = th * v + (1 - th) * self.vo
        u = self.u.copy()
        sd = self.solid_dofs
        u[sd] = self.u[sd] + dt * vth[sd]
        if self._ib is not None:
            u[self._frame] = 0.0
        self._prescribe(t_new, np.zeros_like(v), u)
        if self._ib is not None:
            u[self._frame] += self._body_z(self.body_state.U if U is None else U) - self._frame_origin
            u[self._frame_solid] += self._frame_origin
        t0 = _clock()
        try:
            um, jmin = self.mesh_motion.update(u, t_new)
        finally:
            self._tick("mesh", t0)
        uth = self.u + th * (um - self.u)
        return vth, um, uth, jmin

    def _mixed_terms(self, v, vth, uth, ps, jac: bool):
        """Mixed solid regions: velocity rows (nv,), solid-pressure rows (nps,), Newton blocks."""
        from .solidblock import mixed_region_terms

        r, rp, blocks = np.zeros(self.nv), np.zeros(self.nps), None
        for reg, blk in zip(self.regions, self.pblocks):
            rv, rq, bl = mixed_region_terms(reg, blk, v, self.vo, vth, uth, ps, self.dt, self.theta,
                                            self.axisymmetric, jac)
            r, rp = r + rv, rp + rq
            if jac:
                blocks = bl if blocks is None else tuple(a + b for a, b in zip(blocks, bl))
        return r, rp, blocks

    def _solid_terms(self, v, vth, uth, jac: bool, U=None):
        """Residual (and Newton block) of all solid regions, summed.

        With a free body the mass-proportional damping acts on the velocity
        relative to its frame (material damping cannot brake a rigid motion);
        that U-dependence is left out of the Newton matrix (alpha theta dt
        against 1 of the mass term).
        """
        from ..solid.forms import point_fields as solid_fields

        th, dt, axi = self.theta, self.dt, self.axisymmetric
        r, A = np.zeros(self.nv), None
        va = vth
        if self._ib is not None:
            va = vth.copy()
            va[1::2] -= th * (self.body_state.U if U is None else U) + (1 - th) * self.body_state.U
        for reg in self.regions:
            E = reg.props.E
            fl = solid_fields(reg.law, reg.basis.interpolate(uth), None, reg.X, axi, False)
            kw = {k: a for k, a in fl.items() if isinstance(a, np.ndarray) and a.ndim >= 2}
            r += reg.mass @ ((v - self.vo) / dt) + E * reg.forms.residual_u.assemble(reg.basis, **kw)
            r -= reg.gravity_load
            Kmat = reg.forms.material_uu.assemble(reg.basis, **kw) if jac else None
            if reg.alpha:
                r += reg.alpha * (reg.mass @ va)
            if reg.beta:  # K_mat v_th: the matrix's action when the matrix itself is not needed
                r += reg.beta * E * (Kmat @ vth if jac else
                                     reg.forms.material_action.assemble(reg.basis, du=reg.basis.interpolate(vth), **kw))
            if jac:
                Kt = reg.forms.tangent_uu.assemble(reg.basis, **kw)
                Ak = reg.mass / dt + (th * th * dt * E) * Kt + th * (reg.alpha * reg.mass + reg.beta * E * Kmat)
                A = Ak if A is None else A + Ak
        return r, A

    def _fluid_fields(self, v, vth, um):
        c = getattr(self, "_vo_fields", None)  # value and gradient of vo, kept while vo is unchanged
        if c is None or not np.array_equal(c[0], self.vo):
            c = self._vo_fields = (self.vo.copy(), self._ip.value(self.vo), self._ip.gradient(self.vo))
        return point_fields(self.bvf, um, (um - self.u) / self.dt, v, self.vo, vth, self._ip, self.axisymmetric,
                            old=(self.theta, c[1], c[2]))

    def _fluid_terms(self, p, fw, jac: bool):
        """Fluid momentum (nv,) and continuity (np,) residuals; with ``jac`` also the blocks A, B."""
        fa, args = self._fa, (self.fluid, self.dt, self.theta, self.axisymmetric)
        A = B = None
        if fa is not None:
            rf, rp = fa.residual(self.fluid, self.dt, fw, fa.pressure(p), self.axisymmetric)
            if jac:
                A, B = fa.jacobian(self.fluid, self.dt, self.theta, fw, self.axisymmetric)
            return rf, rp, A, B
        r_v, r_p = residual_forms(*args)
        rf = r_v.assemble(self.bvf, p=np.asarray(self.bpf.interpolate(p)), **fw)
        rp = r_p.assemble(self.bpf, **fw)
        if jac:
            a_vv, b_pv = jacobian_forms(*args)
            A, B = a_vv.assemble(self.bvf, **fw), b_pv.assemble(self.bpf, self.bvf, **fw)
        return rf, rp, A, B

    def residual(self, v, p, t_new, jac=False, ps=None, U=None):
        """Residual (and optionally the Newton matrix) at the iterate (v, p[, ps][, U]).

        ``ps`` (nps,) are the solid-pressure unknowns of ``mixed=True`` (default
        ``self.ps``); R and K are then over (v, p, ps). With a ``body``, ``U``
        is its velocity (default the last converged one; ``v`` holds the
        carried dofs' velocities already) and R, K get its row last.
        """
        vth, um, uth, jmin = self._kinematics(v, t_new, U)
        t0 = _clock()
        fw = self._fluid_fields(v, vth, um)
        rf, rp, A, B = self._fluid_terms(p, fw, jac)
        R = np.concatenate([rf, rp])
        self._rf = rf
        K = None
        Ms = None
        if self.pblocks:
            rs, rps, Ms = self._mixed_terms(v, vth, uth, self.ps if ps is None else ps, jac)
            R[: self.nv] += rs
            R = np.concatenate([R, rps])
            if jac:
                A = A + Ms[0]
        elif self.regions:
            rs, As = self._solid_terms(v, vth, uth, jac, U) if self._ib is not None else \
                self._solid_terms(v, vth, uth, jac)
            R[: self.nv] += rs
            if jac:
                A = A + As
        if jac and self.shape_derivative:
            K = self._shape_matrix(A, B, fw, v, p, Ms)
        elif jac and Ms is not None:
            K = sp.bmat([[A, B, Ms[1]], [B.T, None, None], [Ms[2], None, Ms[3]]], format="csc")
        elif jac:
            K = sp.bmat([[A, B], [B.T, None]], format="csc")
        self._rv = R[: self.nv].copy()
        if self._ib is not None:
            from .body import augment

            s = 2.0 * np.pi if self.axisymmetric else 1.0
            U = self.body_state.U if U is None else U
            R, K = augment(R, K, self.nv, self._cdofs, self.body.mass_kg / s, self.body.force_N / s,
                           U, self.body_state.U, self.dt)
        self._tick("assembly", t0)
        self.timing["residuals"] += 1
        return R, K, um, jmin

    def _shape_matrix(self, A, B, fw, v, p, Ms=None):
        """Newton matrix with the mesh dependence, unknowns (v, p, interior mesh dofs).

        Mesh rows are the linearised extension K_II du_I + K_IS du_S = 0 with
        du_S = theta dt dv on the solid dofs; the fluid rows get the shape
        derivative S (:func:`matcal.fsi.fluid.shape_forms`) in the solid and
        interior mesh columns.
        """
        s_v, s_p = shape_forms(self.fluid, self.dt, self.theta, self.axisymmetric)
        f = shape_fields(fw, v, self._ip)
        pq = np.asarray(self.bpf.interpolate(p))
        Sv = s_v.assemble(self.bvf, p=pq, **f).tocsc()
        Sp = s_p.assemble(self.bvf, self.bpf, p=pq, **f).tocsc()
        mm = self.mesh_motion
        d = np.zeros(self.nv)
        d[self.solid_dofs] = self.theta * self.dt
        Dsd = sp.diags(d)
        I = mm.interior
        if Ms is not None:  # solid-pressure rows/columns: no mesh dependence (total Lagrangian)
            return sp.bmat([[A + Sv @ Dsd, B, Ms[1], Sv[:, I]],
                            [B.T + Sp @ Dsd, None, None, Sp[:, I]],
                            [Ms[2], None, Ms[3], None],
                            [mm.K_IB @ Dsd, None, None, mm.K_II]], format="csc")
        return sp.bmat([[A + Sv @ Dsd, B, Sv[:, I]],
                        [B.T + Sp @ Dsd, None, Sp[:, I]],
                        [mm.K_IB @ Dsd, None, mm.K_II]], format="csc")

    def _factorize(self, K):
        fr = self.free
        if self.shape_derivative:
            fr = np.concatenate([fr, self.nv + self.np_ + self.nps + np.arange(len(self.mesh_motion.interior))])
        t0 = _clock()
        self._lu = factorize(K[fr][:, fr], self.solver)
        self._tick("factorize", t0)
        self.timing["factorizations"] += 1

    def _solve(self, rhs):
        """Newton increment of the free (v, p) dofs for the residual ``-rhs`` restricted to them."""
        t0 = _clock()
        n = len(rhs)
        if self.shape_derivative:
            rhs = np.concatenate([rhs, np.zeros(len(self.mesh_motion.interior))])
        x = self._lu.solve(rhs)[:n]
        self._tick("solve", t0)
        self.timing["solves"] += 1
        return x

    # ------------------------------------------------------------------ step
    def step(self) -> StepInfo:
        """Advance one time step ``dt``; a step that does not converge is retried
        as two half steps (at most ``max_halvings`` times nested).

        Raises
        ------
        ConvergenceError
            Still no convergence (or the mesh guard) at the smallest sub-step;
            the state is left at the last converged time.
        """
        t0 = time.perf_counter()
        info = self._advance(self.dt, 0)
        return StepInfo(info.t, info.iterations, info.factorized, info.jmin, info.residual,
                        time.perf_counter() - t0)

    def _advance(self, dt: float, depth: int) -> StepInfo:
        dt_full = self.dt
        self.dt = dt
        try:
            return self._newton_step()
        except ConvergenceError as exc:
            if depth >= self.max_halvings:
                raise
            log.info("t=%.5f: %s; retrying as two steps of %.3g s", self.t, exc, dt / 2)
        finally:
            self.dt = dt_full
        self._stale = True
        a = self._advance(dt / 2, depth + 1)
        b = self._advance(dt / 2, depth + 1)
        self._stale = True  # the matrix was built for the half step
        return StepInfo(b.t, a.iterations + b.iterations, a.factorized + b.factorized,
                        min(a.jmin, b.jmin), b.residual, a.wall_s + b.wall_s)

    def _newton_step(self) -> StepInfo:
        """One time step: quasi-Newton with Anderson acceleration.

        The Newton matrix (exact in v, p at frozen mesh geometry) is factorised
        once and reused across iterations and steps; the missing mesh-geometry
        derivative makes the plain iteration converge linearly, and Anderson
        mixing of the last ``anderson`` increments restores fast convergence.
        It is refactorised after ``refactor_after`` iterations in one step or
        when an increment grows by more than 2x.
        """
        t0 = time.perf_counter()
        t_new = self.t + self.dt
        body = self._ib is not None
        x = np.concatenate([self.v, self.p, self.ps] + ([[self.body_state.U]] if body else []))
        hist = getattr(self, "_prev", None)
        if self.predictor == "linear" and hist is not None and hist[0] == self.dt:
            x[: self.nv + self.np_] += np.concatenate([self.v, self.p]) - hist[1]
        n1, n2 = self.nv + self.np_, self.nv + self.np_ + self.nps
        self._prescribe(t_new, x[: self.nv], np.zeros(self.nv))
        if body:
            vc = x[self._cdofs].copy()  # prescribed velocity relative to the frame
            x[self._cdofs] = vc + x[n2]
        nfact, dv, res = 0, np.inf, np.inf
        hist_x, hist_g = [], []
        fr = self.free
        xf, step, cuts = None, None, 0
        for it in range(1, self.maxiter + 1):
            need = self._lu is None or self._stale
            try:
                R, K, um, jmin = self.residual(x[: self.nv], x[self.nv:n1], t_new, jac=need, ps=x[n1:n2],
                                               U=x[n2] if body else None)
            except ConvergenceError:
                if step is None or cuts >= 4:
                    raise
                step, cuts = 0.5 * step, cuts + 1  # the iterate would invert the mesh: back-track
                x[fr] = xf + step
                if body:
                    x[self._cdofs] = vc + x[n2]
                hist_x, hist_g = [], []
                continue
            res = float(np.linalg.norm(R[fr]))
            if need:
                self._factorize(K)
                self._stale, nfact = False, nfact + 1
                hist_x, hist_g = [], []
            g = self._solve(-R[fr])
            xf = x[fr]
            hist_x.append(xf.copy())
            hist_g.append(g.copy())
            if len(hist_g) > 1:
                dG = np.array([hist_g[k + 1] - hist_g[k] for k in range(len(hist_g) - 1)]).T
                dX = np.array([hist_x[k + 1] - hist_x[k] for k in range(len(hist_x) - 1)]).T
                gam = np.linalg.lstsq(dG, g, rcond=None)[0]
                step = g - (dX + dG) @ gam
            else:
                step = g
            if len(hist_g) > self.anderson:
                hist_x.pop(0)
                hist_g.pop(0)
            x[fr] = xf + step
            if body:
                x[self._cdofs] = vc + x[n2]
            vfree = (fr < self.nv) | (fr == n2)
            dv_new = float(np.abs(step[vfree]).max())
            if it == self.refactor_after or (it > 4 and dv_new > 2.0 * dv):
                self._stale = True  # slow or diverging: the reused matrix is too far off
            dv = dv_new
            vref = max(np.abs(x[: self.nv]).max(), self.vscale)
            log.debug("t=%.5f it=%d |R|=%.3e |dv|=%.3e", t_new, it, res, dv)
            if dv <= self.rtol * vref:
                break
        else:
            self._stale = True
            raise ConvergenceError(f"FSI Newton did not converge at t = {t_new:.4f} s "
                                   f"({self.maxiter} iterations, |dv| = {dv:.2e} m/s); reduce the time step")
        if it >= self.refactor_after:
            self._stale = True  # start the next step with a fresh matrix
        v, p, ps = x[: self.nv].copy(), x[self.nv:n1].copy(), x[n1:n2].copy()
        _, um, _, jmin = self._kinematics(v, t_new, x[n2] if body else None)
        if body:
            self.body_state.Z, self.body_state.U = self._body_z(x[n2]), float(x[n2])
        self._vth = self.theta * v + (1 - self.theta) * self.vo  # the state the forces are taken at
        self._prev = (self.dt, np.concatenate([self.v, self.p])) if self.predictor == "linear" else None
        self.vo, self.v, self.p, self.ps, self.u = v.copy(), v, p, ps, um
        self.t, self.jmin = t_new, jmin
        return StepInfo(t_new, it, nfact, jmin, res, time.perf_counter() - t0)

    # ------------------------------------------------------------ outputs
    def force(self, boundaries) -> np.ndarray:
        """Fluid force on the body bounded by ``boundaries``, (2,).

        Volume-integral method: minus the fluid momentum residual summed over
        the body's boundary dofs, per component (valid at a converged step).
        Planar: N per unit depth. Axisymmetric: the per-radian residual times
        2 pi, ``[2 pi int t_r r ds (outward push, a diagnostic, not a net force),
        F_z = 2 pi int t_z r ds]`` in N.
        """
        names = [boundaries] if isinstance(boundaries, str) else list(boundaries)
        ix = np.unique(np.concatenate([self.bv.get_dofs(n).all() for n in names]))
        comp = ix % 2
        f = np.array([-self._rf[ix[comp == k]].sum() for k in (0, 1)])
        return 2.0 * np.pi * f if self.axisymmetric else f

    def surface_force(self, boundaries) -> np.ndarray:
        """The same force as :meth:`force`, (2,), as the surface integral of the fluid stress.

        ``sigma n`` on the current configuration (:func:`matcal.fsi.traction.surface_force`)
        at the state the momentum residual is taken at: theta-point velocity and
        pressure, end-of-step mesh. A comparison for :meth:`force` (valid after a step).
        """
        from .traction import surface_force

        names = [boundaries] if isinstance(boundaries, str) else list(boundaries)
        return surface_force(self.tmesh.mesh, names, self.tmesh.mesh.subdomains["fluid"], self._vth, self.p,
                             self.u, self.fluid.mu, self.axisymmetric)

    def state(self) -> dict:
        """The converged state the next step starts from (arrays copied), for a checkpoint.

        Keys ``t`` (s), ``v``, ``vo``, ``p``, ``ps``, ``u``; not for a free ``body``.
        """
        if self._ib is not None:
            raise InputError("a checkpoint of a run with a free body is not supported")
        return dict(t=np.float64(self.t), v=self.v.copy(), vo=self.vo.copy(), p=self.p.copy(), ps=self.ps.copy(),
                    u=self.u.copy())

    def restore(self, state: dict) -> None:
        """Continue from :meth:`state` of a solver on the same mesh and settings.

        Raises
        ------
        InputError
            The arrays do not fit this solver's unknowns (another mesh).
        """
        for k, n in (("v", self.nv), ("vo", self.nv), ("u", self.nv), ("p", self.np_), ("ps", self.nps)):
            if np.shape(state[k]) != (n,):
                raise InputError(f"checkpoint {k!r} has shape {np.shape(state[k])}, this solver needs ({n},): "
                                 "another mesh or solver settings")
        self.t = float(state["t"])
        self.v, self.vo, self.p = (np.array(state[k], dtype=float) for k in ("v", "vo", "p"))
        self.ps, self.u = np.array(state["ps"], dtype=float), np.array(state["u"], dtype=float)
        self._vth = self.v.copy()
        self._stale = True

    def reaction(self, key: str) -> np.ndarray:
        """Force (N; per unit depth in a planar problem) the prescribed motion ``key`` applies
        to the dofs it moves: the coupled momentum residual summed over them per component,
        ``(2,)`` (axisymmetric: times 2 pi; the radial entry is a diagnostic sum).
        Valid at a converged step."""
        ix = self._bc[key]
        f = np.array([self._rv[ix[ix % 2 == k]].sum() for k in (0, 1)])
        return 2.0 * np.pi * f if self.axisymmetric else f

    def displacement_at(self, vertex: int) -> np.ndarray:
        """Displacement (m) of a mesh vertex, (2,)."""
        return self.u[self.bv.nodal_dofs[:, vertex]]

    @property
    def n_dofs(self) -> int:
        """Unknowns of the Newton systems (velocity + fluid pressure [+ solid pressure], free)."""
        return len(self.free)
