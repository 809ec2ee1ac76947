"""What a sweep can run: one task kind per pipeline, its parameters and its key figures.

Each :class:`Kind` names its parameters (type, default, choices), checks a
task's values before any task starts (:meth:`Kind.check`: files readable,
records usable, a gait that builds), runs one task into a fresh output
directory (:meth:`Kind.run`, in a Dask worker) and returns the task's key
figures for the results table. Kinds: ``modulus`` and ``damping`` (one
calibration per media file, :mod:`matcal.pipeline`), ``fin`` and ``bell``
(the FSI cases).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import InputError

__all__ = ["Param", "Kind", "KINDS", "calibration_figures", "TYPE_WORDS"]

#: how a parameter type is named in error messages
TYPE_WORDS = {"path": "a file path (string)", "float": "a number", "int": "an integer",
              "bool": "true or false", "str": "a string", "band": "a list [LO, HI] of numbers (Hz)"}


@dataclass(frozen=True)
class Param:
    """One task parameter: ``type`` of TYPE_WORDS, default (None: unset), allowed ``choices``."""

    type: str
    default: object = None
    required: bool = False
    choices: tuple = ()
    doc: str = ""


@dataclass(frozen=True)
class Kind:
    """A task kind: parameters, pre-task check, runner, plotted key figures."""

    name: str
    params: dict
    runner: Callable
    checker: Callable
    figures: tuple
    doc: str = ""
    media: bool = field(default=False)   # a calibration over media files

    def check(self, params: dict) -> None:
        """InputError (one line) when a task cannot start; cheap, runs before any task."""
        self.checker(params)

    def run(self, params: dict, out: Path) -> dict:
        """Run one task into ``out`` (an empty staging directory); its key figures."""
        return self.runner(params, out)


# ----------------------------------------------------------------- calibration figures
SPECIMEN_COLUMNS = {"specimen_name": ("name",), "material": ("material", "name"),
                    "length_mm": ("geometry", "length_mm"), "width_mm": ("geometry", "width_mm"),
                    "thickness_mm": ("geometry", "thickness_mm"),
                    "clamp_mm": ("geometry", "clamp_mm"),
                    "density_kg_m3": ("material", "density_kg_m3"),
                    "poisson": ("material", "poisson")}

#: parameters tabulated with stderr and ci95 (whichever a record has)
TABLE_PARAMETERS = ("E", "alpha", "beta", "tau", "G_1", "tau_1")


def calibration_figures(record: dict) -> dict:
    """Key figures of a calibration record: parameters with stderr/ci95, period, zeta, effects.

    Columns: ``E``, ``E_stderr``, ``E_ci95_lo``, ``E_ci95_hi`` (likewise alpha, beta,
    tau, G_1, tau_1; parameters held fixed, e.g. a damping record's input E, are listed
    in ``held_fixed`` instead), ``period_s``, ``damping_ratio`` (+ stderr, ci95),
    ``residual_rms_mm``,
    ``effects`` (the diagnosis' named effects, ``;``-separated), ``effect_<name>``
    (each effect's value in its record unit), ``unexplained_structure``, the
    specimen's fields (SPECIMEN_COLUMNS) and ``free_length_mm`` (length - clamp).
    """
    from ..record import record_parameters

    from ..fit.result import ci95_interval

    row: dict = {}
    q = record_parameters(record)
    held = [n for n in TABLE_PARAMETERS if n in q and q[n].fixed]
    for name in TABLE_PARAMETERS:
        if name in q and name not in held:       # a held input is not a result of this task
            p = q[name]
            row[name] = p.value
            row[f"{name}_stderr"] = p.stderr
            row[f"{name}_ci95_lo"], row[f"{name}_ci95_hi"] = p.ci95 if p.ci95 else (None, None)
    if held:
        row["held_fixed"] = ";".join(f"{n}={q[n].value:g}" for n in held)
    meas = record.get("measurement") or {}
    for k in ("period_s", "damping_ratio", "damping_ratio_stderr"):
        if meas.get(k) is not None:
            row[k] = meas[k]
    if meas.get("damping_ratio") is not None and meas.get("damping_ratio_stderr") is not None:
        row["damping_ratio_ci95_lo"], row["damping_ratio_ci95_hi"] = ci95_interval(
            meas["damping_ratio"], meas["damping_ratio_stderr"])
    fit = record.get("fit") or {}
    row["residual_rms_mm"] = fit.get("residual_rms_mm")
    diag = record.get("diagnosis") or {}
    effects = diag.get("effects") or []
    row["effects"] = ";".join(sorted({e["name"] for e in effects}))
    for e in effects:
        row.setdefault(f"effect_{e['name']}", e.get("value"))
    if diag:
        row["unexplained_structure"] = bool(diag.get("unexplained_structure"))
    spec = record.get("specimen") or {}
    for col, keys in SPECIMEN_COLUMNS.items():
        v = spec
        for k in keys:
            v = v.get(k) if isinstance(v, dict) else None
        if v is not None:
            row[col] = v
    if "length_mm" in row and "clamp_mm" in row:
        row["free_length_mm"] = row["length_mm"] - row["clamp_mm"]
    return row


# ----------------------------------------------------------------- modulus / damping
def _check_file(params: dict, name: str, what: str) -> None:
    p = params.get(name)
    if p is not None and not Path(p).is_file():
        raise InputError(f"{what} not found: {p}")


def _check_modulus(p: dict) -> None:
    from ..specimen import load_specimen

    _check_file(p, "media", "media")
    _check_file(p, "specimen", "specimen file")
    spec = load_specimen(p["specimen"])
    if spec.setup.test != "sag":
        raise InputError(f"{p['specimen']}: a modulus sweep needs sag specimens "
                         f"(setup.test = \"sag\"), got {spec.setup.test!r}")
    if p["n_frames"] < 1:
        raise InputError(f"n_frames must be >= 1, got {p['n_frames']}")


def _run_modulus(p: dict, out: Path) -> dict:
    from ..pipeline import calibrate_modulus, write_calibration

    res = calibrate_modulus(p["media"], p["specimen"], n_frames=p["n_frames"], model=p["model"],
                            diagnose=p["diagnose"],
                            command=f"matcal sweep (modulus) {p['media']} --specimen {p['specimen']}")
    write_calibration(res.record, out, frame_image=res.frame_image)
    return calibration_figures(res.record)


def _check_damping(p: dict) -> None:
    from ..pipeline.damping import load_specimens, modulus_input

    _check_file(p, "media", "media")
    _check_file(p, "specimen", "specimen file")
    _check_file(p, "modulus", "modulus record")
    if p.get("E") is not None and p.get("modulus") is not None:
        raise InputError("give E or modulus, not both")
    load_specimens([p["specimen"]] if p.get("specimen") else [], 1)
    modulus_input(p.get("E"), p.get("modulus"))
    band = p.get("band")
    if band is not None and not (0 < band[0] < band[1]):
        raise InputError(f"band must be [LO, HI] with 0 < LO < HI (Hz), got {list(band)}")


def _run_damping(p: dict, out: Path) -> dict:
    from ..pipeline import calibrate_damping, write_calibration

    res = calibrate_damping([p["media"]], [p["specimen"]] if p.get("specimen") else [],
                            band=tuple(p["band"]) if p.get("band") else None, model=p["model"],
                            E=p.get("E"), modulus=p.get("modulus"), column=p.get("column"),
                            time_column=p.get("time_column"), diagnose=p["diagnose"],
                            verify_cycles=p["verify_cycles"], verify_steps=p["verify_steps"],
                            command=f"matcal sweep (damping) {p['media']}")
    write_calibration(res.record, out)
    return calibration_figures(res.record)


_CAL = {"media": Param("path", required=True, doc="sag photo/video or decay video/trace"),
        "diagnose": Param("bool", True, doc="run the effect diagnosis")}
MODULUS = Kind("modulus", {
    **_CAL, "specimen": Param("path", required=True, doc="sag specimen file"),
    "n_frames": Param("int", 8, doc="video: frames measured"),
    "model": Param("str", "solid", choices=("solid", "rod"), doc="forward model")},
    _run_modulus, _check_modulus, ("E",), "E from sag photos or videos", media=True)
DAMPING = Kind("damping", {
    **_CAL, "specimen": Param("path", doc="decay specimen file (none: measurement only)"),
    "model": Param("str", "rayleigh", choices=("rayleigh", "kelvin-voigt", "maxwell")),
    "E": Param("float", doc="Young's modulus, Pa"),
    "modulus": Param("path", doc="calibration record holding E"),
    "band": Param("band", doc="[LO, HI] Hz: isolate one mode"),
    "column": Param("str"), "time_column": Param("str"),
    "verify_cycles": Param("float", 5.0, doc="periods of the transient FE check (0: none)"),
    "verify_steps": Param("int", 64, doc="time steps per period of the check")},
    _run_damping, _check_damping, ("damping_ratio", "alpha", "beta", "tau"),
    "damping from decay videos or traces", media=True)


# ----------------------------------------------------------------- fin / bell
_MATERIAL = {"E": Param("float", doc="override E, Pa"), "nu": Param("float", doc="override Poisson ratio"),
             "rho": Param("float", doc="override density, kg/m^3"),
             "alpha": Param("float", doc="override Rayleigh alpha, 1/s"),
             "beta": Param("float", doc="override Rayleigh beta, s"),
             "tau": Param("float", doc="override Kelvin-Voigt tau, s")}
_FSI = {"calibration": Param("path", required=True, doc="calibration record"),
        "cycles": Param("float", 1.0, doc="cycles to simulate (> 0)"),
        "resolution": Param("str", "coarse", choices=("coarse", "medium", "fine")),
        **_MATERIAL}


def _record(p: dict, key: str = "calibration"):
    """The task's record with its material overrides applied (the material boundary)."""
    from ..record import load_record, override_material

    rec = load_record(p[key])
    over = {k: p[k] for k in _MATERIAL if p.get(k) is not None}
    return override_material(rec, **over) if over else rec


def _fin_setup(p: dict):
    from ..fsi.cases.fin import FinSetup

    kw = {k: p[k] for k in ("amplitude_deg", "period_s", "frames_per_cycle", "mixed")
          if p.get(k) is not None}
    return dataclasses.replace(FinSetup(), **kw)


def _check_fsi(p: dict) -> None:
    if not p["cycles"] > 0:
        raise InputError(f"cycles must be > 0, got {p['cycles']}")
    _check_file(p, "calibration", "calibration record")


def _check_fin(p: dict) -> None:
    from ..pipeline import check_fin

    _check_fsi(p)
    st = _fin_setup(p)
    if not (st.period_s > 0 and st.amplitude_deg > 0 and st.frames_per_cycle >= 1):
        raise InputError(f"fin: need period_s > 0, amplitude_deg > 0, frames_per_cycle >= 1")
    check_fin(_record(p))


def _last_cycle(t: np.ndarray, period: float) -> np.ndarray:
    return t >= (t[-1] - period) if t.size else np.zeros(0, bool)


def _run_fin(p: dict, out: Path) -> dict:
    from ..pipeline import run_fin

    from ..record import write_record

    setup, rec = _fin_setup(p), _record(p)
    res = run_fin(rec, out_dir=out, cycles=p["cycles"], resolution=p["resolution"],
                  setup=setup, force=True)
    write_record(rec, out / "calibration.json")     # the material the run used (overrides applied)
    last = _last_cycle(res.t_s, setup.period_s)
    y, f = res.tip_mm[last, 1], res.force_N[last]
    return {"n_steps": res.n_steps, "dt_s": res.dt, "n_dofs": res.n_dofs,
            "tip_amplitude_mm": 0.5 * float(y.max() - y.min()) if y.size else None,
            "fx_mean_N": float(f[:, 0].mean()) if f.size else None,
            "fy_rms_N": float(np.sqrt(np.mean(f[:, 1] ** 2))) if f.size else None,
            "solver_s": float(res.wall_s.sum())}


FIN = Kind("fin", {
    **_FSI, "amplitude_deg": Param("float", doc="servo amplitude, deg"),
    "period_s": Param("float", doc="servo period, s"),
    "frames_per_cycle": Param("int", doc="vorticity/VTK frames per cycle"),
    "mixed": Param("bool", doc="mixed u-p solid")},
    _run_fin, _check_fin, ("tip_amplitude_mm", "fx_mean_N"), "the flapping fin FSI case")

GAIT_FIELDS = ("period_s", "stroke_mm", "string_mm", "theta_i_deg", "theta_f_deg",
               "contraction_s", "coast_s", "relaxation_s", "post_s", "ramp_s")


def _bell_setup(p: dict):
    from ..fsi.cases.bell import BellSetup
    from ..fsi.gait import Gait

    gait = Gait(**{k: p[k] for k in GAIT_FIELDS if p.get(k) is not None})
    kw = {k: p[k] for k in ("solid_law", "bell_file", "attachment") if p.get(k) is not None}
    return dataclasses.replace(BellSetup(), gait=gait, **kw)


def _check_bell(p: dict) -> None:
    from ..pipeline import check_bell
    from ..record import load_record

    _check_fsi(p)
    _check_file(p, "margin_calibration", "margin calibration record")
    _check_file(p, "bell_file", "bell specimen file")
    margin = load_record(p["margin_calibration"]) if p.get("margin_calibration") else None
    check_bell(_record(p), margin, _bell_setup(p))
    if p.get("max_steps") is not None and p["max_steps"] < 1:
        raise InputError(f"max_steps must be >= 1, got {p['max_steps']}")


def _run_bell(p: dict, out: Path) -> dict:
    from ..pipeline import run_bell

    from ..record import write_record

    rec = _record(p)
    res = run_bell(rec, out_dir=out, margin_record=p.get("margin_calibration"),
                   cycles=p["cycles"], resolution=p["resolution"], setup=_bell_setup(p),
                   force=True, max_steps=p.get("max_steps"))
    write_record(rec, out / "calibration.json")     # the centre material the run used
    fz = res.fz_N
    travel = np.linalg.norm(res.margin_mm - res.rest_margin_mm, axis=1) if fz.size else fz
    return {"n_steps": res.n_steps, "dt_s": res.dt, "n_dofs": res.n_dofs,
            "fz_mean_N": float(fz.mean()) if fz.size else None,
            "fz_peak_N": float(fz.max()) if fz.size else None,
            "fz_impulse_Ns": float(np.sum(fz) * res.dt) if fz.size else None,
            "margin_travel_mm": float(travel.max()) if fz.size else None,
            "solver_s": float(res.wall_s.sum())}


BELL = Kind("bell", {
    **_FSI, "margin_calibration": Param("path", doc="record of the margin material"),
    "max_steps": Param("int", doc="stop after this many steps"),
    "solid_law": Param("str", choices=("homogenised", "isotropic"),
                       doc="six-fin homogenised bell law (default) or the records' isotropic law"),
    "bell_file": Param("path", doc="bell specimen file (fins, membranes)"),
    "attachment": Param("str", choices=("line", "point"), doc="string attachment on the underside"),
    **{k: Param("float", doc=f"gait {k}") for k in GAIT_FIELDS}},
    _run_bell, _check_bell, ("fz_peak_N", "fz_impulse_Ns", "margin_travel_mm"),
    "the axisymmetric bell FSI case")

#: the task kinds, by name
KINDS = {k.name: k for k in (MODULUS, DAMPING, FIN, BELL)}
