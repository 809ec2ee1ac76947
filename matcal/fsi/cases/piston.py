"""Piston–cylinder starting jet and its vortex-ring formation number (Gharib, Rambod & Shariff 1998).

Axisymmetric, fluid only, fixed mesh (x = r, y = z). A tube of inner
diameter D and wall thickness ``wall`` ends at z = 0 and reaches down to
z = -``tube_length``; the piston is the tube's bottom cross-section, where
a uniform velocity U_p(t) is prescribed (trapezoidal program with
half-cosine ramps of ``ramp`` times the stroke time). Outside the tube the
bottom (z = -tube_length, r > D/2 + wall) and the tube walls are no-slip,
the side r = ``tank_radius`` is a slip wall, the top is traction-free.

Formation number (Gharib et al. 1998): the stroke ratio L/D = int U_p dt / D
at which the circulation discharged so far equals the circulation of the
leading ring after pinch-off (here: when last seen separated from the
trailing jet). The total is the circulation of omega_theta > 0 (the jet's
sign) in z > 0; the leading ring is the part of it beyond the deepest
minimum of the axial profile gamma(z) = int omega_theta+ dz-slices between
the ring's peak (the most downstream maximum above 0.3 of the largest) and
the maximum before it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from ..coupling import MonolithicFSI
from ..fluid import FluidProperties
from ..meshing import TaggedMesh
from ..vortex import azimuthal_vorticity, cell_moments

__all__ = ["PistonSetup", "PistonResult", "piston_tank", "build", "run", "ring_split", "formation_number"]


@dataclass(frozen=True)
class PistonSetup:
    """Geometry (m), piston program and fluid of the starting-jet case.

    ``stroke_ratio`` L/D of the piston; ``u_piston`` (m/s) plateau speed;
    ``ramp``: fraction of the stroke time in each half-cosine ramp;
    ``t_after``: run time after the piston stops, in stroke times.
    Re = u_piston D / nu (1000 by default).
    """

    diameter: float = 0.02
    wall: float = 0.00125
    tube_length: float = 0.04
    tank_radius: float = 0.1
    tank_top: float = 0.14
    stroke_ratio: float = 8.0
    u_piston: float = 0.05
    ramp: float = 0.05
    t_after: float = 0.3
    fluid: FluidProperties = FluidProperties(rho=1000.0, nu=1e-6)
    theta: float = 0.55

    @property
    def stroke_s(self) -> float:
        """Duration of the piston stroke, s (plateau + the two ramps at mean half speed)."""
        return self.stroke_ratio * self.diameter / self.u_piston / (1.0 - self.ramp)

    def velocity(self, t: float) -> float:
        """Piston speed U_p(t), m/s."""
        T, tr = self.stroke_s, self.ramp * self.stroke_s
        if t <= 0.0 or t >= T:
            return 0.0
        if t < tr:
            return 0.5 * self.u_piston * (1.0 - np.cos(np.pi * t / tr))
        if t > T - tr:
            return 0.5 * self.u_piston * (1.0 - np.cos(np.pi * (T - t) / tr))
        return self.u_piston

    def stroke(self, t: float) -> float:
        """Piston displacement L(t) = int_0^t U_p dt, m (closed form of the program)."""
        T, tr, U = self.stroke_s, self.ramp * self.stroke_s, self.u_piston
        t = min(max(t, 0.0), T)
        def ramp_up(s):
            return 0.5 * U * (s - tr / np.pi * np.sin(np.pi * s / tr))
        if t < tr:
            return ramp_up(t)
        if t <= T - tr:
            return ramp_up(tr) + U * (t - tr)
        return 2 * ramp_up(tr) + U * (T - 2 * tr) - ramp_up(T - t)


#: element size at the exit (m) and time steps per stroke
RESOLUTIONS = {"coarse": dict(h=0.002, steps_per_stroke=100), "medium": dict(h=0.00125, steps_per_stroke=160)}


def _grid(a: float, b: float, h: float) -> np.ndarray:
    n = max(1, int(round((b - a) / h)))
    return np.linspace(a, b, n + 1)


def _graded(a: float, b: float, h0: float, growth: float = 1.25) -> np.ndarray:
    """Points from a to b, first step h0 growing geometrically."""
    x, h = [a], h0
    while x[-1] + h < b - 0.5 * h:
        x.append(x[-1] + h)
        h *= growth
    x.append(b)
    return np.array(x)


def piston_tank(setup: PistonSetup, h: float) -> TaggedMesh:
    """Structured triangle mesh of the tube and tank, fine (h) around the exit and the jet.

    Boundaries: axis, piston (tube bottom), nozzle (both faces and the lip of the tube wall),
    bottom (tank floor outside the tube), side (r = tank_radius), top.
    """
    from skfem import MeshTri

    R, e, L = 0.5 * setup.diameter, setup.wall, setup.tube_length
    if not (e > 0 and L > 0 and setup.tank_radius > R + e and setup.tank_top > 2 * setup.diameter):
        raise InputError("piston tank: needs wall > 0, tube_length > 0, tank_radius > D/2 + wall, "
                         "tank_top > 2 D")
    r_fine = 2.5 * R
    r = np.unique(np.concatenate([_grid(0.0, R, h), [R + e], _grid(R + e, r_fine, h)[1:],
                                  _graded(r_fine, setup.tank_radius, h)[1:]]))
    z_fine = min(setup.tank_top, 6.0 * setup.diameter)
    z = np.unique(np.concatenate([_grid(-L, 0.0, 2 * h), _grid(0.0, z_fine, h)[1:],
                                  _graded(z_fine, setup.tank_top, h)[1:] if setup.tank_top > z_fine else []]))
    m = MeshTri.init_tensor(r, z)
    c = m.p[:, m.t].mean(axis=1)
    wall = (c[0] > R) & (c[0] < R + e) & (c[1] < 0.0)
    m = m.remove_elements(np.flatnonzero(wall))
    tol = 1e-9
    top, side = setup.tank_top, setup.tank_radius
    m = m.with_subdomains({"fluid": np.arange(m.nelements)}).with_boundaries({
        "axis": lambda x: x[0] < tol,
        "piston": lambda x: (np.abs(x[1] + L) < tol) & (x[0] < R + tol),
        "bottom": lambda x: (np.abs(x[1] + L) < tol) & (x[0] > R + e - tol),
        "side": lambda x: np.abs(x[0] - side) < tol,
        "top": lambda x: np.abs(x[1] - top) < tol,
        "nozzle": lambda x: (x[0] > R - tol) & (x[0] < R + e + tol) & (x[1] < tol) & (x[1] > -L + tol),
    })
    return TaggedMesh(m)


def build(setup: PistonSetup = PistonSetup(), resolution="coarse"):
    """The solver of the case at rest. Returns (fsi, tmesh)."""
    res = RESOLUTIONS[resolution] if isinstance(resolution, str) else dict(resolution)
    tm = piston_tank(setup, res["h"])

    def piston(t, X):
        d = np.zeros_like(X)
        v = np.zeros_like(X)
        v[1] = setup.velocity(t)
        return d, v

    def still(t, X):
        return np.zeros_like(X), np.zeros_like(X)

    dt = setup.stroke_s / res["steps_per_stroke"]
    fsi = MonolithicFSI(tm, setup.fluid, None, {"piston": piston, "nozzle": still, "bottom": still},
                        dt=dt, theta=setup.theta, axisymmetric=True, symmetry=("axis", "side"))
    return fsi, tm


def _jet_vorticity(fsi):
    """omega_theta (nel,), cell moments and centroids (2, nel) of the current state."""
    mesh = fsi.bv.mesh
    nd = fsi.bv.nodal_dofs
    x, v = mesh.p, fsi.v[nd]
    return azimuthal_vorticity(x, mesh.t, v), cell_moments(x, mesh.t), x[:, mesh.t].mean(axis=1)


def ring_split(omega, moments, centre, dz: float) -> tuple[float, float, float]:
    """Total jet circulation in z > 0 and the leading ring's share.

    Parameters
    ----------
    omega : (nel,) 1/s; moments : :func:`cell_moments`; centre : (2, nel) m
    dz : float, m      slice width of the axial profile gamma(z)

    Returns
    -------
    total : float, m^2/s       circulation of omega > 0 in z > 0
    ring : float, m^2/s        the part beyond the cut (the whole total when no minimum separates a ring)
    z_cut : float, m           where the ring was cut off (0 when not separated)
    """
    pos = (omega > 0) & (centre[1] > 0)
    g = omega * moments["area"] * pos
    total = float(g.sum())
    if total <= 0:
        return 0.0, 0.0, 0.0
    edges = np.arange(0.0, centre[1].max() + dz, dz)
    prof = np.histogram(centre[1], bins=edges, weights=g)[0]
    peaks = [k for k in range(1, len(prof) - 1)
             if prof[k] >= prof[k - 1] and prof[k] >= prof[k + 1] and prof[k] > 0.3 * prof.max()]
    if not peaks or peaks[-1] < 2:
        return total, total, 0.0
    k_peak = peaks[-1]  # the leading ring: the most downstream strong maximum
    k_from = peaks[-2] if len(peaks) > 1 else 0
    k_cut = k_from + int(np.argmin(prof[k_from:k_peak]))
    if prof[k_cut] > 0.5 * prof[k_peak] or k_cut == 0:
        return total, total, 0.0  # no trough: the ring is still fed by the jet
    z_cut = float(edges[k_cut] + 0.5 * dz)
    return total, float(g[centre[1] > z_cut].sum()), z_cut


def formation_number(stroke_over_d: np.ndarray, total: np.ndarray, ring_final: float) -> float:
    """L/D at which the discharged circulation first reaches the final ring circulation (NaN-free:
    the last L/D when it never does, flagged by the caller)."""
    k = np.flatnonzero(np.asarray(total) >= ring_final)
    if k.size == 0:
        return float(stroke_over_d[-1])
    i = int(k[0])
    if i == 0:
        return float(stroke_over_d[0])
    a, b = total[i - 1], total[i]
    w = (ring_final - a) / (b - a) if b > a else 1.0
    return float(stroke_over_d[i - 1] + w * (stroke_over_d[i] - stroke_over_d[i - 1]))


@dataclass(frozen=True)
class PistonResult:
    """Time series of the run and its formation number.

    t_s, stroke_over_d, total_m2_s, ring_m2_s, z_cut_m : (n,) ndarrays (one per step)
    formation : float            L/D at which the total reached the separated ring's circulation
    separated : bool             a trough cut the ring off the trailing jet at some step
    n_dofs : int; wall_s : float
    """

    t_s: np.ndarray
    stroke_over_d: np.ndarray
    total_m2_s: np.ndarray
    ring_m2_s: np.ndarray
    z_cut_m: np.ndarray
    formation: float
    separated: bool
    n_dofs: int
    wall_s: float


def run(setup: PistonSetup = PistonSetup(), resolution="coarse", progress=None) -> PistonResult:
    """Run the starting jet to ``(1 + t_after)`` stroke times; circulations after every step."""
    import time

    fsi, tm = build(setup, resolution)
    res = RESOLUTIONS[resolution] if isinstance(resolution, str) else dict(resolution)
    n = int(round((1.0 + setup.t_after) * res["steps_per_stroke"]))
    t0 = time.perf_counter()
    rows = []
    for k in range(1, n + 1):
        info = fsi.step()
        om, mo, c = _jet_vorticity(fsi)
        total, ring, zc = ring_split(om, mo, c, 2 * res["h"])
        rows.append((info.t, setup.stroke(info.t) / setup.diameter, total, ring, zc))
        if progress is not None:
            progress(info, rows[-1])
    a = np.array(rows)
    sep = np.flatnonzero(a[:, 4] > 0)
    ring_final = a[sep[-1], 3] if sep.size else a[-1, 3]  # the ring's circulation when last seen separated
    F = formation_number(a[:, 1], a[:, 2], ring_final)
    return PistonResult(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], F, bool(sep.size), fsi.n_dofs,
                        time.perf_counter() - t0)
