"""Flapping fin: a calibrated silicone strip rotated about a servo axis in water.

2D planar model in the horizontal plane (the thesis' validation experiment):
a Mold Star 30 strip 105 mm long and 2 mm thick, its root held between rigid
connectors (the clamped part is rigid and belongs to the connector block),
rotated about the servo axis by theta(t) = A r(t) sin(2 pi t / T) with
A = 10 deg, T = 1.25 s, and a smooth start r(t) = (1 - cos(pi t / T_r)) / 2
over the first half period (then 1). Water: rho = 1000 kg/m^3, nu = 1e-6 m^2/s.
The material (E, nu, rho, damping, law) comes from a calibration record; the
strip bends in plane strain (its 95 mm submerged depth is the "width").

Outputs (written while the run goes, so a run that stops keeps valid files):
``tip.csv`` (t_s, x_mm, y_mm: tip in the lab frame, origin at the clamp edge,
x along the fin at rest), ``forces.csv`` (fluid force on fin + connector per
unit depth and for the submerged depth, N), ``tip.png``, vorticity frames
``frames/vorticity_NNNN.png`` and ``vorticity.mp4``, and a ParaView series
``fin.pvd`` + ``vtk/fin_NNNN.vtu``.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...errors import InputError
from ..ale import rigid_motion
from ..coupling import MonolithicFSI, SolidProperties
from ..fluid import FluidProperties
from ..meshing import FinGeometry, fin_tank
from ..output import claim_outputs
from ..runner import run_steps

__all__ = ["FinSetup", "RESOLUTIONS", "FinResult", "solid_from_record", "build", "run", "run_case",
           "OUTPUTS"]

log = logging.getLogger(__name__)

#: Mesh and time resolution presets: fin element size (m), far-field size (m), steps per cycle.
RESOLUTIONS = {
    "coarse": dict(h_fin=0.001, h_far=0.02, steps_per_cycle=100),
    "medium": dict(h_fin=0.0007, h_far=0.015, steps_per_cycle=160),
    "fine": dict(h_fin=0.0005, h_far=0.01, steps_per_cycle=250),
}

#: Files a run writes into its output directory.
OUTPUTS = ("tip.csv", "forces.csv", "tip.png", "fin.pvd", "vorticity.mp4", "vtk", "frames")


@dataclass(frozen=True)
class FinSetup:
    """The fin experiment.

    Attributes
    ----------
    amplitude_deg : float
    period_s : float
    depth_m : float         submerged depth (forces per unit depth are scaled by it)
    fluid : FluidProperties
    geometry : FinGeometry
    theta : float           time-stepping parameter (slightly > 1/2 damps the
                            unresolved highest frequencies)
    frames_per_cycle : int  vorticity PNG / VTK output frequency
    guard : float           smallest admissible mesh Jacobian (the run stops below it)
    rtol : float            Newton stops when max|dv| <= rtol max|v|
    mixed : bool            mixed u-p solid (matcal.solid's own formulation, its
                            own pressure unknowns; False: displacement-only P2,
                            mildly over-stiff at nu = 0.49)
    """

    amplitude_deg: float = 10.0
    period_s: float = 1.25
    depth_m: float = 0.095
    fluid: FluidProperties = field(default_factory=lambda: FluidProperties(rho=1000.0, nu=1e-6, grad_div=0.0))
    geometry: FinGeometry = FinGeometry()
    theta: float = 0.55
    frames_per_cycle: int = 25
    guard: float = 0.05
    rtol: float = 1e-6
    mixed: bool = True

    def angle(self, t: float) -> tuple[float, float]:
        """Servo angle (rad) and angular velocity (rad/s) at time t."""
        A, w = np.radians(self.amplitude_deg), 2 * np.pi / self.period_s
        tr = 0.5 * self.period_s
        if t < tr:
            r, dr = 0.5 * (1 - np.cos(np.pi * t / tr)), 0.5 * np.pi / tr * np.sin(np.pi * t / tr)
        else:
            r, dr = 1.0, 0.0
        return A * r * np.sin(w * t), A * (dr * np.sin(w * t) + r * w * np.cos(w * t))


@dataclass(frozen=True)
class FinResult:
    """Summary of a fin run (the time series are in the CSV files).

    Attributes
    ----------
    t_s, tip_mm : (n,), (n, 2) ndarray   tip position, lab frame
    force_N : (n, 2) ndarray             fluid force on fin + connector, submerged depth
    n_dofs, n_steps : int
    dt : float, s
    wall_s : (n,) ndarray                wall time per step
    out_dir : Path
    """

    t_s: np.ndarray
    tip_mm: np.ndarray
    force_N: np.ndarray
    n_dofs: int
    n_steps: int
    dt: float
    wall_s: np.ndarray
    out_dir: Path


def solid_from_record(record) -> SolidProperties:
    """Solid properties of the fin from a calibration record (path or dict).

    Raises
    ------
    InputError
        The record fails its schema, has no material/E, or a damping model the
        FSI does not support.
    """
    from ...record import load_record, material_from_record
    from ...solid.damping import Maxwell

    rec = load_record(record) if isinstance(record, (str, Path)) else record
    mat = material_from_record(rec)
    if isinstance(mat.damping_model, Maxwell):
        raise InputError("calibration record: damping model 'maxwell' is not supported by the FSI "
                         "(use a rayleigh or kelvin-voigt record)")
    return SolidProperties(E=mat.E, nu=mat.nu, rho=mat.rho, material=mat.fsi_law, plane="strain",
                           damping=mat.damping_model)


def build(solid: SolidProperties, resolution: str = "coarse", setup: FinSetup = FinSetup()):
    """Mesh and solver of the fin case.

    Returns
    -------
    fsi : MonolithicFSI
    tmesh : TaggedMesh
    """
    if isinstance(resolution, dict):
        res = dict(resolution)
    elif resolution in RESOLUTIONS:
        res = RESOLUTIONS[resolution]
    else:
        raise InputError(f"resolution must be one of {list(RESOLUTIONS)}, got {resolution!r}")
    tm = fin_tank(setup.geometry, h_fin=res["h_fin"], h_far=res["h_far"])
    axis = setup.geometry.axis

    def rotate(t, X):
        a, w = setup.angle(t)
        return rigid_motion(a, w, axis, X)

    def still(t, X):
        return np.zeros_like(X), np.zeros_like(X)

    dt = setup.period_s / res["steps_per_cycle"]
    fsi = MonolithicFSI(tm, setup.fluid, solid, {"connector": rotate, "clamp": rotate, "walls": still},
                        dt=dt, theta=setup.theta, vscale=1e-4, guard=setup.guard, rtol=setup.rtol,
                        mixed=setup.mixed)
    return fsi, tm


class _Writers:
    """tip.csv / forces.csv rows flushed per step; the VTK series and vorticity frames per frame."""

    def __init__(self, out: Path, tm, setup: FinSetup):
        from ..output import PvdSeries
        from ..runner import CsvSeries

        self.out, self.tm, self.setup = out, tm, setup
        (out / "frames").mkdir(parents=True, exist_ok=True)
        self.csv = CsvSeries(out, {"tip.csv": ["t_s", "x_mm", "y_mm"],
                                   "forces.csv": ["t_s", "fx_N", "fy_N", "fx_N_per_m", "fy_N_per_m",
                                                  "angle_deg"]})
        self.pvd = PvdSeries(out, "fin")
        self.frames: list[Path] = []

    def row(self, t, tip_mm, f, angle):
        d = self.setup.depth_m
        self.csv.row("tip.csv", [f"{t:.6f}", f"{tip_mm[0]:.6f}", f"{tip_mm[1]:.6f}"])
        self.csv.row("forces.csv", [f"{t:.6f}", f"{f[0] * d:.6e}", f"{f[1] * d:.6e}", f"{f[0]:.6e}",
                                    f"{f[1]:.6e}", f"{np.degrees(angle):.5f}"])

    def frame(self, fsi, k: int):
        from ..output import vorticity_png

        self.pvd.add(fsi, k)
        png = self.out / f"frames/vorticity_{k:04d}.png"
        vorticity_png(png, fsi, self.setup.geometry, title=f"t = {fsi.t:.3f} s")
        self.frames.append(png)

    def close(self, t, tip_mm):
        from ..output import tip_png
        from ..runner import close_frames

        self.csv.close()
        if len(t):
            tip_png(self.out / "tip.png", t, tip_mm, self.setup.geometry.free_length * 1e3)
        close_frames(self.out, self.frames)


def run(calibration, cycles: int = 1, resolution: str = "coarse", out_dir="fin-out",
        force: bool = False, setup: FinSetup = FinSetup(), progress=None) -> FinResult:
    """Run the fin case and write its outputs.

    Parameters
    ----------
    calibration : str, Path or dict
        Calibration record (Mold Star 30).
    cycles : float
        Number of servo periods (> 0).
    resolution : {"coarse", "medium", "fine"} or dict
        A preset, or ``dict(h_fin=m, h_far=m, steps_per_cycle=n)``.
    out_dir : str or Path
    progress : callable, optional
        ``progress(step_info, tip_mm)`` after every step (the CLI prints it).

    Raises
    ------
    InputError
        Bad record, bad option, existing outputs without ``force``.
    ConvergenceError
        Non-convergence or mesh-quality stop; the message gives the time, and
        the files written up to then stay valid.
    """
    if not float(cycles) > 0:
        raise InputError(f"cycles must be > 0, got {cycles}")
    solid = solid_from_record(calibration)
    out = Path(out_dir)
    claim_outputs(out, OUTPUTS, force)
    fsi, tm = build(solid, resolution, setup)
    A, L = tm.points["A"], setup.geometry.free_length
    n_steps = int(round(cycles * setup.period_s / fsi.dt))
    every = max(1, int(round(setup.period_s / fsi.dt / setup.frames_per_cycle)))
    out.mkdir(parents=True, exist_ok=True)
    wr = _Writers(out, tm, setup)
    ts, tips, forces, walls = [], [], [], []

    def observe(info):
        u = fsi.displacement_at(A)
        tip = np.array([(L + u[0]) * 1e3, u[1] * 1e3])
        f = fsi.force(["interface", "connector"])
        wr.row(info.t, tip, f, setup.angle(info.t)[0])
        ts.append(info.t)
        tips.append(tip)
        forces.append(f * setup.depth_m)
        walls.append(info.wall_s)
        return (tip,)

    try:
        run_steps(fsi, n_steps, every, out, observe, wr.frame, progress)
    finally:
        wr.close(np.array(ts), np.array(tips).reshape(-1, 2))
    return FinResult(np.array(ts), np.array(tips), np.array(forces), fsi.n_dofs, n_steps, fsi.dt,
                     np.array(walls), out)


#: Alias used by benchmarks/fsi.py.
run_case = run
