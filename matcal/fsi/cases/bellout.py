"""What a bell run writes while it goes: CSV series, shape snapshots, VTK, vorticity frames, swim.json.

:class:`BellWriters` flushes the per-step rows (``forces.csv``, ``margin.csv``,
``vortex.csv``, ``remesh.csv``) and, per frame, the mid-surface shape, the VTK
series and a vorticity frame; :meth:`BellWriters.close` draws the margin and
vortex plots and the MP4. A run that stops keeps valid files up to its last step.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..gait import PHASES
from ..runner import CsvSeries, close_frames
from ..vortex import VORTEX_COLUMNS

__all__ = ["VORTEX_WINDOW_R", "BellWriters", "swim_series", "swim_summary_json"]

#: Half-width of the window round the margin in which the starting and stopping vortices are sought,
#: in bell radii (:func:`matcal.fsi.vortex.frame_measures`).
VORTEX_WINDOW_R = 0.4


class BellWriters:
    """CSV rows flushed per step; shape snapshots, VTK series and vorticity frames per frame."""

    def __init__(self, out: Path, fsi, tm, setup):
        from ..output import PvdSeries

        self.out, self.setup = out, setup
        (out / "frames").mkdir(parents=True, exist_ok=True)
        g = setup.geometry
        self.mid0 = g.mid(np.linspace(0.0, g.radius, 41))[0]
        self._probe = (None, None)
        self.csv = CsvSeries(out, {
            "forces.csv": ["t_s", "fz_N", "fr_diag_N", "string_dr_mm", "string_dz_mm", "phase", "mesh_jmin"],
            "margin.csv": ["t_s", "margin_r_mm", "margin_z_mm", "string_r_mm", "string_z_mm"],
            "vortex.csv": list(VORTEX_COLUMNS),
            "shape.csv": ["t_s", "s_index", "r_mm", "z_mm"],
            "remesh.csv": ["t_s", "jmin_before", "fluid_elements_before", "fluid_elements_after", "mass_error",
                           "momentum_error", "kinetic_error", "fz_next_old_N", "fz_next_new_N", "force_jump"]})
        self.pvd = PvdSeries(out, "bell")
        self.frames: list[Path] = []
        self.shapes: list[tuple[float, np.ndarray]] = []
        self.vortex_rows: list[dict] = []
        self.force_t, self.force_z = [], []

    def vortex(self, fsi, margin_mm):
        """The vortex measures of the current state (:func:`matcal.fsi.vortex.solver_measures`), a row."""
        from ..vortex import solver_measures, vortex_row

        g = self.setup.geometry
        m = solver_measures(fsi, 1e-3 * np.asarray(margin_mm, float), VORTEX_WINDOW_R * g.radius, jet=-1)
        self.csv.row("vortex.csv", vortex_row(fsi.t, m))
        self.vortex_rows.append(dict(t_s=fsi.t, **m))

    def row(self, t, f, d_mm, margin_mm, string_mm, phase, jmin):
        self.force_t.append(t)
        self.force_z.append(f[1])
        self.csv.row("forces.csv", [f"{t:.6f}", f"{f[1]:.6e}", f"{f[0]:.6e}", f"{d_mm[0]:.5f}",
                                    f"{d_mm[1]:.5f}", PHASES[phase], f"{jmin:.4f}"])
        self.csv.row("margin.csv", [f"{t:.6f}"] + [f"{x:.5f}" for x in (*margin_mm, *string_mm)])

    def remeshed(self, rep, fz_old, fz_new, jump):
        self.csv.row("remesh.csv", [f"{rep.t:.6f}", f"{rep.jmin_before:.4f}", rep.elements_before, rep.elements_after,
                                    f"{rep.mass_error:.3e}", f"{rep.momentum_error:.3e}", f"{rep.kinetic_error:.3e}",
                                    f"{fz_old:.6e}" if fz_old is not None else "", f"{fz_new:.6e}",
                                    f"{jump:.3e}" if jump is not None else ""])

    def _mid_displacement(self, fsi):
        """Solid displacement (2, 41) at the reference mid-surface points (through remeshes)."""
        from skfem import Basis, ElementTriP2, ElementVector
        from ..locate import solid_probes
        from ..remesh import solid_reference, total_displacement

        ref = solid_reference(fsi)
        if self._probe[0] is not ref:
            basis = Basis(ref, ElementVector(ElementTriP2()))
            self._probe = (ref, solid_probes(basis, ref.subdomains["solid"], self.mid0))
        return (self._probe[1] @ total_displacement(fsi)).reshape(2, -1)

    def frame(self, fsi, k: int):
        from ..output import axisym_vorticity_png

        self.pvd.add(fsi, k)
        xy = 1e3 * (self.mid0 + self._mid_displacement(fsi)).T
        for i, (r, z) in enumerate(xy):
            self.csv.row("shape.csv", [f"{fsi.t:.6f}", i, f"{r:.5f}", f"{z:.5f}"], flush=False)
        self.csv.files["shape.csv"].flush()
        self.shapes.append((fsi.t, xy))
        g = self.setup.geometry
        png = self.out / f"frames/vorticity_{k:04d}.png"
        swim = fsi.body_state is not None
        dz = 1e3 * fsi.body_state.Z if swim else 0.0  # a swimmer: the view follows it
        view = (1e3 * (g.radius + 0.045), 1e3 * (-g.height - 0.1) + dz, 1e3 * 0.04 + dz)
        where = f", body z = {dz:+.2f} mm" if swim else ""
        axisym_vorticity_png(png, fsi, view, title=f"t = {fsi.t:.3f} s{where}", vmax=self.setup.frame_vmax,
                             outline_mm=self.shapes[0][1], body_z_mm=xy[0, 1] if swim else None)
        self.frames.append(png)

    def close(self, t, margin_mm, string_mm):
        from ..output import margin_png

        from ...report.vortexplots import vortex_png

        self.csv.close()
        if len(t):
            margin_png(self.out / "margin.png", t, margin_mm, string_mm, self.shapes)
        if len(self.vortex_rows) > 1:
            vortex_png(self.out / "vortex.png", self.vortex_rows, np.array(self.force_t), np.array(self.force_z))
        close_frames(self.out, self.frames)


def swim_series(out: Path, fsi):
    from ..swim import SWIM_COLUMNS, SwimSeries

    string = "string" if "string" in fsi.motion_dofs else "point:string"
    return SwimSeries(CsvSeries(out, {"swim.csv": SWIM_COLUMNS}), string)


def swim_summary_json(out: Path, sw, tm, fsi, setup, margins_mm, strings_mm) -> dict:
    """The swimming figures (:func:`matcal.fsi.swim.swim_summary`), also written to ``swim.json``."""
    import json

    from ...atomic import atomic_write_text
    from ..swim import bell_mass_and_weight, swim_summary

    m_bell, _ = bell_mass_and_weight(tm, {r.name: r.props for r in fsi.regions})
    stroke = float(np.linalg.norm(strings_mm, axis=1).max()) if len(strings_mm) else 0.0
    s = swim_summary(sw, setup.gait.cycle_s, 2 * setup.geometry.radius, m_bell + fsi.body.mass_kg,
                     setup.fluid.nu, margins_mm[:, 0], stroke)
    s.update(bell_mass_kg=m_bell, hull_mass_kg=fsi.body.mass_kg, hull_force_N=fsi.body.force_N)
    atomic_write_text(out / "swim.json", json.dumps(s, indent=2) + "\n", force=True)
    return s
