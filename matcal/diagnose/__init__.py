"""Diagnosis: find the effect the model lacks, add it, report before and after.

>>> from matcal.diagnose import diagnose                      # doctest: +SKIP
>>> d = diagnose(measurements, spec)           # sag centerlines (photo or frames)
>>> d = diagnose((t_s, x_mm))                  # a decay trace
>>> record["diagnosis"] = d.to_record()

See :mod:`matcal.diagnose.loop` (the greedy BIC search),
:mod:`matcal.diagnose.effects` (the effect library) and
:mod:`matcal.diagnose.stats` (noise floor, structure tests).
"""
from __future__ import annotations

from .registry import (DECAY_CANDIDATES, REGISTRY, SAG_CANDIDATES, VOCABULARY, EffectDef,
                       SetUp, effect)

__all__ = ["diagnose", "diagnose_sag", "diagnose_decay", "diagnose_prestress", "Diagnosis",
           "EffectFound", "Trial", "SagDiagnosis", "DecayDiagnosis", "prestress_check", "PrestressCheck", "run_loop",
           "assess_structure", "noise_floor", "Structure", "VOCABULARY", "SAG_CANDIDATES",
           "DECAY_CANDIDATES", "DBIC_THRESHOLD", "SIGNAL_UNITS", "decay_units", "REGISTRY",
           "EffectDef", "SetUp", "effect"]

#: names served lazily (importing the registry alone stays light: the sag fit reads it)
_LAZY = {"effects": ("DecayDiagnosis", "PrestressCheck", "SagDiagnosis", "Trial", "decay_units",
                     "prestress_check"),
         "loop": ("DBIC_THRESHOLD", "Diagnosis", "EffectFound", "run_loop", "SIGNAL_UNITS"),
         "stats": ("Structure", "assess_structure", "noise_floor")}


def __getattr__(name):
    import importlib
    for mod, names in _LAZY.items():
        if name in names:
            return getattr(importlib.import_module(f"{__name__}.{mod}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def diagnose_sag(measurements, spec, *, model=None, nuisances=("offset",), declared=(),
                 candidates=None, problem=None, setup=None, **loop_kw):
    """Diagnose sag centerline(s) (StripMeasurement-like, one or a list of frames).

    ``problem`` may be an existing :class:`matcal.fit.modulus.SagProblem` (its
    solve cache is reused). ``declared``: effects already in the model.
    ``setup``: a :class:`SetUp` for the admissible ranges (default: from the
    specimen, with the registry's stated defaults).
    """
    from ..fit.modulus import SagProblem
    from .effects import SagDiagnosis
    from .loop import run_loop
    prob = problem or SagProblem(measurements, spec, model=model, nuisances=nuisances)
    return run_loop(SagDiagnosis(prob, setup=setup), candidates, declared=tuple(declared),
                    **loop_kw)


def diagnose_decay(t_s, x, *, f0_hz=None, zeta0=None, mode2_hz=None, declared=(),
                   candidates=None, unit: str = "mm", **loop_kw):
    """Diagnose one decay trace ``x(t)`` in ``unit`` (mm for video; a sensor
    trace's own unit, "" when its file names none: the texts then say
    "signal units")."""
    from .effects import DecayDiagnosis
    from .loop import run_loop
    prob = DecayDiagnosis(t_s, x, f0_hz=f0_hz, zeta0=zeta0, mode2_hz=mode2_hz, unit=unit)
    return run_loop(prob, candidates, declared=tuple(declared), **loop_kw)


def diagnose_prestress(spec, E: float, measured_period_s: float, period_stderr_s: float,
                       model=None):
    """``gravity_prestress`` for a bending-only baseline, as a :class:`Diagnosis`.

    The baseline predicts the hanging strip's first period from bending alone
    (E fixed, e.g. by a static calibration); the extension adds the
    self-weight (geometric) stiffness with a fitted factor ``gamma`` (value,
    1 = the full gravity prestress). ``before``/``after`` hold the predicted
    period and its relative error; the residual is in s.
    ``unexplained_structure`` is True when the prestressed model still
    misses the measurement by more than 3 stderr.
    """
    import math

    import numpy as np

    from .effects import Trial, prestress_check
    from .loop import DBIC_THRESHOLD, Diagnosis, EffectFound
    from .stats import Structure

    c = prestress_check(spec, E, measured_period_s, period_stderr_s, model=model)
    err_b = c.bending_only_period_s - measured_period_s
    err_a = c.prestressed_period_s - measured_period_s

    def trial(err, T, k):
        return Trial(err * err, k, (np.array([err]),), None, {}, None, (),
                     {"E": float(E), "period_s": float(T),
                      "period_error": float(T / measured_period_s - 1)})

    before, after = trial(err_b, c.bending_only_period_s, 0), trial(err_a, c.prestressed_period_s, 1)
    found, impossible = (), ()
    lo, hi = effect("gravity_prestress").range()
    if c.delta_bic < DBIC_THRESHOLD and lo <= c.gamma <= hi:
        found = (EffectFound("gravity_prestress", c.gamma, "1", c.gamma_stderr, c.delta_bic,
                             {"material_share": c.material_share, "range": [lo, hi],
                              "passed": {"delta_bic": c.delta_bic, "in_range": True},
                              "confidence": "high" if abs(err_a) < 3 * period_stderr_s else "low"}),)
    elif c.delta_bic < DBIC_THRESHOLD:
        impossible = ({"name": "gravity_prestress", "value": c.gamma, "unit": "1",
                       "delta_bic": c.delta_bic, "range": [lo, hi]},)
    st = lambda e: Structure(abs(e), period_stderr_s, abs(e) / period_stderr_s, 1.0, 1.0,  # noqa
                             bool(abs(e) > 3 * period_stderr_s))
    sa = st(err_a if found else err_b)
    return Diagnosis(found, before, after if found else before, st(err_b), sa,
                     bool(sa.structured or impossible),
                     ({"round": 1, "name": "gravity_prestress", "delta_bic": c.delta_bic,
                       "z": abs(c.gamma) / c.gamma_stderr if c.gamma_stderr > 0 else math.inf,
                       "value": c.gamma, "range": [lo, hi], "accepted": bool(found)},), "decay", "s",
                     out_of_range=impossible)


def diagnose(data, spec=None, **kw):
    """Dispatch: a ``(t_s, x)`` pair, a Trace/DecayAnalysis (``t_s`` and ``x``/``signal``,
    its ``unit`` unless ``unit=`` is given) -> :func:`diagnose_decay`; centerline
    measurement(s) with a sag ``spec`` -> :func:`diagnose_sag`."""
    if isinstance(data, tuple) and len(data) == 2 and not hasattr(data[0], "centerline_mm"):
        return diagnose_decay(data[0], data[1], **kw)
    if hasattr(data, "t_s") and (hasattr(data, "signal") or hasattr(data, "x")) \
            and not hasattr(data, "centerline_mm"):
        x = data.signal if hasattr(data, "signal") else data.x
        if hasattr(data, "unit"):
            kw.setdefault("unit", data.unit)
        return diagnose_decay(data.t_s, x, **kw)
    if spec is None:
        from ..errors import InputError
        raise InputError("diagnosing a sag measurement needs its specimen")
    return diagnose_sag(data, spec, **kw)
