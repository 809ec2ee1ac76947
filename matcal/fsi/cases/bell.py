"""Jellyfish-like bell: axisymmetric FSI of a two-material soft bell driven by a string.

The bell cross-section (:class:`matcal.fsi.meshing.BellGeometry`, D = 0.21 m)
sits in a water tank in r-z axisymmetry (x = r, y = z, apex up). Its centre
(r < 50 mm) is Mold Star 30 from the ``calibration`` record, the margin is
Ecoflex 30 from the ``margin_calibration`` record (default: the bundled one,
its damping record if present, else its modulus record, i.e. no material
damping in the margin). The apex face on the axis is held (the tethered
locomotor), the string-attachment line on the underside follows the
four-phase gait of :mod:`matcal.fsi.gait`, uniformly over the line.

Rest shape: the net weight (gravity minus buoyancy, ``g (1 - rho_f/rho_s)``
on each material; the fluid pressure is the dynamic one) is applied to the
CAD shape by a solid-only static Newton solve with load steps, apex and
string held; the fluid mesh follows by the ALE extension. The FSI starts at
rest from that prestressed equilibrium and keeps the net weight on.

Outputs (written while the run goes, so a run that stops keeps valid files):
``forces.csv`` (t_s, fz_N: axial fluid force on the bell over the full
circumference, N, + is towards the apex; fr_diag_N: the radial sum,
diagnostic only; the string point, the gait phase and the smallest mesh
Jacobian), ``margin.csv``
(margin and string-point positions, mm), ``shape.csv`` (mid-surface at the
frame times), ``vortex.csv`` (starting and stopping vortex near the margin
and the ring impulse, every step, :mod:`matcal.fsi.vortex`) + ``vortex.png``,
``margin.png``, ``frames/vorticity_NNNN.png`` + ``vorticity.mp4``,
``bell.pvd`` + ``vtk/bell_NNNN.vtu``.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ...errors import ConvergenceError, InputError, MatcalError
from ..coupling import MonolithicFSI
from ..fluid import FluidProperties
from ..gait import Gait, phase_of, string_motion
from ..meshing import BellGeometry, bell_tank
from ..output import claim_outputs
from .bellout import VORTEX_WINDOW_R, BellWriters, swim_series, swim_summary_json
from .bellstatic import preload, static_pull

__all__ = ["BellSetup", "VORTEX_WINDOW_R", "SOLID_LAWS", "ATTACHMENTS", "RESOLUTIONS", "OUTPUTS", "BellResult", "default_margin_calibration",
           "solids_from_records", "build", "preload", "static_pull", "remesh_sizes", "run", "run_case"]

log = logging.getLogger(__name__)

#: Mesh and time resolution presets: bell element size (m), far-field size (m), steps per cycle.
RESOLUTIONS = {
    "coarse": dict(h_bell=0.0015, h_far=0.03, steps_per_cycle=150),
    "medium": dict(h_bell=0.001, h_far=0.025, steps_per_cycle=250),
    "fine": dict(h_bell=0.0007, h_far=0.02, steps_per_cycle=400),
    "rough": dict(h_bell=0.003, h_far=0.03, steps_per_cycle=120),
}

#: Files a run writes into its output directory.
OUTPUTS = ("forces.csv", "margin.csv", "shape.csv", "remesh.csv", "margin.png", "bell.pvd", "vorticity.mp4",
           "vtk", "frames", "swim.csv", "swim.json", "vortex.csv", "vortex.png")

#: Boundaries bounding the bell (the force on the body is summed over them).
BODY = ("bell", "string", "apex")


@dataclass(frozen=True)
class BellSetup:
    """The bell experiment.

    Attributes
    ----------
    gait : Gait                  string-attachment motion (mm, s)
    geometry : BellGeometry
    fluid : FluidProperties      water
    gravity : float, m/s^2       (the solid carries g (1 - rho_f/rho_s), towards -z)
    theta : float                time-stepping parameter
    frames_per_cycle : int       vorticity PNG / VTK / shape output frequency
    frame_vmax : float or None   colour range of the vorticity frames and movie, 1/s (None: each frame's own)
    guard : float                smallest admissible mesh Jacobian
    rtol : float                 Newton tolerance (max|dv| <= rtol max|v|)
    preload_steps : int          load steps of the rest-shape solve
    solid_law : {"homogenised", "isotropic"}
        "homogenised": the six-fin bell law built from ``bell_file``
        (:mod:`matcal.fsi.bellspec`, :mod:`matcal.solid.bellmaterial`);
        "isotropic": the records' own law on a continuous shell.
    bell_file : str, Path or None  bell specimen file (None: ``data/specimens/bell.toml``)
    attachment : {"point", "line"}
        "point" (default): the string displacement at the attachment line's
        centre vertex only, the bell free to rotate about it (a knotted
        string carries no moment); "line": uniformly over the 4 mm
        attachment line, which also holds the underside's rotation there.
    remesh_below : float
        When a step ends with the smallest mesh Jacobian below this value
        (and above ``guard``), the fluid is remeshed in the current
        configuration and the fields transferred (:mod:`matcal.fsi.remesh`);
        0 switches remeshing off (the guard then stops the run).
    swim : bool
        Free swimming: the apex and the string ride on one axial body degree
        of freedom with the hull of the bell file (:mod:`matcal.fsi.swim`),
        the tank mesh translating with it; writes ``swim.csv`` and
        ``swim.json``.
    """

    gait: Gait = Gait()
    geometry: BellGeometry = BellGeometry()
    fluid: FluidProperties = field(default_factory=lambda: FluidProperties(rho=1000.0, nu=1e-6, grad_div=0.0))
    gravity: float = 9.81
    theta: float = 0.55
    frames_per_cycle: int = 25
    frame_vmax: float | None = 20.0
    guard: float = 0.05
    rtol: float = 1e-6
    preload_steps: int = 3
    solid_law: str = "homogenised"
    bell_file: object = None
    attachment: str = "point"
    remesh_below: float = 0.3
    swim: bool = False


#: Solid laws of the bell (BellSetup.solid_law).
SOLID_LAWS = ("homogenised", "isotropic")

#: String attachments of the bell (BellSetup.attachment).
ATTACHMENTS = ("line", "point")


@dataclass(frozen=True)
class BellResult:
    """Summary of a bell run (the time series are in the CSV files).

    Attributes
    ----------
    t_s : (n,) ndarray, s
    fz_N : (n,) ndarray, N          axial fluid force on the bell (+ towards the apex)
    margin_mm : (n, 2) ndarray      margin mid-surface point (r, z), mm
    string_mm : (n, 2) ndarray      prescribed string-point displacement, mm
    rest_margin_mm : (2,) ndarray   margin after the rest-shape solve
    n_dofs, n_steps : int
    dt : float, s
    wall_s : (n,) ndarray           wall time per step
    out_dir : Path
    swim : dict or None             the swimming summary (:func:`matcal.fsi.swim.swim_summary`)
    """

    t_s: np.ndarray
    fz_N: np.ndarray
    margin_mm: np.ndarray
    string_mm: np.ndarray
    rest_margin_mm: np.ndarray
    n_dofs: int
    n_steps: int
    dt: float
    wall_s: np.ndarray
    out_dir: Path
    swim: dict | None = None


def default_margin_calibration() -> Path:
    """The bundled Ecoflex 30 record: damping record if present, else the modulus record."""
    from ...bundled import calibrations_dir
    root = calibrations_dir() / "ecoflex30"
    for kind in ("damping", "modulus"):
        p = root / kind / "calibration.json"
        if p.is_file():
            return p
    raise InputError(f"no bundled Ecoflex 30 calibration under {root}; "
                     "pass --margin-calibration")


def solids_from_records(centre, margin=None, setup: BellSetup = BellSetup()) -> dict:
    """Centre (Mold Star 30) and margin (Ecoflex 30) solids from two records.

    With ``setup.solid_law == "homogenised"`` (default) the records are the
    fin materials of the six-fin bell law built from ``setup.bell_file``
    (:func:`matcal.fsi.bellspec.homogenised_solids`: law and effective
    density); ``"isotropic"`` keeps the records' law on a continuous shell.

    Returns
    -------
    dict ``{"centre": SolidProperties, "margin": SolidProperties}`` with the
    net weight ``g (1 - rho_f / rho_s)`` along -z.

    Raises
    ------
    InputError
        A record fails its schema, has no E or an unsupported damping model;
        a bad bell file or solid law. (A material lighter than water gets a
        net upward load.)
    """
    from .fin import solid_from_record

    if setup.solid_law not in SOLID_LAWS:
        raise InputError(f"bell solid law must be one of {list(SOLID_LAWS)}, got {setup.solid_law!r}")
    margin = default_margin_calibration() if margin is None else margin
    out = {name: solid_from_record(rec) for name, rec in (("centre", centre), ("margin", margin))}
    if setup.solid_law == "homogenised":
        from ..bellspec import default_bell_specimen, homogenised_solids, load_bell_specimen

        spec = default_bell_specimen() if setup.bell_file is None else load_bell_specimen(setup.bell_file)
        out = homogenised_solids(spec, out, setup.geometry, setup.fluid.rho)
    rho_f = setup.fluid.rho
    return {name: replace(s, gravity=(0.0, -setup.gravity * (1.0 - rho_f / s.rho))) for name, s in out.items()}


def _resolution(resolution) -> dict:
    if isinstance(resolution, dict):
        return dict(resolution)
    if resolution in RESOLUTIONS:
        return RESOLUTIONS[resolution]
    raise InputError(f"resolution must be one of {list(RESOLUTIONS)}, got {resolution!r}")


def build(solids: dict, resolution="coarse", setup: BellSetup = BellSetup()):
    """Mesh and solver of the bell case (at rest, CAD shape, before :func:`preload`).

    Returns
    -------
    fsi : MonolithicFSI
    tmesh : TaggedMesh
    """
    res = _resolution(resolution)
    tm = bell_tank(setup.geometry, h_bell=res["h_bell"], h_far=res["h_far"])
    gait = setup.gait

    def pull(t, X):
        d, v = string_motion(gait, t)
        one = np.ones(X.shape[1])
        return 1e-3 * np.outer(d, one), 1e-3 * np.outer(v, one)

    def still(t, X):
        return np.zeros_like(X), np.zeros_like(X)

    if setup.attachment not in ATTACHMENTS:
        raise InputError(f"bell string attachment must be one of {list(ATTACHMENTS)}, got {setup.attachment!r}")
    dt = gait.cycle_s / res["steps_per_cycle"]
    string = "string" if setup.attachment == "line" else "point:string"
    body = None
    if setup.swim:
        from ..swim import hull_from_bell_file, swim_body
        body = swim_body(tm, solids, hull_from_bell_file(setup.bell_file), setup.fluid.rho, setup.gravity,
                         (string, "apex"))
    fsi = MonolithicFSI(tm, setup.fluid, solids, {string: pull, "apex": still, "walls": still},
                        dt=dt, theta=setup.theta, vscale=1e-4, guard=setup.guard, rtol=setup.rtol,
                        axisymmetric=True, symmetry=("axis",), body=body)
    return fsi, tm


def remesh_sizes(fsi, resolution="coarse", setup: BellSetup = BellSetup()):
    """Element sizes of a bell remesh: the preset's, the refinement box around the bell as it is now."""
    from ..remesh import RemeshSizes

    res = _resolution(resolution)
    x = fsi.tmesh.mesh.p[:, np.unique(fsi.tmesh.mesh.t[:, fsi.tmesh.mesh.subdomains["solid"]])]
    x = x + fsi.u[fsi.bv.nodal_dofs[:, np.unique(fsi.tmesh.mesh.t[:, fsi.tmesh.mesh.subdomains["solid"]])]]
    h = res["h_bell"]
    return RemeshSizes(h, res["h_far"], 0.004, 0.15,
                       (0.0, float(x[0].max()) + 0.03, float(x[1].min()) - 0.07, float(x[1].max()) + 0.03, 3.0 * h))


def _step_or_remesh(fsi, k, n_steps, out, resolution, setup, writers, fz_scale):
    """Step k of the run; remesh first when the last step left the mesh below ``remesh_below``.

    Returns (fsi, info) - a new solver after a remesh. A remesh steps the old
    and the new solver once each from the same state and records the force
    jump |fz_new - fz_old| / max(|fz_old|, fz_scale) in ``remesh.csv``.
    """
    from ..remesh import remesh

    if setup.remesh_below > 0 and fsi.jmin < setup.remesh_below:
        new, rep = remesh(fsi, remesh_sizes(fsi, resolution, setup))
        fz_old = None
        try:
            fsi.step()
            fz_old = float(fsi.force(list(BODY))[1])
        except MatcalError:
            pass  # the old mesh would not take another step: no comparison
        fsi = new
        info = _step(fsi, out)
        fz_new = float(fsi.force(list(BODY))[1])
        jump = None if fz_old is None else abs(fz_new - fz_old) / max(abs(fz_old), fz_scale, 1e-12)
        writers.remeshed(rep, fz_old, fz_new, jump)
        log.info("remeshed at t=%.4f: %s; force jump %s", rep.t, rep, jump)
        return fsi, info
    return fsi, _step(fsi, out)


def _step(fsi, out):
    try:
        return fsi.step()
    except MatcalError as exc:
        raise ConvergenceError(f"{exc}; outputs up to t = {fsi.t:.4f} s kept in {out}") from None


def run(calibration, cycles: float = 1, resolution="coarse", out_dir="bell-out", force: bool = False,
        progress=None, margin_calibration=None, setup: BellSetup = BellSetup(),
        max_steps: int | None = None) -> BellResult:
    """Run the bell case and write its outputs.

    Parameters
    ----------
    calibration : str, Path or dict
        Calibration record of the centre material (Mold Star 30).
    cycles : float
        Number of gait cycles (> 0).
    resolution : {"coarse", "medium", "fine"} or dict
        A preset, or ``dict(h_bell=m, h_far=m, steps_per_cycle=n)``.
    out_dir : str or Path
    force : bool
        Overwrite existing outputs.
    progress : callable, optional
        ``progress(step_info, fz_N, margin_mm)`` after every step.
    margin_calibration : str, Path or dict, optional
        Record of the margin material (default :func:`default_margin_calibration`).
    setup : BellSetup
    max_steps : int, optional
        Stop after this many steps (short checks).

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
    solids = solids_from_records(calibration, margin_calibration, setup)
    out = Path(out_dir)
    claim_outputs(out, OUTPUTS, force)
    fsi, tm = build(solids, resolution, setup)
    try:
        pre = preload(fsi, setup.preload_steps)
    except MatcalError as exc:
        raise ConvergenceError(f"bell rest shape (net weight on the CAD shape): {exc}") from None
    log.info("rest shape: %s", pre)
    gait = setup.gait
    n_steps = int(round(cycles * gait.cycle_s / fsi.dt))
    if max_steps is not None:
        n_steps = min(n_steps, int(max_steps))
    every = max(1, int(round(gait.cycle_s / fsi.dt / setup.frames_per_cycle)))
    out.mkdir(parents=True, exist_ok=True)
    wr = BellWriters(out, fsi, tm, setup)
    sw = swim_series(out, fsi) if setup.swim else None

    def position(name):
        t = fsi.tmesh
        return 1e3 * (t.mesh.p[:, t.points[name]] + fsi.displacement_at(t.points[name]))

    rest = position("A")
    ts, fz, margins, strings, walls = [], [], [], [], []
    try:
        wr.frame(fsi, 0)
        wr.vortex(fsi, rest)
        for k in range(1, n_steps + 1):
            scale = float(np.sqrt(np.mean(np.square(fz)))) if fz else 0.0
            fsi, info = _step_or_remesh(fsi, k, n_steps, out, resolution, setup, wr, scale)
            f = fsi.force(list(BODY))
            d_mm, _ = string_motion(gait, info.t)
            margin, spt = position("A"), position("string")
            wr.row(info.t, f, d_mm, margin, spt, int(phase_of(gait, info.t)), info.jmin)
            wr.vortex(fsi, margin)
            if sw is not None:
                sw.row(fsi, f[1], 1e-3 * d_mm)
            ts.append(info.t)
            fz.append(f[1])
            margins.append(margin)
            strings.append(d_mm)
            walls.append(info.wall_s)
            if k % every == 0:
                wr.frame(fsi, k // every)
            if progress is not None:
                progress(replace(info, step=k, n_steps=n_steps), f[1], margin)
    finally:
        wr.close(np.array(ts), np.array(margins).reshape(-1, 2), np.array(strings).reshape(-1, 2))
        if sw is not None:
            sw.csv.close()
    summary = None
    if sw is not None:
        summary = swim_summary_json(out, sw, tm, fsi, setup, np.array(margins).reshape(-1, 2),
                                np.array(strings).reshape(-1, 2))
    return BellResult(np.array(ts), np.array(fz), np.array(margins).reshape(-1, 2),
                      np.array(strings).reshape(-1, 2), rest, fsi.n_dofs, len(ts), fsi.dt,
                      np.array(walls), out, summary)


#: Alias used by benchmarks/fsi.py and the brief's name.
run_case = run
