"""The calibration record (``calibration.json``): build, validate, write, load.

A record is a plain JSON-ready ``dict`` with the keys fixed by the project
contract (schema ``"matcal.calibration/1"``): ``specimen``, ``test``,
``model``, ``parameters``, ``fit``, ``measurement``, ``diagnosis`` and
``provenance``. Extra keys are welcome; matcal itself adds

- ``series``: downsampled arrays for re-rendering the report (see
  :data:`SERIES_KEYS`),
- ``camera``: the mm -> px mapping of the reference frame (see
  :func:`camera_block`),
- ``frame_image``: the reference video frame, a PNG path relative to the
  record's directory,
- ``specimens``: every specimen when several were fitted jointly (``specimen``
  then holds the first).

The schema is checked by hand (:func:`validate_record`) on write and on read;
the first bad key is named in a one-line :class:`~matcal.errors.InputError`,
e.g. ``calibration record: parameters.E.stderr must be a number``.

Example
-------
>>> rec = build_record(None, "decay", model={}, parameters={},
...                    fit={"residual_rms_mm": None, "n_points": 480},
...                    measurement={"period_s": 0.425, "damping_ratio": 0.0138},
...                    command="matcal fit-damping trace.csv")
>>> validate_record(rec) is rec
True
"""
from __future__ import annotations

import datetime as _dt
import hashlib
import json
import math
import numbers
import re
from pathlib import Path
from typing import Any, Iterable, Mapping, NamedTuple

import numpy as np

from . import __version__
from .atomic import atomic_write_text, check_writable
from .errors import InputError
from .specimen import Specimen

__all__ = [
    "SCHEMA", "EFFECT_NAMES", "DAMPING_MODELS", "PARAMETER_UNITS", "SERIES_KEYS",
    "build_record", "validate_record", "write_record", "load_record",
    "record_to_json", "sha256_file", "parameters_from_fit", "fit_from_fit",
    "decay_series", "sag_series", "modal_series", "fit_lab_to_paper", "camera_block", "downsample_series",
    "RecordMaterial", "material_from_record",
]

#: schema tag of every record this module writes or reads.
SCHEMA = "matcal.calibration/1"

#: the diagnosis vocabulary of the contract (extend here when an effect is added).
EFFECT_NAMES = (
    "parallax", "clamp_rotation", "gravity_tilt", "initial_curvature", "creep",
    "air_drag", "coulomb_friction", "second_mode", "gravity_prestress",
)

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

_MAX_POINTS = 1500
_HEX64 = re.compile(r"^[0-9a-f]{64}$")
_CREATED = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?Z$")


