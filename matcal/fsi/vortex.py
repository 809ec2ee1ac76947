"""Vortex measures of axisymmetric FSI fields: circulation, centroid, ring impulse.

Coordinates as in the axisymmetric solver: x = r >= 0, y = z. The azimuthal
vorticity is

    omega_theta = d v_r / dz - d v_z / dr        (1/s)

(minus the in-plane curl that :func:`matcal.fsi.output.vorticity` returns and
the frames plot), so that a ring travelling towards +z has omega_theta > 0.
On each triangle it is the curl of the P1 interpolant of the vertex
velocities (constant per cell); the moments of r over a triangle are exact.

Measures of a set of cells (``lobe``): circulation Gamma = int omega dA (m^2/s,
the meridional half-plane), centroid (int omega r dA, int omega z dA) / Gamma,
and the axial ring impulse (Saffman, per unit density multiplied by rho)

    I_z = pi rho int omega_theta r^2 dA          (kg m/s = N s)

over the fluid. For a bell whose jet points to -z (apex up) the starting
vortex shed at the margin in contraction has omega_theta < 0 and the
stopping vortex formed under the bell in relaxation has omega_theta > 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["VortexLobe", "azimuthal_vorticity", "cell_moments", "lobe", "ring_impulse", "frame_measures",
           "solver_measures", "vortex_row", "series_from_pvd", "impulse_rate", "run_vortex", "VORTEX_COLUMNS", "write_vortex_csv"]

VORTEX_COLUMNS = ("t_s", "start_circulation_m2_s", "start_r_mm", "start_z_mm",
                  "stop_circulation_m2_s", "stop_r_mm", "stop_z_mm", "impulse_z_N_s")


@dataclass(frozen=True)
class VortexLobe:
    """One signed vorticity region.

    Attributes
    ----------
    circulation : float, m^2/s     int omega_theta dA over the lobe (signed)
    r, z : float, m                vorticity-weighted centroid (NaN-free: 0 when the lobe is empty)
    area : float, m^2
    """

    circulation: float
    r: float
    z: float
    area: float


def azimuthal_vorticity(x: np.ndarray, tri: np.ndarray, v: np.ndarray) -> np.ndarray:
    """omega_theta = dv_r/dz - dv_z/dr per triangle, (nel,) 1/s.

    Parameters
    ----------
    x : (2, nv) ndarray, m        vertex positions (r, z), current configuration
    tri : (3, nel) int ndarray
    v : (2, nv) ndarray, m/s      vertex velocities (v_r, v_z)
    """
    from .output import vorticity

    return -vorticity(x, tri, v)


def cell_moments(x: np.ndarray, tri: np.ndarray) -> dict:
    """Exact moments of each triangle: ``area``, ``r1 = int r dA``, ``r2 = int r^2 dA``, ``z1 = int z dA``.

    Returns
    -------
    dict of (nel,) ndarrays, m^2, m^3, m^4, m^3
    """
    r, z = x[0][tri], x[1][tri]  # (3, nel)
    area = 0.5 * np.abs((r[1] - r[0]) * (z[2] - z[0]) - (r[2] - r[0]) * (z[1] - z[0]))
    rs = r.sum(axis=0)
    r2 = area / 6.0 * (np.sum(r ** 2, axis=0) + r[0] * r[1] + r[0] * r[2] + r[1] * r[2])
    return {"area": area, "r1": area * rs / 3.0, "r2": r2, "z1": area * z.sum(axis=0) / 3.0}


def lobe(omega: np.ndarray, moments: dict, cells: np.ndarray, sign: int, floor: float = 0.0) -> VortexLobe:
    """Circulation and centroid of the cells of ``cells`` whose vorticity has the given sign.

    Parameters
    ----------
    omega : (nel,) ndarray, 1/s
    moments : dict from :func:`cell_moments`
    cells : (n,) int or (nel,) bool ndarray       where to look (e.g. a window at the margin)
    sign : {+1, -1}
    floor : float, 1/s                             ignore |omega| below it (numerical noise)
    """
    idx = np.flatnonzero(cells) if np.asarray(cells).dtype == bool else np.asarray(cells, dtype=np.int64)
    w = omega[idx]
    keep = idx[(np.sign(w) == sign) & (np.abs(w) > floor)]
    if keep.size == 0:
        return VortexLobe(0.0, 0.0, 0.0, 0.0)
    wk = omega[keep]
    gam = float(np.sum(wk * moments["area"][keep]))
    r = float(np.sum(wk * moments["r1"][keep]) / gam)
    z = float(np.sum(wk * moments["z1"][keep]) / gam)
    return VortexLobe(gam, r, z, float(moments["area"][keep].sum()))


def ring_impulse(omega: np.ndarray, moments: dict, cells, rho: float) -> float:
    """Axial impulse I_z = pi rho int omega_theta r^2 dA over ``cells``, N s."""
    idx = np.flatnonzero(cells) if np.asarray(cells).dtype == bool else np.asarray(cells, dtype=np.int64)
    return float(np.pi * rho * np.sum(omega[idx] * moments["r2"][idx]))


def frame_measures(x, tri, v, fluid_cells, margin_rz, window_m: float, rho: float, jet: int = -1) -> dict:
    """The starting and stopping vortex near the margin and the ring impulse of one frame.

    Parameters
    ----------
    x : (2, nv) ndarray, m; tri : (3, nel); v : (2, nv) ndarray, m/s
    fluid_cells : (nel,) bool ndarray
    margin_rz : (2,) array, m                 current margin position
    window_m : float, m                        half-width of the square window centred on the margin
    rho : float, kg/m^3
    jet : {-1, +1}
        Direction of the jet along z (the bell, apex up: -1). The starting
        vortex has omega_theta of sign ``jet``, the stopping vortex the other.

    Returns
    -------
    dict with the :data:`VORTEX_COLUMNS` but ``t_s`` (SI; positions in mm)
    """
    om = azimuthal_vorticity(x, tri, v)
    mo = cell_moments(x, tri)
    c = x[:, tri].mean(axis=1)
    near = fluid_cells & (np.abs(c[0] - margin_rz[0]) < window_m) & (np.abs(c[1] - margin_rz[1]) < window_m)
    floor = 1e-3 * float(np.abs(om[fluid_cells]).max()) if fluid_cells.any() else 0.0
    start, stop = lobe(om, mo, near, jet, floor), lobe(om, mo, near, -jet, floor)
    return {"start_circulation_m2_s": start.circulation, "start_r_mm": 1e3 * start.r, "start_z_mm": 1e3 * start.z,
            "stop_circulation_m2_s": stop.circulation, "stop_r_mm": 1e3 * stop.r, "stop_z_mm": 1e3 * stop.z,
            "impulse_z_N_s": ring_impulse(om, mo, fluid_cells, rho)}


def solver_measures(fsi, margin_rz, window_m: float, jet: int = -1) -> dict:
    """:func:`frame_measures` of the current state of a solver (its fluid cells, vertex velocities).

    Parameters
    ----------
    fsi : MonolithicFSI (or a remeshed one)   positions and velocities in the lab frame
    margin_rz : (2,) array, m; window_m : float, m; jet : {-1, +1}   see :func:`frame_measures`
    """
    from .output import vertex_fields

    mesh = fsi.bv.mesh
    f = vertex_fields(fsi)
    fluid = np.ones(mesh.nelements, bool)
    if "solid" in mesh.subdomains:
        fluid[mesh.subdomains["solid"]] = False
    return frame_measures(f["x"], mesh.t, f["v"], fluid, np.asarray(margin_rz, float), window_m,
                          fsi.fluid.rho, jet)


def vortex_row(t_s: float, measures: dict) -> list[str]:
    """One ``vortex.csv`` line (:data:`VORTEX_COLUMNS`) as formatted cells."""
    return [f"{t_s:.6f}"] + [f"{measures[k]:.9g}" for k in VORTEX_COLUMNS[1:]]


def series_from_pvd(pvd, margin_of_t, window_m: float, rho: float, jet: int = -1) -> list[dict]:
    """:func:`frame_measures` of every frame of a VTK series written by a run.

    Parameters
    ----------
    pvd : path of the ``.pvd`` file (its ``vtu`` frames carry ``velocity`` and the ``solid`` cell flag;
        the mesh may change between frames, e.g. after a remesh)
    margin_of_t : callable ``t (s) -> (2,) array (m)``   the margin position (e.g. from ``margin.csv``)
    window_m, rho, jet : see :func:`frame_measures`

    Returns
    -------
    list of dicts with the :data:`VORTEX_COLUMNS`, one per frame, in time order
    """
    import meshio

    from .output import read_pvd

    rows = []
    for t, path in read_pvd(pvd):
        m = meshio.read(path)
        x, tri = m.points[:, :2].T, m.cells_dict["triangle"].T
        fluid = np.asarray(m.cell_data["solid"][0]) == 0
        v = m.point_data["velocity"][:, :2].T
        margin = np.asarray(margin_of_t(t), dtype=float)
        rows.append(dict(t_s=t, **frame_measures(x, tri, v, fluid, margin, window_m, rho, jet)))
    return rows


def impulse_rate(t_s: np.ndarray, impulse: np.ndarray) -> np.ndarray:
    """dI/dt by second-order differences on a non-uniform time grid, (n,) N (needs n >= 3)."""
    return np.gradient(np.asarray(impulse, float), np.asarray(t_s, float), edge_order=2)


def write_vortex_csv(path, rows: list[dict], force: bool = False) -> None:
    """``vortex.csv`` (:data:`VORTEX_COLUMNS`), written atomically; an existing file only with ``force``."""
    from ..atomic import atomic_write_text

    lines = [",".join(VORTEX_COLUMNS)]
    lines += [",".join(vortex_row(row["t_s"], row)) for row in rows]
    atomic_write_text(path, "\n".join(lines) + "\n", force=force)


def _csv_columns(path) -> dict:
    """The numeric columns of a run's CSV (header line, comma-separated) as float arrays."""
    import pandas as pd

    df = pd.read_csv(path)
    return {c: df[c].to_numpy(float) for c in df.columns if pd.api.types.is_numeric_dtype(df[c])}


