"""Outputs of FSI runs: VTK (meshio) for ParaView, vorticity frames, MP4, tip plot.

All fields are written on the *current* (deformed) configuration at the mesh
vertices (the P2 mid-edge values are not exported). Vorticity is the curl of
the piecewise-linear vertex velocity on each deformed triangle (1/s, cell data).
matplotlib and cv2 are imported inside the functions that need them.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

__all__ = ["vertex_fields", "vorticity", "write_vtu", "vorticity_png", "tip_png", "frames_to_mp4"]

log = logging.getLogger(__name__)


def vertex_fields(fsi) -> dict:
    """Current vertex positions (2, nv) m, velocity (2, nv) m/s, displacement, pressure (nv,) Pa."""
    mesh = fsi.bv.mesh
    nd = fsi.bv.nodal_dofs
    u, v = fsi.u[nd], fsi.v[nd]
    p = np.zeros(mesh.nvertices)
    p[:] = fsi.p[fsi.bpf.nodal_dofs[0]]
    return {"x": mesh.p + u, "u": u, "v": v, "p": p}


def vorticity(x: np.ndarray, t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Curl of the P1 interpolant of vertex velocities on each triangle, (nel,) 1/s.

    Parameters
    ----------
    x : (2, nv) ndarray, m       vertex positions
    t : (3, nel) ndarray         triangles
    v : (2, nv) ndarray, m/s     vertex velocities
    """
    x0, x1, x2 = (x[:, t[i]] for i in range(3))
    d1, d2 = x1 - x0, x2 - x0
    det = d1[0] * d2[1] - d1[1] * d2[0]
    # gradient of a linear function with vertex values f: solve [d1 d2]^T g = [f1-f0, f2-f0]
    def grad(f):
        a, b = f[t[1]] - f[t[0]], f[t[2]] - f[t[0]]
        return (a * d2[1] - b * d1[1]) / det, (b * d1[0] - a * d2[0]) / det
    return grad(v[1])[0] - grad(v[0])[1]


def write_vtu(path, fsi) -> Path:
    """Write the current state as a VTK unstructured grid (meshio)."""
    import meshio

    f = vertex_fields(fsi)
    mesh = fsi.bv.mesh
    solid = np.zeros(mesh.nelements, dtype=np.int32)
    if "solid" in mesh.subdomains:
        solid[mesh.subdomains["solid"]] = 1
    pts = np.vstack([f["x"], np.zeros((1, mesh.nvertices))]).T
    m = meshio.Mesh(pts, [("triangle", mesh.t.T.astype(np.int64))],
                    point_data={"velocity": np.vstack([f["v"], np.zeros((1, mesh.nvertices))]).T,
                                "displacement": np.vstack([f["u"], np.zeros((1, mesh.nvertices))]).T,
                                "pressure": f["p"]},
                    cell_data={"vorticity": [vorticity(f["x"], mesh.t, f["v"])], "solid": [solid]})
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.vtu")
    meshio.write(tmp, m)
    tmp.replace(path)
    return path


def vorticity_png(path, fsi, geometry, title: str = "", vmax: float | None = None) -> Path:
    """Vorticity around the fin on the deformed mesh, solid in grey (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.tri import Triangulation

    f = vertex_fields(fsi)
    mesh = fsi.bv.mesh
    w = vorticity(f["x"], mesh.t, f["v"])
    solid = np.zeros(mesh.nelements, bool)
    if "solid" in mesh.subdomains:
        solid[mesh.subdomains["solid"]] = True
    L = geometry.free_length
    if vmax is None:  # robust colour range from the fluid cells in view
        cx = f["x"][0][mesh.t].mean(axis=0)
        view = (~solid) & (cx > -0.03) & (cx < L + 0.07)
        vmax = max(float(np.percentile(np.abs(w[view]), 99.5)) if view.any() else 1.0, 1.0)
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
    tri = Triangulation(f["x"][0] * 1e3, f["x"][1] * 1e3, mesh.t.T)
    wc = np.where(solid, np.nan, w)
    pc = ax.tripcolor(tri, facecolors=np.nan_to_num(wc), cmap="RdBu_r", vmin=-vmax, vmax=vmax)
    ts = Triangulation(f["x"][0] * 1e3, f["x"][1] * 1e3, mesh.t[:, solid].T)
    ax.tripcolor(ts, facecolors=np.ones(solid.sum()), cmap="Greys", vmin=0, vmax=1.2)
    ax.set_xlim(-30, (L + 0.07) * 1e3)
    ax.set_ylim(-55, 55)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"vorticity (1/s)  {title}")
    fig.colorbar(pc, ax=ax, shrink=0.8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def tip_png(path, t_s: np.ndarray, tip_mm: np.ndarray, rest_x_mm: float) -> Path:
    """Tip displacement vs time (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5), dpi=100)
    ax.plot(t_s, tip_mm[:, 1], label="y (lateral)")
    ax.plot(t_s, tip_mm[:, 0] - rest_x_mm, label="x - x_rest")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("tip displacement (mm)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def frames_to_mp4(path, frames, fps: int = 10) -> Path | None:
    """Assemble PNG frames into an MP4 with cv2.VideoWriter; None if the codec is missing."""
    import cv2

    first = cv2.imread(str(frames[0]))
    if first is None:
        return None
    h, w = first.shape[:2]
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp.mp4")
    vw = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    if not vw.isOpened():
        log.warning("no MP4 encoder available; vorticity frames kept as PNG only")
        return None
    for fr in frames:
        img = cv2.imread(str(fr))
        if img is not None and img.shape[:2] == (h, w):
            vw.write(img)
    vw.release()
    tmp.replace(path)
    return path