# =================================================================== build
def build_record(specimen: Specimen | Mapping | Iterable | None, test: str, model: Mapping,
                 parameters: Mapping, fit: Mapping, measurement: Mapping,
                 diagnosis: Mapping | None = None, inputs: Iterable = (), command: str = "",
                 series: Mapping | None = None, extras: Mapping | None = None,
                 max_points: int = _MAX_POINTS) -> dict:
    """Assemble a validated calibration record.

    Parameters
    ----------
    specimen : Specimen, dict, list of them, or None
        The specimen as parsed; ``None`` for a measurement-only record. A list
        (joint fit of several strips) stores the first as ``specimen`` and all
        in ``specimens``.
    test : {"sag", "decay"}
    model : dict
        ``kinematics``, ``plane``, ``material``, ``damping``, ``effects``.
        Missing keys are filled: ``plane`` from the specimen, ``effects`` from
        the diagnosis, others ``None``.
    parameters : dict
        ``name -> {"value", "unit", "stderr", "ci95"}`` (what
        ``FitResult.to_record_parameters()`` returns), or ``name -> object``
        with ``.value/.stderr/.ci95/.unit`` attributes, or ``name -> float``
        (a fixed, not fitted, value: stored with ``"fixed": true``). A missing
        ``ci95`` is ``value -/+ 1.96 stderr``; a missing unit is taken from
        :data:`PARAMETER_UNITS`. A ``FitResult`` itself is accepted too
        (:func:`parameters_from_fit`: adds budget and identifiability). Extra
        keys per parameter are kept; the report reads ``budget``
        (``{input: {"share": 0-1, ...}}`` or ``{input: share}``).
    fit : dict or FitResult
        ``residual_rms_mm`` (mm or None), ``n_points`` (int), extra keys kept
        (the report prints ``noise_mm`` and ``warnings``); a FitResult goes
        through :func:`fit_from_fit`.
    measurement : dict
        ``scale_mm_per_px``, ``period_s``, ``damping_ratio`` (missing -> None),
        optional ``backbone`` ``{"amplitude", "frequency_hz", "damping_ratio"}``.
    diagnosis : dict, Diagnosis or None
        The contract's diagnosis block, or an object with ``to_record()``
        (:class:`matcal.diagnose.Diagnosis`). ``before``/``after`` without
        ``residual_rms_mm`` (a residual not in mm) get it as null.
    inputs : iterable of path
        Files the record was made from; their sha256 is computed here.
    command : str
        The command line.
    series : dict of array_like, optional
        Arrays for the report (:data:`SERIES_KEYS`); arrays with more than
        ``max_points`` rows are thinned, the same rows for every array of that
        length, so paired arrays stay paired.
    extras : dict, optional
        Extra top-level keys (``camera``, ``frame_image``, ...).

    Returns
    -------
    dict
        JSON-ready (plain Python types), already validated.
    """
    specs = _specimen_dicts(specimen)
    if hasattr(diagnosis, "to_record"):
        diagnosis = diagnosis.to_record()
    diag = None if diagnosis is None else _diagnosis_block(diagnosis)
    if hasattr(parameters, "to_record_parameters"):
        parameters = parameters_from_fit(parameters)
    if hasattr(fit, "to_record_parameters"):
        fit = fit_from_fit(fit)
    rec: dict[str, Any] = {
        "schema": SCHEMA,
        "specimen": specs[0] if specs else None,
        "test": test,
        "model": _model_block(model, specs, diag),
        "parameters": {str(k): _parameter_block(k, v) for k, v in dict(parameters).items()},
        "fit": _plain(dict(fit)),
        "measurement": _measurement_block(measurement),
        "diagnosis": diag,
        "provenance": {
            "inputs": [{"path": str(p), "sha256": sha256_file(p)} for p in inputs],
            "matcal_version": __version__,
            "created": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "command": str(command),
        },
    }
    if len(specs) > 1:
        rec["specimens"] = specs
    if series:
        rec["series"] = downsample_series(series, max_points)
    for k, v in dict(extras or {}).items():
        if k in rec:
            raise InputError(f"calibration record: extras key '{k}' clashes with a required key")
        rec[k] = _plain(v)
    return validate_record(rec)


def parameters_from_fit(result) -> dict:
    """``result.to_record_parameters()`` plus each parameter's budget and identifiability.

    ``result`` is a :class:`matcal.fit.result.FitResult`; adds
    ``budget: {input: {"stderr", "share", "kind"}}`` (share of the variance,
    0-1) and ``identifiability: {"sensitivity", "relative_stderr",
    "max_correlation", "correlated_with", "determined"}`` to every varied
    parameter.
    """
    out = _plain(result.to_record_parameters())
    ident = result.identifiability
    for name, terms in result.budget.items():
        if name in out:
            out[name]["budget"] = {k: {"stderr": _finite_or_none(t.stderr),
                                       "share": _finite_or_none(t.share), "kind": t.kind}
                                   for k, t in terms.items()}
    for name, idf in ident.items():
        if name in out:
            out[name]["identifiability"] = {
                "sensitivity": _finite_or_none(idf.sensitivity),
                "relative_stderr": _finite_or_none(idf.relative_stderr),
                "max_correlation": _finite_or_none(idf.max_correlation),
                "correlated_with": idf.correlated_with, "determined": bool(idf.determined)}
    return out


def fit_from_fit(result) -> dict:
    """The record's ``fit`` block from a FitResult: rms, n_points, dof, warnings.

    ``residual_rms_mm`` is the residual RMS when the residual is in mm, else
    null with ``residual_rms`` / ``residual_unit`` beside it.
    """
    rms = _finite_or_none(result.rms)
    out = {"residual_rms_mm": rms if result.residual_unit == "mm" else None,
           "n_points": int(result.n_points), "dof": int(result.dof),
           "warnings": [str(w) for w in result.warnings]}
    if result.residual_unit != "mm":
        out.update(residual_rms=rms, residual_unit=result.residual_unit)
    return out


