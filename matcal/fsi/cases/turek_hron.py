"""Turek-Hron FSI benchmark (Turek & Hron 2006): an elastic flag behind a cylinder.

Channel 2.5 x 0.41 m, cylinder r = 0.05 m at (0.2, 0.2), St. Venant-Kirchhoff
flag 0.35 x 0.02 m (plane strain), tip point A = (0.6, 0.2). Parabolic
inflow with mean U, ramped by (1 - cos(pi t / 2)) / 2 for t < 2 s.
Drag and lift are the fluid force on cylinder + flag (volume-integral
method, N per unit depth); the surface integral of the fluid stress over the
same boundary is recorded next to it for comparison.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from ..coupling import MonolithicFSI, SolidProperties
from ..fluid import FluidProperties
from ..meshing import turek_hron

__all__ = ["CASES", "REFERENCE", "TimeSeries", "setup", "run", "save_checkpoint", "transfer_checkpoint"]

log = logging.getLogger(__name__)

#: Benchmark parameters: mean inflow U (m/s), solid density (kg/m^3), shear modulus (Pa).
CASES = {
    "FSI1": dict(U=0.2, rho_s=1000.0, mu_s=0.5e6),
    "FSI2": dict(U=1.0, rho_s=10000.0, mu_s=0.5e6),
    "FSI3": dict(U=2.0, rho_s=1000.0, mu_s=2.0e6),
}

#: Published values (Turek & Hron 2006): steady FSI1, and mean +- amplitude [frequency Hz].
REFERENCE = {
    "FSI1": dict(ux=0.0227e-3, uy=0.8209e-3, drag=14.294, lift=0.7637),
    "FSI2": dict(ux=(-14.58e-3, 12.44e-3, 3.8), uy=(1.23e-3, 80.6e-3, 2.0)),
    "FSI3": dict(ux=(-2.69e-3, 2.53e-3, 10.9), uy=(1.48e-3, 34.38e-3, 5.3),
                 drag=(457.3, 22.66, 10.9), lift=(2.22, 149.78, 5.3)),
}


@dataclass(frozen=True)
class TimeSeries:
    """Benchmark history.

    Attributes
    ----------
    t : (n,) ndarray, s
    tip : (n, 2) ndarray, m     displacement of point A
    force : (n, 2) ndarray, N/m drag, lift on cylinder + flag (volume-integral reaction)
    iterations : (n,) ndarray   Newton iterations per step
    wall_s : (n,) ndarray       wall time per step
    n_dofs : int
    n_elements : int
    force_surface : (n, 2) ndarray, N/m   the same force as the surface integral of sigma n
    """

    t: np.ndarray
    tip: np.ndarray
    force: np.ndarray
    iterations: np.ndarray
    wall_s: np.ndarray
    n_dofs: int
    n_elements: int
    force_surface: np.ndarray


def _inlet(U: float):
    def motion(t, X):
        ramp = 0.5 * (1.0 - np.cos(np.pi * t / 2.0)) if t < 2.0 else 1.0
        vel = np.zeros_like(X)
        vel[0] = ramp * 1.5 * U * 4.0 * X[1] * (0.41 - X[1]) / 0.41 ** 2
        return np.zeros_like(X), vel
    return motion


def _still(t, X):
    return np.zeros_like(X), np.zeros_like(X)


def setup(case: str = "FSI1", h_solid: float = 0.01, h_fluid: float = 0.04, dt: float = 0.5,
          theta: float = 1.0, **kw):
    """Mesh and solver of one benchmark case.

    Returns
    -------
    fsi : MonolithicFSI
    tmesh : TaggedMesh
    """
    if case not in CASES:
        raise InputError(f"Turek-Hron case must be one of {list(CASES)}, got {case!r}")
    c = CASES[case]
    tm = turek_hron(h_solid=h_solid, h_fluid=h_fluid)
    solid = SolidProperties.from_lame(c["mu_s"], 0.4, c["rho_s"], material="svk", plane="strain")
    motion = {"inlet": _inlet(c["U"]), "walls": _still, "cylinder": _still, "clamp": _still}
    fsi = MonolithicFSI(tm, FluidProperties(rho=1000.0, nu=1e-3), solid, motion, dt=dt, theta=theta,
                        vscale=1e-3 * c["U"], **kw)
    return fsi, tm


def save_checkpoint(fsi: MonolithicFSI, path) -> None:
    """Write the solver state (:meth:`MonolithicFSI.state`) to ``path`` (.npz), atomically."""
    import io

    from ...atomic import atomic_write_bytes

    buf = io.BytesIO()
    np.savez(buf, **fsi.state())
    atomic_write_bytes(path, buf.getvalue(), force=True)


def _load_state(fsi: MonolithicFSI, path) -> None:
    try:
        with np.load(path) as z:
            fsi.restore({k: z[k] for k in z.files})
    except OSError as e:
        raise InputError(f"cannot read the checkpoint {path}: {e}") from None


def transfer_checkpoint(case: str, src, dst, old: dict, new: dict):
    """Move a checkpoint onto another mesh of the same case (:func:`matcal.fsi.refine.transfer_state`).

    Parameters
    ----------
    case : str
    src, dst : path
        Checkpoint of the solver ``setup(case, **old)`` and the one written for ``setup(case, **new)``
        (refused if it exists).
    old, new : dict
        :func:`setup` keywords of the two meshes (``h_solid``, ``h_fluid``, ``dt``, ``theta``).

    Returns
    -------
    report : TransferReport
    tips : (2, 2) ndarray, m   point A on the old and on the new mesh
    """
    import os

    from ..refine import transfer_state

    if os.path.exists(dst):
        raise InputError(f"checkpoint {dst} exists: give another path")
    fo, to = setup(case, **old)
    _load_state(fo, src)
    fn, tn = setup(case, **new)
    state, rep = transfer_state(fo, fn)
    fn.restore(state)
    save_checkpoint(fn, dst)
    return rep, np.array([fo.displacement_at(to.points["A"]), fn.displacement_at(tn.points["A"])])


def run(case: str = "FSI1", t_end: float = 10.0, progress=None, checkpoint=None, every: int = 100,
        resume: bool = False, **setup_kw) -> TimeSeries:
    """Time-step a benchmark case to ``t_end`` and record point A and the forces.

    Parameters
    ----------
    progress : callable, optional
        Called as ``progress(info, tip_m, force, force_surface)`` after every step.
    checkpoint : path, optional
        The solver state is written there (.npz) every ``every`` steps and at the end.
    resume : bool
        Start from the state in ``checkpoint`` (same case and settings); the
        time series then begins after it.
    """
    fsi, tm = setup(case, **setup_kw)
    if resume:
        if checkpoint is None:
            raise InputError("resume needs the checkpoint file")
        _load_state(fsi, checkpoint)
        log.info("resumed %s from %s at t = %.4f s", case, checkpoint, fsi.t)
    rows = []
    A = tm.points["A"]
    while fsi.t < t_end - 1e-12:
        info = fsi.step()
        tip = fsi.displacement_at(A).copy()
        f = fsi.force(["cylinder", "interface"])
        fs = fsi.surface_force(["cylinder", "interface"])
        rows.append((info.t, *tip, *f, info.iterations, info.wall_s, *fs))
        if progress is not None:
            progress(info, tip, f, fs)
        if checkpoint is not None and len(rows) % every == 0:
            save_checkpoint(fsi, checkpoint)
    if checkpoint is not None:
        save_checkpoint(fsi, checkpoint)
    a = np.array(rows).reshape(-1, 9)
    return TimeSeries(a[:, 0], a[:, 1:3], a[:, 3:5], a[:, 5].astype(int), a[:, 6],
                      fsi.n_dofs, tm.mesh.nelements, a[:, 7:9])
