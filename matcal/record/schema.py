"""The calibration record's schema: contract constants and the hand-written check.

:func:`validate_record` checks a record (a plain JSON-ready ``dict``, schema
``"matcal.calibration/1"``) against the project contract and names the first
bad key in a one-line :class:`~matcal.errors.InputError`, e.g.
``calibration record: parameters.E.stderr must be a number``. The
vocabulary the contract fixes lives here: :data:`EFFECT_NAMES` (read from
the effect registry, :mod:`matcal.diagnose.registry`), :data:`DAMPING_MODELS`, :data:`PARAMETER_UNITS` and the
report's :data:`SERIES_KEYS`. :func:`to_plain` turns numpy values into the
plain JSON types the schema allows.
"""
from __future__ import annotations

import math
import numbers
import re
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..diagnose.registry import EFFECT_NAMES
from ..errors import InputError
from ..specimen import Specimen

__all__ = ["SCHEMA", "EFFECT_NAMES", "DAMPING_MODELS", "PARAMETER_UNITS", "SERIES_KEYS",
           "validate_record", "expected_unit", "to_plain", "finite_or_none"]

#: schema tag of every record this module writes or reads.
SCHEMA = "matcal.calibration/1"


#: ``model.damping`` values (``None`` for a sag record).
DAMPING_MODELS = ("rayleigh", "kelvin-voigt", "maxwell")

#: units the named parameters must carry. Maxwell branches are ``G_<i>`` / ``tau_<i>``.
PARAMETER_UNITS = {"E": "Pa", "alpha": "1/s", "beta": "s", "tau": "s"}
_PREFIX_UNITS = {"G_": "Pa", "tau_": "s"}

#: series the report knows how to draw (all optional; arrays, lab-frame mm, s).
SERIES_KEYS = {
    "s_mm": "(n,) arc length of the measured points, mm",
    "measured_centerline_mm": "(n, 2) measured centerline, lab frame, mm",
    "model_centerline_mm": "(m, 2) fitted model centerline, lab frame, mm",
    "residual_mm": "(n,) signed normal residual at s_mm, mm",
    "noise_mm": "scalar noise floor (1 sigma) of the residual, mm",
    "measured_centerline_px": "(n, 2) the same points in the reference frame, px",
    "model_centerline_px": "(m, 2) the model curve in the reference frame, px",
    "before_model_centerline_mm": "(m, 2) model curve before the diagnosis, mm",
    "before_model_centerline_px": "(m, 2) the same in px",
    "before_residual_mm": "(n,) residual at s_mm before the diagnosis, mm",
    "t_s": "(nt,) time of the trace, s",
    "trace": "(nt,) measured signal (unit in series.trace_unit)",
    "trace_fit": "(nt,) fitted damped sinusoid at t_s",
    "before_trace_fit": "(nt,) fitted signal before the diagnosis",
    "trace_unit": "str, unit of trace (default mm)",
    "envelope": "{x0, zeta, omega_rad_s, t0_s, offset}: x0*exp(-zeta*omega*(t-t0))/sqrt(1-zeta^2)",
    "cycle_amplitude": "(k,) amplitude of each cycle, trace unit",
    "log_decrement": "(k,) log decrement of each cycle",
    "modal_points": "{label, free_length_mm, zeta, zeta_stderr, omega_rad_s, material_share, "
                    "zeta_model}: each decay on the modal model (lists of equal length)",
}

_HEX64 = re.compile(r"^[0-9a-f]{64}$")
_CREATED = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?Z$")


def validate_record(d: Any) -> Any:
    """Check a record against the contract schema; return it unchanged.

    Checks required keys, types, units of the named parameters, finite
    numbers, ``ci95[0] <= value <= ci95[1]``, effect names against
    :data:`EFFECT_NAMES`, the specimen (re-parsed), the provenance hashes and
    time stamp. Extra keys are allowed.

    Raises
    ------
    InputError
        ``calibration record: <key> <problem>`` for the first bad key.
    """
    _Checker().record(d)
    return d