def decay_series(analysis, before=None) -> dict:
    """Report series of a decay from a :class:`matcal.fit.trace.DecayAnalysis`.

    Parameters
    ----------
    analysis : DecayAnalysis-like
        ``t_s``, ``signal``, ``fitted``, ``unit``, ``x0``, ``damping_ratio``,
        ``omega_rad_s``, ``offset``, ``log_decrement``, ``log_decrement_amplitude``.
    before : (nt,) array_like, optional
        Fitted signal before the diagnosis, at ``analysis.t_s``.
    """
    out = {"t_s": analysis.t_s, "trace": analysis.signal, "trace_fit": analysis.fitted,
           "trace_unit": analysis.unit,
           "envelope": {"x0": float(analysis.x0), "zeta": float(analysis.damping_ratio),
                        "omega_rad_s": float(analysis.omega_rad_s),
                        "t0_s": float(analysis.t_s[0]), "offset": float(analysis.offset)},
           "cycle_amplitude": analysis.log_decrement_amplitude,
           "log_decrement": analysis.log_decrement}
    if before is not None:
        out["before_trace_fit"] = before
    return out


def sag_series(fit, measured_centerline_mm, before=None, noise_mm=None, frame: int = 0) -> dict:
    """Report series of a sag fit from a :class:`matcal.fit.modulus.SagFit`.

    Parameters
    ----------
    fit, before : SagFit-like
        ``s_mm``, ``residuals``, ``curves`` (per measurement); ``before`` is
        the fit without the diagnosis effects.
    measured_centerline_mm : (n, 2) array_like, mm
        The measured points of measurement ``frame``.
    noise_mm : float, optional
        Noise floor (1 sigma), mm.
    """
    out = {"s_mm": fit.s_mm[frame], "measured_centerline_mm": measured_centerline_mm,
           "model_centerline_mm": fit.curves[frame], "residual_mm": fit.residuals[frame]}
    if before is not None:
        out["before_model_centerline_mm"] = before.curves[frame]
        out["before_residual_mm"] = before.residuals[frame]
    if noise_mm is not None:
        out["noise_mm"] = float(noise_mm)
    return out


def modal_series(points, zeta_model=None) -> dict:
    """Report series of a damping fit: the decays placed on the modal model.

    Parameters
    ----------
    points : sequence of ModalPoint-like
        ``label``, ``free_length_mm``, ``zeta``, ``zeta_stderr``,
        ``omega_rad_s``, ``material_share`` (:func:`matcal.fit.damping.modal_points`).
    zeta_model : (k,) array_like, optional
        The fitted damping model's zeta at each point
        (:func:`matcal.fit.damping.predicted_zeta`).

    Returns
    -------
    dict
        ``{"modal_points": {...}}`` to merge into ``series``.
    """
    pts = list(points)
    block = {"label": [str(p.label) for p in pts],
             **{k: [float(getattr(p, k)) for p in pts]
                for k in ("free_length_mm", "zeta", "zeta_stderr", "omega_rad_s",
                          "material_share")}}
    if zeta_model is not None:
        block["zeta_model"] = [float(z) for z in np.asarray(zeta_model, float)]
    return {"modal_points": block}


