"""The strip finite-element model: bases, dof layout, loads, residual and split tangent.

A :class:`StripModel` is built once (mesh, bases, forms, constant matrices)
and then evaluated at many states and moduli. Its unknown vector is
``x = [u, p]``: ``u`` the displacement dofs of the vector Q2 basis ``ub`` (m,
model frame) followed by, in the mixed formulation, the Q1 pressure dofs of
``pb`` (the volumetric multiplier **per unit E**, dimensionless; the pressure
in Pa is ``E * p``).

Everything internal is linear in E at fixed Poisson ratio::

    internal_force(x, E) = E * internal_force(x, 1)
    K_mat(x, E), K_geo(x, E) = E * K_mat(x, 1), E * K_geo(x, 1)

Model frame: the reference strip lies along +X from the clamp edge, mid-line
``Y = 0``. The lab frame of docs/internals.md is ``lab = R_lab @ model``:
identity for a sag test, a -90 degree rotation for a hanging (decay) strip.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu
from scipy.spatial import cKDTree
from skfem import Basis, ElementQuad1, ElementQuad2, ElementVector, FacetBasis, asm

from ..errors import InputError
from .forms import body_force_form, make_forms, mass_form, point_fields, traction_form
from .kinematics import check_plane
from .materials import make_law
from .mesh import StripMesh, default_divisions, strip_mesh

__all__ = ["StripModel", "State", "ORIENTATIONS", "FORMULATIONS"]

ORIENTATIONS = {"sag": np.eye(2), "decay": np.array([[0.0, 1.0], [-1.0, 0.0]])}
FORMULATIONS = ("mixed", "displacement")
_INTORDER = 4  # 3x3 Gauss points per element


@dataclass(frozen=True)
class State:
    """A solution of the strip model.

    Attributes
    ----------
    u : (n_u,) ndarray
        Displacement dofs, m, model frame, in ``StripModel.ub`` order.
    p : (n_p,) ndarray
        Pressure multiplier dofs per unit E (empty for the displacement formulation).
    """

    u: np.ndarray
    p: np.ndarray

    @property
    def x(self) -> np.ndarray:
        """The full unknown vector ``[u, p]``, (n_u + n_p,)."""
        return np.concatenate([self.u, self.p])


@dataclass(frozen=True, eq=False)
class StripModel:
    """Finite-element model of the free part of a clamped strip (see module doc).

    Build with :meth:`from_specimen` or :meth:`from_dimensions`.

    Attributes
    ----------
    strip : StripMesh
    material, formulation, plane, orientation : str
    nu, density_kg_m3, width_m : float
    law : NeoHookean or StVenantKirchhoff
        The law for E = 1 Pa.
    ub, pb : skfem.Basis
        Displacement (vector Q2) and pressure (Q1) bases; ``pb`` is None for
        the displacement formulation.
    n_u, n_p : int
        Numbers of displacement and pressure dofs; ``n_dofs = n_u + n_p``.
    clamped_dofs, free_dofs : ndarray of int
        Indices into ``x``: all displacement dofs on the clamp edge / the rest.
    midline_dofs : (n, 2) ndarray of int
        x- and y-displacement dofs of the mid-line nodes at ``strip.s_m``.
    tip_dofs : (2,) ndarray of int
        Displacement dofs of the tip mid-line node.
    R_lab : (2, 2) ndarray
        Rotation from the model frame to the lab frame.
    """

    strip: StripMesh
    material: str
    formulation: str
    plane: str
    orientation: str
    nu: float
    density_kg_m3: float
    width_m: float
    law: object
    ub: Basis
    pb: Basis | None
    n_u: int
    n_p: int
    clamped_dofs: np.ndarray
    free_dofs: np.ndarray
    midline_dofs: np.ndarray
    tip_dofs: np.ndarray
    R_lab: np.ndarray
    _forms: object = field(repr=False)
    _cache: dict = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------ construction
    @classmethod
    def from_dimensions(cls, length_m: float, thickness_m: float, *, nu: float,
                        density_kg_m3: float, material: str = "neo-hookean",
                        formulation: str = "mixed", plane: str = "strain",
                        orientation: str = "sag", nx: int | None = None, ny: int = 2,
                        element_size_m: float | None = None, width_m: float = 1.0,
                        kappa0: float = 0.0, clamp_edge=None,
                        x0_m: float = 0.0) -> "StripModel":
        """Model from raw numbers (SI).

        Parameters
        ----------
        length_m, thickness_m : float
            Free length and thickness, m.
        nu, density_kg_m3 : float
            Poisson ratio and density, kg/m^3.
        material : {"neo-hookean", "svk"}
        formulation : {"mixed", "displacement"}
        plane : {"strain", "stress", "axisymmetric"}
        orientation : {"sag", "decay"}
            Sets the lab frame (sag: strip along +x; decay: strip hangs along -y).
        nx, ny : int
            Elements along / across; ``nx`` defaults from ``element_size_m``
            (default 2 x thickness), ``ny`` even.
        width_m : float
            Out-of-plane width; tip loads are divided by it (forces, masses and
            matrices are per unit width). Default 1 m.
        kappa0 : float
            Uniform initial curvature, 1/m.
        clamp_edge : callable or None
            Curved clamp face ``c(Y) -> X offset`` (see :func:`strip_mesh`).
        x0_m : float
            Model-frame X of the clamp edge; in axisymmetry the inner radius
            (must be >= 0 there). Centerlines include it.
        """
        check_plane(plane)
        if formulation not in FORMULATIONS:
            raise InputError(f"formulation must be one of {list(FORMULATIONS)}, got {formulation!r}")
        if orientation not in ORIENTATIONS:
            raise InputError(f"orientation must be one of {list(ORIENTATIONS)}, got {orientation!r}")
        if not density_kg_m3 > 0:
            raise InputError(f"density must be > 0 kg/m^3, got {density_kg_m3}")
        if not width_m > 0:
            raise InputError(f"width must be > 0 m, got {width_m}")
        law = make_law(material, nu, plane)
        if nx is None:
            nx, ny = default_divisions(length_m, thickness_m, element_size_m, ny)
        if plane == "axisymmetric" and x0_m < 0:
            raise InputError(f"axisymmetric strip needs x0_m (inner radius) >= 0, got {x0_m}")
        strip = strip_mesh(length_m, thickness_m, nx, ny, kappa0, clamp_edge, x0_m)
        return cls._build(strip, law, material, formulation, plane, orientation,
                          float(nu), float(density_kg_m3), float(width_m))

    @classmethod
    def from_specimen(cls, spec, material: str = "neo-hookean", formulation: str = "mixed",
                      element_size_mm: float | None = None, plane: str | None = None,
                      ny: int = 2, kappa0_per_m: float = 0.0, nx=None) -> "StripModel":
        """Model of a specimen's free length (``spec.geometry.free_length_mm``).

        ``plane`` defaults to ``spec.plane`` (plane strain when width/thickness >= 5);
        the orientation follows ``spec.setup.test``. ``element_size_mm`` sets the
        default graded mesh; ``nx`` (int: uniform, or vertex positions in m)
        overrides it.
        """
        g = spec.geometry
        size_m = None if element_size_mm is None else element_size_mm * 1e-3
        return cls.from_dimensions(
            g.free_length_m, g.thickness_m, nu=spec.material.poisson,
            density_kg_m3=spec.material.density_kg_m3, material=material,
            formulation=formulation, plane=plane or spec.plane,
            orientation=spec.setup.test, nx=nx, ny=ny, element_size_m=size_m,
            width_m=g.width_m, kappa0=kappa0_per_m)

    @classmethod
    def _build(cls, strip, law, material, formulation, plane, orientation, nu, rho, width):
        mesh = strip.mesh
        ub = Basis(mesh, ElementVector(ElementQuad2()), intorder=_INTORDER)
        mixed = formulation == "mixed"
        pb = Basis(mesh, ElementQuad1(), intorder=_INTORDER) if mixed else None
        n_u, n_p = ub.N, (pb.N if mixed else 0)
        clamped = np.sort(ub.get_dofs("clamp").all())
        free = np.setdiff1d(np.arange(n_u + n_p), clamped)
        mid = _midline_dofs(ub, strip.reference_midline())
        forms = make_forms(law, plane == "axisymmetric", mixed)
        return cls(strip, material, formulation, plane, orientation, nu, rho, width, law,
                   ub, pb, n_u, n_p, clamped, free, mid, mid[-1].copy(),
                   ORIENTATIONS[orientation], forms)

    # ------------------------------------------------------------ basic info
    @property
    def n_dofs(self) -> int:
        """Total number of unknowns, n_u + n_p."""
        return self.n_u + self.n_p

    @property
    def dof_component(self) -> np.ndarray:
        """(n_u,) 0 for x-displacement dofs, 1 for y-displacement dofs."""
        if "comp" not in self._cache:
            comp = np.zeros(self.n_u, dtype=int)
            ub = self.ub
            comp[np.concatenate([ub.nodal_dofs[1], ub.facet_dofs[1], ub.interior_dofs[1]])] = 1
            self._cache["comp"] = comp
        return self._cache["comp"]

    @property
    def mixed(self) -> bool:
        return self.formulation == "mixed"

    @property
    def axisymmetric(self) -> bool:
        return self.plane == "axisymmetric"

    def zero_state(self) -> State:
        """The undeformed, stress-free state."""
        return State(np.zeros(self.n_u), np.zeros(self.n_p))

    def state_from_x(self, x: np.ndarray) -> State:
        """Split a full unknown vector into a :class:`State`."""
        x = np.asarray(x, float)
        return State(x[:self.n_u].copy(), x[self.n_u:].copy())

    # ------------------------------------------------------------ constant matrices
    def mass_matrix(self) -> sp.csr_matrix:
        """Consistent mass of the displacement block, (n_u, n_u), kg per unit width.

        (Per radian in axisymmetry.) Pad with zeros for the pressure rows if a
        full-size matrix is needed.
        """
        if "M" not in self._cache:
            self._cache["M"] = asm(mass_form(self.density_kg_m3, self.axisymmetric), self.ub).tocsr()
        return self._cache["M"]

    def load_vector(self, gravity: float = 9.81, gravity_angle_rad: float = 0.0,
                    tip_load_N=None) -> np.ndarray:
        """External dead load at full load fraction, (n_dofs,), N per unit width.

        Parameters
        ----------
        gravity : float
            Magnitude, m/s^2 (>= 0).
        gravity_angle_rad : float
            Gravity is ``g (sin a, -cos a)`` in the lab frame (a > 0 tilts it
            toward +x).
        tip_load_N : (2,) array_like or None
            Total force on the tip end face, lab frame, N (divided by
            ``width_m``; distributed uniformly over the tip face).
        """
        b_lab = gravity * np.array([np.sin(gravity_angle_rad), -np.cos(gravity_angle_rad)])
        b = self.R_lab.T @ b_lab * self.density_kg_m3
        gx, gy = self._unit_loads("body")
        f = b[0] * gx + b[1] * gy
        if tip_load_N is not None:
            t = np.asarray(tip_load_N, float).reshape(-1)
            if t.shape != (2,) or not np.all(np.isfinite(t)):
                raise InputError(f"tip_load_N must be two finite numbers (N), got {tip_load_N!r}")
            t = self.R_lab.T @ t / self.width_m
            tx, ty = self._unit_loads("tip")
            f = f + t[0] * tx + t[1] * ty
        return np.concatenate([f, np.zeros(self.n_p)])

    def _unit_loads(self, kind: str):
        key = "unit_" + kind
        if key not in self._cache:
            if kind == "body":
                form, basis = body_force_form(self.axisymmetric), self.ub
                vecs = [asm(form, basis, bx=1.0, by=0.0), asm(form, basis, bx=0.0, by=1.0)]
            else:
                fb = FacetBasis(self.strip.mesh, self.ub.elem, facets="tip", intorder=_INTORDER)
                form = traction_form(self.axisymmetric)
                vx = asm(form, fb, tx=1.0, ty=0.0)
                vy = asm(form, fb, tx=0.0, ty=1.0)
                area = vx.sum() / 1.0  # ∫ w dA over the tip face (x-dofs sum to it)
                vecs = [vx / area, vy / area]  # 1 N total per unit width (per radian)
            self._cache[key] = vecs
        return self._cache[key]

    # ------------------------------------------------------------ state evaluation
    def fields(self, state: State) -> dict:
        """Quadrature-point fields of a state for E = 1 (see forms.point_fields)."""
        uf = self.ub.interpolate(state.u)
        pf = np.asarray(self.pb.interpolate(state.p)) if self.mixed else None
        x = self._cache.get("X")
        if x is None:
            x = self._cache["X"] = np.asarray(self.ub.global_coordinates())
        return point_fields(self.law, uf, pf, x, self.axisymmetric, self.mixed)

    @staticmethod
    def _kw(fl: dict) -> dict:
        keep = ("F", "S", "Cinv", "G", "p", "g", "P", "FG")
        return {k: a for k, a in fl.items() if k in keep or k.startswith("fib_")}

    def internal_force(self, state: State, E: float, fl: dict | None = None) -> np.ndarray:
        """Internal force ``E * f(x; 1)``, (n_dofs,); pressure rows carry the constraint."""
        kw = self._kw(fl if fl is not None else self.fields(state))
        r = asm(self._forms.residual_u, self.ub, **kw)
        if self.mixed:
            r = np.concatenate([r, asm(self._forms.residual_p, self.pb, **kw)])
        return E * r

    def residual(self, state: State, E: float, load_fraction: float = 1.0,
                 load: np.ndarray | None = None, **load_kw) -> np.ndarray:
        """Out-of-balance force ``internal - load_fraction * load``, (n_dofs,).

        ``load`` defaults to ``load_vector(**load_kw)``. Clamped rows are not zeroed.
        """
        if load is None:
            load = self.load_vector(**load_kw)
        return self.internal_force(state, E) - load_fraction * load

    def _pressure_blocks(self, kw):
        f = self._forms
        Kup = asm(f.coupling_up, self.pb, self.ub, **kw)
        if "Kpp" not in self._cache:
            self._cache["Kpp"] = asm(f.pressure_pp, self.pb)
        return Kup, self._cache["Kpp"]

    def _saddle(self, Kuu, kw):
        if not self.mixed:
            return Kuu.tocsr()
        Kup, Kpp = self._pressure_blocks(kw)
        return sp.bmat([[Kuu, Kup], [Kup.T, Kpp]], format="csr")

    def tangent(self, state: State, E: float):
        """Split tangent ``(K_mat, K_geo)``, each (n_dofs, n_dofs) csr, N/m per unit width.

        ``K_mat`` is the material tangent with the pressure blocks of the mixed
        formulation (symmetric saddle-point matrix); ``K_geo`` is the
        initial-stress (geometric) stiffness, nonzero in the displacement block
        only. ``K_mat + K_geo`` is the Newton tangent. Rayleigh damping's beta
        multiplies ``K_mat`` (docs/internals.md, Conventions).
        """
        kw = self._kw(self.fields(state))
        Kmat = self._saddle(asm(self._forms.material_uu, self.ub, **kw), kw)
        Kgeo = asm(self._forms.geometric_uu, self.ub, **kw)
        Kgeo = sp.block_diag([Kgeo, sp.csr_matrix((self.n_p, self.n_p))], format="csr")
        return E * Kmat, E * Kgeo

    def tangent_total(self, state: State, E: float, fl: dict | None = None) -> sp.csr_matrix:
        """Newton tangent ``K_mat + K_geo`` in one assembly pass, (n_dofs, n_dofs)."""
        kw = self._kw(fl if fl is not None else self.fields(state))
        return E * self._saddle(asm(self._forms.tangent_uu, self.ub, **kw), kw)

    # ------------------------------------------------------------ linear algebra helpers
    def factor_free(self, K: sp.spmatrix):
        """LU factor of ``K`` restricted to the free dofs (scipy SuperLU)."""
        f = self.free_dofs
        return splu(K[f][:, f].tocsc())

    def solve_free(self, K_or_lu, rhs: np.ndarray) -> np.ndarray:
        """Solve ``K x = rhs`` with x = 0 on the clamped dofs; returns (n_dofs,)."""
        lu = K_or_lu if hasattr(K_or_lu, "solve") else self.factor_free(K_or_lu)
        out = np.zeros(self.n_dofs)
        out[self.free_dofs] = lu.solve(np.asarray(rhs, float)[self.free_dofs])
        return out

    def condense_pressure(self, K: sp.spmatrix) -> np.ndarray:
        """Schur complement ``K_uu - K_up K_pp^-1 K_pu`` of a saddle matrix, dense (n_u, n_u).

        For the displacement formulation returns ``K`` as a dense array. Dense
        output: meant for the small strip meshes (n_u ~ 10^3).
        """
        K = sp.csr_matrix(K)
        n = self.n_u
        if not self.mixed:
            return K.toarray()
        Kuu, Kup, Kpu, Kpp = K[:n, :n], K[:n, n:], K[n:, :n], K[n:, n:]
        X = splu(Kpp.tocsc()).solve(Kpu.toarray())
        return Kuu.toarray() - Kup @ X

    # ------------------------------------------------------------ output
    def centerline_mm(self, state: State | np.ndarray, s_mm=None) -> np.ndarray:
        """Deformed mid-line in the lab frame, (n, 2) ndarray, mm.

        At the mid-line nodes ``self.s_mm`` by default, or at arc lengths
        ``s_mm`` (mm, 0 ... free length) by the quadratic element
        interpolation along the mid-line (exact for the FE field). Accepts a
        State or a dof vector of length n_u or n_dofs.
        """
        u = state.u if isinstance(state, State) else np.asarray(state)
        nodes = self.strip.reference_midline() + u[self.midline_dofs]
        if s_mm is not None:
            nodes = self.midline_weights(s_mm) @ nodes
        return nodes @ self.R_lab.T * 1e3

    def midline_displacement_mm(self, vec: np.ndarray, s_mm=None) -> np.ndarray:
        """A dof vector's mid-line values rotated to the lab frame, (n, 2), mm per unit.

        ``s_mm`` as in :meth:`centerline_mm`.
        """
        vals = np.asarray(vec)[self.midline_dofs]
        if s_mm is not None:
            vals = self.midline_weights(s_mm) @ vals
        return vals @ self.R_lab.T * 1e3

    def midline_weights(self, s_mm) -> np.ndarray:
        """Interpolation matrix from the mid-line nodes to arc lengths ``s_mm``, (m, n).

        Quadratic Lagrange weights on each element's (vertex, midpoint, vertex).

        Raises
        ------
        InputError
            ``s_mm`` not a 1-D array inside [0, free length].
        """
        s = np.asarray(s_mm, float).reshape(-1) * 1e-3
        L = self.strip.length_m
        if not np.all(np.isfinite(s)) or np.any(s < -1e-9 * L) or np.any(s > L * (1 + 1e-9)):
            raise InputError(f"s_mm must lie in [0, {L * 1e3:.6g}] mm")
        Xv = self.strip.s_m[0::2]
        e = np.clip(np.searchsorted(Xv, s, side="right") - 1, 0, Xv.size - 2)
        xi = 2.0 * (s - Xv[e]) / (Xv[e + 1] - Xv[e]) - 1.0
        W = np.zeros((s.size, self.strip.s_m.size))
        rows = np.arange(s.size)
        W[rows, 2 * e] = 0.5 * xi * (xi - 1.0)
        W[rows, 2 * e + 1] = 1.0 - xi ** 2
        W[rows, 2 * e + 2] = 0.5 * xi * (xi + 1.0)
        return W

    @property
    def s_mm(self) -> np.ndarray:
        """Reference arc length of the mid-line samples from the clamp edge, (n,), mm."""
        return self.strip.s_m * 1e3


def _midline_dofs(ub: Basis, ref: np.ndarray) -> np.ndarray:
    """(n, 2) x/y dof indices of ub at the reference mid-line points ``ref`` (n, 2)."""
    xd = np.concatenate([ub.nodal_dofs[0], ub.facet_dofs[0], ub.interior_dofs[0]])
    yd = np.concatenate([ub.nodal_dofs[1], ub.facet_dofs[1], ub.interior_dofs[1]])
    locs = ub.doflocs[:, xd].T
    dist, idx = cKDTree(locs).query(ref)
    scale = np.ptp(locs[:, 0]) + np.ptp(locs[:, 1])
    if np.max(dist) > 1e-9 * scale:
        raise RuntimeError("mid-line nodes not found in the mesh")
    return np.stack([xd[idx], yd[idx]], axis=1)
