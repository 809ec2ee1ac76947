"""Building a calibration record: blocks from fit results, provenance, validation.

:func:`build_record` assembles the contract's blocks (``specimen``, ``test``,
``model``, ``parameters``, ``fit``, ``measurement``, ``diagnosis``,
``provenance``) from plain dicts or from fit objects
(:func:`parameters_from_fit`, :func:`fit_from_fit` for a
:class:`matcal.fit.result.FitResult`), hashes the input files
(:func:`sha256_file`) and returns the record validated
(:func:`matcal.record.schema.validate_record`).
"""
from __future__ import annotations

import datetime as _dt
import hashlib
import numbers
from pathlib import Path
from typing import Any, Iterable, Mapping

from .. import __version__
from ..errors import InputError
from ..specimen import Specimen
from .schema import SCHEMA, expected_unit, finite_or_none, to_plain, validate_record
from .series import MAX_POINTS, downsample_series

__all__ = ["build_record", "parameters_from_fit", "fit_from_fit", "sha256_file"]


def build_record(specimen: Specimen | Mapping | Iterable | None, test: str, model: Mapping,
                 parameters: Mapping, fit: Mapping, measurement: Mapping,
                 diagnosis: Mapping | None = None, inputs: Iterable = (), command: str = "",
                 series: Mapping | None = None, extras: Mapping | None = None,
                 max_points: int = MAX_POINTS) -> dict:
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
        ``ci95`` is ``value -/+ 1.96 stderr`` (:func:`matcal.fit.result.ci95_interval`); a missing unit is taken from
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
        "fit": to_plain(dict(fit)),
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
        rec[k] = to_plain(v)
    return validate_record(rec)


def parameters_from_fit(result) -> dict:
    """``result.to_record_parameters()`` plus each parameter's budget and identifiability.

    ``result`` is a :class:`matcal.fit.result.FitResult`; adds
    ``budget: {input: {"stderr", "share", "kind"}}`` (share of the variance,
    0-1) and ``identifiability: {"sensitivity", "relative_stderr",
    "max_correlation", "correlated_with", "determined"}`` to every varied
    parameter.
    """
    out = to_plain(result.to_record_parameters())
    ident = result.identifiability
    for name, terms in result.budget.items():
        if name in out:
            out[name]["budget"] = {k: {"stderr": finite_or_none(t.stderr),
                                       "share": finite_or_none(t.share), "kind": t.kind}
                                   for k, t in terms.items()}
    for name, idf in ident.items():
        if name in out:
            out[name]["identifiability"] = {
                "sensitivity": finite_or_none(idf.sensitivity),
                "relative_stderr": finite_or_none(idf.relative_stderr),
                "max_correlation": finite_or_none(idf.max_correlation),
                "correlated_with": idf.correlated_with, "determined": bool(idf.determined)}
    return out


def fit_from_fit(result) -> dict:
    """The record's ``fit`` block from a FitResult: rms, n_points, dof, warnings.

    ``residual_rms_mm`` is the residual RMS when the residual is in mm, else
    null with ``residual_rms`` / ``residual_unit`` beside it.
    """
    rms = finite_or_none(result.rms)
    out = {"residual_rms_mm": rms if result.residual_unit == "mm" else None,
           "n_points": int(result.n_points), "dof": int(result.dof),
           "warnings": [str(w) for w in result.warnings]}
    if result.residual_unit != "mm":
        out.update(residual_rms=rms, residual_unit=result.residual_unit)
    return out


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


def _specimen_dicts(specimen) -> list[dict]:
    if specimen is None:
        return []
    items = specimen if isinstance(specimen, (list, tuple)) else [specimen]
    out = []
    for s in items:
        out.append(s.to_dict() if isinstance(s, Specimen) else to_plain(dict(s)))
    return out


def _model_block(model: Mapping, specs: list[dict], diag: dict | None) -> dict:
    m = to_plain(dict(model))
    if "plane" not in m:
        m["plane"] = Specimen.from_dict(specs[0]).plane if specs else None
    if "effects" not in m:
        m["effects"] = [e["name"] for e in diag.get("effects", [])] if diag else []
    for k in ("kinematics", "material", "damping"):
        m.setdefault(k, None)
    return m


def _parameter_block(name, p) -> dict:
    if isinstance(p, numbers.Real) and not isinstance(p, bool):
        return {"value": float(p), "unit": expected_unit(str(name)) or "",
                "stderr": None, "ci95": None, "fixed": True}
    if not isinstance(p, Mapping):  # Parameter-like object
        p = {k: getattr(p, k) for k in ("value", "unit", "stderr", "ci95") if hasattr(p, k)}
    out = to_plain(dict(p))
    if isinstance(out.get("budget"), Mapping):
        out["budget"] = {k: (t if isinstance(t, Mapping) else {"share": t})
                         for k, t in out["budget"].items()}
    if not out.get("unit"):
        out["unit"] = expected_unit(str(name)) or out.get("unit") or ""
    if out.get("ci95") is None and isinstance(out.get("stderr"), numbers.Real) \
            and isinstance(out.get("value"), numbers.Real):
        from ..fit.result import ci95_interval
        out["ci95"] = list(ci95_interval(out["value"], out["stderr"]))
    return out


def _diagnosis_block(diagnosis: Mapping) -> dict:
    """Plain copy; before/after get ``residual_rms_mm`` (null when the residual is not in mm).

    Non-finite before/after parameter values become null.
    """
    d = to_plain(dict(diagnosis))
    for side in ("before", "after"):
        b = d.get(side)
        if isinstance(b, dict):
            b.setdefault("residual_rms_mm", None)
            b["residual_rms_mm"] = finite_or_none(b["residual_rms_mm"]) \
                if isinstance(b["residual_rms_mm"], numbers.Real) else b["residual_rms_mm"]
            if isinstance(b.get("parameters"), dict):
                b["parameters"] = {k: (finite_or_none(v) if isinstance(v, float) else v)
                                   for k, v in b["parameters"].items()}
    return d


def _measurement_block(measurement: Mapping) -> dict:
    m = to_plain(dict(measurement))
    for k in ("scale_mm_per_px", "period_s", "damping_ratio"):
        m.setdefault(k, None)
    return m