def sha256_file(path: str | Path, chunk: int = 1 << 20) -> str:
    """sha256 hex digest of a file, read in ``chunk``-byte pieces."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"calibration record: input file not found: {p}")
    h = hashlib.sha256()
    with open(p, "rb") as fh:
        for block in iter(lambda: fh.read(chunk), b""):
            h.update(block)
    return h.hexdigest()


def camera_block(homography_mm_to_px, image_size_px=None, distortion=None,
                 lab_to_paper=None) -> dict:
    """The record's ``camera`` key: how lab-frame mm map onto the reference frame.

    Parameters
    ----------
    homography_mm_to_px : (3, 3) array_like or CameraModel
        Maps homogeneous lab-frame mm ``(x, y, 1)`` to *undistorted* pixels.
        A :class:`matcal.video.grid.CameraModel` (paper mm -> px, with its
        ``k``, ``center_px``, ``r0_px``, ``image_size``) is accepted too;
        then ``lab_to_paper`` (3, 3), the homogeneous map of lab-frame mm to
        paper mm (default identity), is composed in and the distortion and
        image size are taken from the camera.
    image_size_px : (2,) int, optional
        ``(width, height)`` of the reference frame.
    distortion : dict, optional
        ``{"center_px": [cx, cy], "k1": .., "k2": .., "norm_px": r0}``: a
        point at undistorted radius r from the centre is drawn at
        ``r * (1 + k1 (r/r0)^2 + k2 (r/r0)^4)`` (the convention of
        :mod:`matcal.video.grid`).
    """
    if hasattr(homography_mm_to_px, "H") and hasattr(homography_mm_to_px, "k"):
        cam = homography_mm_to_px
        A = np.eye(3) if lab_to_paper is None else np.asarray(lab_to_paper, float)
        homography_mm_to_px = np.asarray(cam.H, float) @ A
        image_size_px = image_size_px if image_size_px is not None else cam.image_size
        if distortion is None:
            distortion = {"center_px": [float(c) for c in cam.center_px],
                          "k1": float(cam.k[0]), "k2": float(cam.k[1]),
                          "norm_px": float(cam.r0_px)}
    H = np.asarray(homography_mm_to_px, float)
    if H.shape != (3, 3):
        raise InputError("calibration record: camera.homography_mm_to_px must be 3x3")
    out = {"homography_mm_to_px": H.tolist(),
           "image_size_px": None if image_size_px is None else [int(v) for v in image_size_px],
           "distortion": None if distortion is None else _plain(dict(distortion))}
    return out


def fit_lab_to_paper(lab_mm, paper_mm) -> np.ndarray:
    """Affine map lab-frame mm -> paper mm from corresponding points (least squares).

    Parameters
    ----------
    lab_mm, paper_mm : (n, 2) array_like, mm, n >= 3
        The same points in the lab frame (a measured centerline) and on the
        paper (``camera.px_to_mm`` of its pixels).

    Returns
    -------
    (3, 3) ndarray
        Homogeneous matrix for :func:`camera_block`'s ``lab_to_paper``.
    """
    a, b = np.asarray(lab_mm, float).reshape(-1, 2), np.asarray(paper_mm, float).reshape(-1, 2)
    ok = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(b), axis=1)
    if ok.sum() < 3:
        raise InputError("calibration record: need >= 3 finite point pairs to place the lab frame")
    X = np.column_stack([a[ok], np.ones(ok.sum())])
    coef, *_ = np.linalg.lstsq(X, b[ok], rcond=None)
    return np.vstack([coef.T, [0.0, 0.0, 1.0]])


def downsample_series(series: Mapping, max_points: int = _MAX_POINTS,
                      envelope_keys: tuple = ("trace", "residual_mm")) -> dict:
    """Thin every array longer than ``max_points`` rows to at most that many rows.

    Arrays of the same length get the same row selection (first and last row
    always kept), so ``t_s`` and ``trace`` stay aligned. When one of
    ``envelope_keys`` is in a group, the rows are chosen by min/max decimation
    of that array (its smallest and largest value in each of
    ``max_points / 2`` equal buckets), so an oscillation of many cycles keeps
    its envelope instead of aliasing; other groups are thinned at a uniform
    stride. Scalars, strings and dicts pass through. Floats are kept to 7
    significant digits.
    """
    arrays = {k: v for k, v in series.items()
              if not isinstance(v, (str, Mapping)) and np.ndim(v) >= 1}
    picks = {}
    for key in [k for k in envelope_keys if k in arrays] + list(arrays):
        n = len(arrays[key])
        if n > max_points and n not in picks:
            picks[n] = (_minmax_rows(np.asarray(arrays[key], float), max_points)
                        if key in envelope_keys and np.ndim(arrays[key]) == 1
                        else np.unique(np.linspace(0, n - 1, max_points).round().astype(int)))
    out = {}
    for k, v in series.items():
        if k in arrays:
            a = np.asarray(v, float)
            if len(a) in picks:
                a = a[picks[len(a)]]
            out[k] = _nan_to_none(_round(a).tolist())
        else:
            out[k] = _plain(v)
    return out


def _minmax_rows(a: np.ndarray, max_points: int) -> np.ndarray:
    """Row indices: first, last, and the argmin/argmax of ``a`` in each bucket."""
    n = len(a)
    edges = np.linspace(0, n, max(max_points // 2 - 1, 1) + 1).round().astype(int)
    rows = [0, n - 1]
    filled = np.where(np.isfinite(a), a, np.nan)
    for lo, hi in zip(edges[:-1], edges[1:]):
        seg = filled[lo:hi]
        if hi > lo and np.isfinite(seg).any():
            rows += [lo + int(np.nanargmin(seg)), lo + int(np.nanargmax(seg))]
    return np.unique(rows)[:max_points]


def record_to_json(rec: Mapping) -> str:
    """The record as indented JSON text (no NaN/Infinity allowed).

    Every block is indented for reading, except the arrays of ``series``,
    which are written one array per line.
    """
    try:
        head = {k: v for k, v in rec.items() if k != "series"}
        text = json.dumps(head, indent=1, allow_nan=False)
        series = rec.get("series")
        if series is None:
            return text + "\n"
        body = ",\n".join(f"  {json.dumps(str(k))}: "
                          f"{json.dumps(v, separators=(',', ':'), allow_nan=False)}"
                          for k, v in series.items())
        sep = ",\n" if head else "\n"
        return text[:-2] + sep + ' "series": {\n' + body + "\n }\n}\n"
    except (TypeError, ValueError) as exc:
        raise InputError(f"calibration record: not JSON-serialisable ({exc})") from None


# =================================================================== write / load
def write_record(rec: Mapping, path: str | Path, force: bool = False) -> Path:
    """Validate and atomically write a record; never overwrite without ``force``.

    Raises
    ------
    InputError
        Invalid record (nothing written) or ``path`` exists and not ``force``.
    """
    p = check_writable(path, force)
    validate_record(rec)
    return atomic_write_text(p, record_to_json(rec), force=force)


def load_record(path: str | Path) -> dict:
    """Read and validate a record; one-line errors name the file and the key."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"calibration record not found: {p}")
    try:
        rec = json.loads(p.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise InputError(f"{p}: not a calibration record (not UTF-8 text)") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{p}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot read ({exc.strerror})") from None
    try:
        return validate_record(rec)
    except InputError as exc:
        raise InputError(f"{p}: {exc}") from None


# =================================================================== validate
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
            want = _expected_unit(name)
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
        effects = self.need(g, "effects", "diagnosis")
        if not isinstance(effects, list):
            self.fail("diagnosis.effects", "must be a list")
        for i, e in enumerate(effects):
            key = f"diagnosis.effects[{i}]"
            self.table(e, key)
            self.string(self.need(e, "name", key), f"{key}.name", choices=EFFECT_NAMES)
            self.number(self.need(e, "value", key), f"{key}.value")
            self.string(self.need(e, "unit", key), f"{key}.unit")
            self.number(self.need(e, "delta_bic", key), f"{key}.delta_bic")
            if e.get("stderr") is not None:
                self.number(e["stderr"], f"{key}.stderr", minimum=0)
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

    def provenance(self, p):
        self.table(p, "provenance")
        inputs = self.need(p, "inputs", "provenance")
        if not isinstance(inputs, list):
            self.fail("provenance.inputs", "must be a list")
        for i, item in enumerate(inputs):
            key = f"provenance.inputs[{i}]"
            self.table(item, key)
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


# =================================================================== material for FSI
class RecordMaterial(NamedTuple):
    """What a simulation needs from a record (unpacks as ``E, nu, rho, damping``).

    ``damping`` is ``None`` or ``{"model": "rayleigh", "alpha": .., "beta": ..}``
    (``"kelvin-voigt"``: ``tau``; ``"maxwell"``: ``G_i``/``tau_i``), SI units.
    """

    E: float
    nu: float
    rho: float
    damping: dict | None


def material_from_record(rec: Mapping) -> RecordMaterial:
    """E (Pa), Poisson ratio, density (kg/m^3) and damping parameters of a record.

    Raises
    ------
    InputError
        The record has no specimen (measurement only) or no parameter E.
    """
    validate_record(rec)
    if rec["specimen"] is None:
        raise InputError("calibration record has no specimen (measurement only): "
                         "no material to simulate")
    if "E" not in rec["parameters"]:
        raise InputError("calibration record has no parameters.E")
    mat = rec["specimen"]["material"]
    model = rec["model"]["damping"]
    damping = None
    if model is not None:
        names = {"rayleigh": lambda n: n in ("alpha", "beta"),
                 "kelvin-voigt": lambda n: n == "tau",
                 "maxwell": lambda n: n.startswith(("G_", "tau_"))}[model]
        damping = {"model": model}
        damping.update({n: float(p["value"]) for n, p in rec["parameters"].items() if names(n)})
    return RecordMaterial(float(rec["parameters"]["E"]["value"]), float(mat["poisson"]),
                          float(mat["density_kg_m3"]), damping)


# =================================================================== helpers
def _expected_unit(name: str) -> str | None:
    if name in PARAMETER_UNITS:
        return PARAMETER_UNITS[name]
    for prefix, unit in _PREFIX_UNITS.items():
        if name.startswith(prefix):
            return unit
    return None


def _specimen_dicts(specimen) -> list[dict]:
    if specimen is None:
        return []
    items = specimen if isinstance(specimen, (list, tuple)) else [specimen]
    out = []
    for s in items:
        out.append(s.to_dict() if isinstance(s, Specimen) else _plain(dict(s)))
    return out


def _model_block(model: Mapping, specs: list[dict], diag: dict | None) -> dict:
    m = _plain(dict(model))
    if "plane" not in m:
        m["plane"] = Specimen.from_dict(specs[0]).plane if specs else None
    if "effects" not in m:
        m["effects"] = [e["name"] for e in diag.get("effects", [])] if diag else []
    for k in ("kinematics", "material", "damping"):
        m.setdefault(k, None)
    return m


def _parameter_block(name, p) -> dict:
    if isinstance(p, numbers.Real) and not isinstance(p, bool):
        return {"value": float(p), "unit": _expected_unit(str(name)) or "",
                "stderr": None, "ci95": None, "fixed": True}
    if not isinstance(p, Mapping):  # Parameter-like object
        p = {k: getattr(p, k) for k in ("value", "unit", "stderr", "ci95") if hasattr(p, k)}
    out = _plain(dict(p))
    if isinstance(out.get("budget"), Mapping):
        out["budget"] = {k: (t if isinstance(t, Mapping) else {"share": t})
                         for k, t in out["budget"].items()}
    if not out.get("unit"):
        out["unit"] = _expected_unit(str(name)) or out.get("unit") or ""
    if out.get("ci95") is None and isinstance(out.get("stderr"), numbers.Real) \
            and isinstance(out.get("value"), numbers.Real):
        out["ci95"] = [out["value"] - 1.96 * out["stderr"], out["value"] + 1.96 * out["stderr"]]
    return out


def _diagnosis_block(diagnosis: Mapping) -> dict:
    """Plain copy; before/after get ``residual_rms_mm`` (null when the residual is not in mm).

    Non-finite before/after parameter values become null.
    """
    d = _plain(dict(diagnosis))
    for side in ("before", "after"):
        b = d.get(side)
        if isinstance(b, dict):
            b.setdefault("residual_rms_mm", None)
            b["residual_rms_mm"] = _finite_or_none(b["residual_rms_mm"]) \
                if isinstance(b["residual_rms_mm"], numbers.Real) else b["residual_rms_mm"]
            if isinstance(b.get("parameters"), dict):
                b["parameters"] = {k: (_finite_or_none(v) if isinstance(v, float) else v)
                                   for k, v in b["parameters"].items()}
    return d


def _measurement_block(measurement: Mapping) -> dict:
    m = _plain(dict(measurement))
    for k in ("scale_mm_per_px", "period_s", "damping_ratio"):
        m.setdefault(k, None)
    return m


def _round(a: np.ndarray) -> np.ndarray:
    """Round to 7 significant digits (keeps the JSON small)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        mag = np.where(np.isfinite(a) & (a != 0), np.floor(np.log10(np.abs(a))), 0)
    scale = 10.0 ** (6 - mag)
    return np.where(np.isfinite(a), np.round(a * scale) / scale, a)


def _nan_to_none(v):
    """Replace NaN/inf in nested lists by None (JSON null)."""
    if isinstance(v, list):
        return [_nan_to_none(x) for x in v]
    return v if math.isfinite(v) else None


def _finite_or_none(x):
    return float(x) if x is not None and math.isfinite(x) else None


def _plain(v):
    """numpy scalars/arrays, tuples and Paths -> plain JSON types (recursively)."""
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, numbers.Integral):
        return int(v)
    if isinstance(v, numbers.Real):
        return float(v)
    if isinstance(v, Path):
        return str(v)
    return v