class _Checker:
    """Hand-written schema check; each method validates one block."""

    def fail(self, key: str, problem: str):
        raise InputError(f"calibration record: {key} {problem}")

    def need(self, d: Mapping, key: str, where: str):
        if key not in d:
            self.fail(f"{where}.{key}" if where else key, "is missing")
        return d[key]

    def table(self, v, key: str) -> Mapping:
        if not isinstance(v, Mapping):
            self.fail(key, "must be an object")
        return v

    def number(self, v, key: str, nullable=False, minimum=None):
        if v is None and nullable:
            return
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            self.fail(key, "must be a number" + (" or null" if nullable else ""))
        if not math.isfinite(float(v)):
            self.fail(key, "must be finite")
        if minimum is not None and v < minimum:
            self.fail(key, f"must be >= {minimum}")

    def string(self, v, key: str, nullable=False, choices=None):
        if v is None and nullable:
            return
        if not isinstance(v, str):
            self.fail(key, "must be a string" + (" or null" if nullable else ""))
        if choices is not None and v not in choices:
            self.fail(key, f"must be one of {list(choices)}, got {v!r}")

    def objects(self, v, key: str):
        """Yield ``(item, "key[i]")`` for a list of objects (the list and each item checked)."""
        if not isinstance(v, list):
            self.fail(key, "must be a list")
        for i, item in enumerate(v):
            yield self.table(item, f"{key}[{i}]"), f"{key}[{i}]"

    def numbers(self, v, key: str, n=None):
        if not isinstance(v, list):
            self.fail(key, "must be a list of numbers")
        if n is not None and len(v) != n:
            self.fail(key, f"must have {n} entries, got {len(v)}")
        for i, x in enumerate(v):
            self.number(x, f"{key}[{i}]")

    # ------------------------------------------------------------ blocks
    def record(self, d):
        self.table(d, "record")
        schema = self.need(d, "schema", "")
        if schema != SCHEMA:
            self.fail("schema", f"must be {SCHEMA!r}, got {schema!r}")
        for key in ("specimen", "test", "model", "parameters", "fit", "measurement",
                    "diagnosis", "provenance"):
            self.need(d, key, "")
        self.string(d["test"], "test", choices=("sag", "decay"))
        self.specimen(d["specimen"], d["test"], "specimen")
        if "specimens" in d:
            if not isinstance(d["specimens"], list) or not d["specimens"]:
                self.fail("specimens", "must be a non-empty list")
            for i, s in enumerate(d["specimens"]):
                self.specimen(s, d["test"], f"specimens[{i}]")
        self.model(d["model"])
        self.parameters(d["parameters"])
        self.fit(d["fit"])
        self.measurement(d["measurement"])
        if d["diagnosis"] is not None:
            self.diagnosis(d["diagnosis"])
        self.provenance(d["provenance"])
        if "camera" in d and d["camera"] is not None:
            self.camera(d["camera"])
        if "frame_image" in d:
            self.string(d["frame_image"], "frame_image", nullable=True)
        if "series" in d:
            self.table(d["series"], "series")

    def specimen(self, s, test, key):
        if s is None:
            return
        self.table(s, key)
        try:
            spec = Specimen.from_dict(s)
        except InputError as exc:
            self.fail(key, f"is not a valid specimen ({exc})")
        if spec.setup.test != test:
            self.fail(f"{key}.setup.test", f"is {spec.setup.test!r} but the record's test is {test!r}")

    def model(self, m):
        self.table(m, "model")
        for k in ("kinematics", "plane", "material", "damping", "effects"):
            self.need(m, k, "model")
        self.string(m["kinematics"], "model.kinematics", nullable=True)
        self.string(m["plane"], "model.plane", nullable=True,
                    choices=("strain", "stress", "axisymmetric"))
        self.string(m["material"], "model.material", nullable=True)
        self.string(m["damping"], "model.damping", nullable=True, choices=DAMPING_MODELS)
        self.effect_list(m["effects"], "model.effects")

    def effect_list(self, v, key):
        if not isinstance(v, list):
            self.fail(key, "must be a list of effect names")
        for i, name in enumerate(v):
            self.string(name, f"{key}[{i}]", choices=EFFECT_NAMES)

    def parameters(self, ps):
        self.table(ps, "parameters")
        for name, p in ps.items():
            key = f"parameters.{name}"
            self.table(p, key)
            for k in ("value", "unit", "stderr", "ci95"):
                self.need(p, k, key)
            fixed = p.get("fixed", False)
            if not isinstance(fixed, bool):
                self.fail(f"{key}.fixed", "must be true or false")
            ident = p.get("identified", True)
            if not isinstance(ident, bool):
                self.fail(f"{key}.identified", "must be true or false")
            if p.get("budget") is not None:
                self.budget(p["budget"], f"{key}.budget")
            fixed = fixed or not ident  # null stderr/ci95 allowed: not measured
            self.number(p["value"], f"{key}.value")
            self.string(p["unit"], f"{key}.unit")
            want = expected_unit(name)
            if want is not None and p["unit"] != want:
                self.fail(f"{key}.unit", f"must be {want!r}, got {p['unit']!r}")
            self.number(p["stderr"], f"{key}.stderr", nullable=fixed, minimum=0)
            if p["ci95"] is None and fixed:
                continue
            self.numbers(p["ci95"], f"{key}.ci95", n=2)
            lo, hi = p["ci95"]
            if not lo <= p["value"] <= hi:
                self.fail(f"{key}.ci95", f"must bracket the value: {lo} <= {p['value']} <= {hi}")

    def budget(self, b, key):
        self.table(b, key)
        for name, term in b.items():
            share = term.get("share") if isinstance(term, Mapping) else term
            self.number(share, f"{key}.{name}" + (".share" if isinstance(term, Mapping) else ""),
                        minimum=0, nullable=True)

    def fit(self, f):
        self.table(f, "fit")
        self.number(self.need(f, "residual_rms_mm", "fit"), "fit.residual_rms_mm",
                    nullable=True, minimum=0)
        n = self.need(f, "n_points", "fit")
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 0:
            self.fail("fit.n_points", "must be an integer >= 0")

    def measurement(self, m):
        self.table(m, "measurement")
        for k in ("scale_mm_per_px", "period_s", "damping_ratio"):
            self.number(self.need(m, k, "measurement"), f"measurement.{k}", nullable=True)
        for k in ("scale_mm_per_px", "period_s"):
            if m[k] is not None and not m[k] > 0:
                self.fail(f"measurement.{k}", "must be > 0")
        if m.get("backbone") is not None:
            bb = self.table(m["backbone"], "measurement.backbone")
            n = None
            for k in ("amplitude", "frequency_hz", "damping_ratio"):
                v = self.need(bb, k, "measurement.backbone")
                self.numbers(v, f"measurement.backbone.{k}", n=n)
                n = len(v)

    def diagnosis(self, g):
        self.table(g, "diagnosis")
        for e, key in self.objects(self.need(g, "effects", "diagnosis"), "diagnosis.effects"):
            self.string(self.need(e, "name", key), f"{key}.name", choices=EFFECT_NAMES)
            self.number(self.need(e, "value", key), f"{key}.value")
            self.string(self.need(e, "unit", key), f"{key}.unit")
            self.number(self.need(e, "delta_bic", key), f"{key}.delta_bic")
            if e.get("stderr") is not None:
                self.number(e["stderr"], f"{key}.stderr", minimum=0)
            if "range" in e:
                self.effect_range(e, key)
        for a, key in self.objects(g.get("ambiguous", []), "diagnosis.ambiguous"):
            names = self.need(a, "names", key)
            if not isinstance(names, list) or len(names) < 2:
                self.fail(f"{key}.names", "must list at least two effect names")
            for i, n in enumerate(names):
                self.string(n, f"{key}.names[{i}]", choices=EFFECT_NAMES)
            for p, lohi in self.table(self.need(a, "parameters", key), f"{key}.parameters").items():
                self.numbers(lohi, f"{key}.parameters.{p}", n=2)
        for side in ("before", "after"):
            b = self.table(self.need(g, side, "diagnosis"), f"diagnosis.{side}")
            self.number(self.need(b, "residual_rms_mm", f"diagnosis.{side}"),
                        f"diagnosis.{side}.residual_rms_mm", nullable=True, minimum=0)
            ps = self.table(self.need(b, "parameters", f"diagnosis.{side}"),
                            f"diagnosis.{side}.parameters")
            for name, v in ps.items():
                self.number(v, f"diagnosis.{side}.parameters.{name}", nullable=True)
        u = self.need(g, "unexplained_structure", "diagnosis")
        if not isinstance(u, bool):
            self.fail("diagnosis.unexplained_structure", "must be true or false")

    def effect_range(self, e, key):
        """``range: [lo, hi]`` (null = unbounded); a named effect's value lies inside it."""
        r = e["range"]
        if not isinstance(r, list) or len(r) != 2:
            self.fail(f"{key}.range", "must be [lo, hi]")
        for i, v in enumerate(r):
            self.number(v, f"{key}.range[{i}]", nullable=True)
        lo = -math.inf if r[0] is None else r[0]
        hi = math.inf if r[1] is None else r[1]
        if not lo <= e["value"] <= hi:
            self.fail(f"{key}.value", f"{e['value']} is outside its admissible range {r}")

    def provenance(self, p):
        self.table(p, "provenance")
        for item, key in self.objects(self.need(p, "inputs", "provenance"), "provenance.inputs"):
            self.string(self.need(item, "path", key), f"{key}.path")
            h = self.need(item, "sha256", key)
            if not isinstance(h, str) or not _HEX64.match(h):
                self.fail(f"{key}.sha256", "must be 64 lower-case hex digits")
        self.string(self.need(p, "matcal_version", "provenance"), "provenance.matcal_version")
        created = self.need(p, "created", "provenance")
        if not isinstance(created, str) or not _CREATED.match(created):
            self.fail("provenance.created", "must be a UTC time like 2026-12-12T10:00:00Z")
        self.string(self.need(p, "command", "provenance"), "provenance.command")

    def camera(self, c):
        self.table(c, "camera")
        H = self.need(c, "homography_mm_to_px", "camera")
        if not isinstance(H, list) or len(H) != 3:
            self.fail("camera.homography_mm_to_px", "must be a 3x3 list")
        for i, row in enumerate(H):
            self.numbers(row, f"camera.homography_mm_to_px[{i}]", n=3)
        dist = c.get("distortion")
        if dist is not None:
            self.table(dist, "camera.distortion")
            self.numbers(self.need(dist, "center_px", "camera.distortion"),
                         "camera.distortion.center_px", n=2)
            for k in ("k1", "k2"):
                self.number(dist.get(k, 0.0), f"camera.distortion.{k}")
            self.number(dist.get("norm_px", 1.0), "camera.distortion.norm_px", minimum=1e-9)


def expected_unit(name: str) -> str | None:
    """Unit a named parameter must carry (``PARAMETER_UNITS``, ``G_<i>``, ``tau_<i>``), or None."""
    if name in PARAMETER_UNITS:
        return PARAMETER_UNITS[name]
    for prefix, unit in _PREFIX_UNITS.items():
        if name.startswith(prefix):
            return unit
    return None


def finite_or_none(x):
    """``float(x)``, or None for None, NaN and inf."""
    return float(x) if x is not None and math.isfinite(x) else None


def to_plain(v):
    """numpy scalars/arrays, tuples and Paths -> plain JSON types (recursively)."""
    if isinstance(v, Mapping):
        return {str(k): to_plain(x) for k, x in v.items()}
    if isinstance(v, np.ndarray):
        return to_plain(v.tolist())
    if isinstance(v, (list, tuple)):
        return [to_plain(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, numbers.Integral):
        return int(v)
    if isinstance(v, numbers.Real):
        return float(v)
    if isinstance(v, Path):
        return str(v)
    return v