def run_vortex(run_dir, window_m: float, rho: float, jet: int = -1, force: bool = False,
               name: str = "vortex.csv") -> list[dict]:
    """Vortex measures per frame of a bell run directory (``bell.pvd`` + ``margin.csv``) written to
    ``run_dir / name``, rows returned.

    The margin position of each frame is interpolated in time from
    ``margin.csv`` (margin_r_mm, margin_z_mm). A bell run writes its own
    per-step ``vortex.csv``; a per-frame file beside it takes another ``name``.

    Raises
    ------
    InputError
        The directory lacks ``bell.pvd`` or ``margin.csv``, or ``name`` exists without ``force``.
    """
    from pathlib import Path

    from ..errors import InputError

    run = Path(run_dir)
    for need in ("bell.pvd", "margin.csv"):
        if not (run / need).is_file():
            raise InputError(f"{run}: no {need} (not the output directory of a bell run)")
    mc = _csv_columns(run / "margin.csv")

    def margin(t):
        return 1e-3 * np.array([np.interp(t, mc["t_s"], mc["margin_r_mm"]),
                                np.interp(t, mc["t_s"], mc["margin_z_mm"])])

    rows = series_from_pvd(run / "bell.pvd", margin, window_m, rho, jet)
    write_vortex_csv(run / name, rows, force=force)
    return rows
