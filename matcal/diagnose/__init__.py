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

from .effects import (DECAY_CANDIDATES, SAG_CANDIDATES, VOCABULARY, DecayDiagnosis,
                      PrestressCheck, SagDiagnosis, Trial, prestress_check)
from .loop import DBIC_THRESHOLD, Diagnosis, EffectFound, run_loop
from .stats import Structure, assess_structure, noise_floor

__all__ = ["diagnose", "diagnose_sag", "diagnose_decay", "Diagnosis", "EffectFound", "Trial",
           "SagDiagnosis", "DecayDiagnosis", "prestress_check", "PrestressCheck", "run_loop",
           "assess_structure", "noise_floor", "Structure", "VOCABULARY", "SAG_CANDIDATES",
           "DECAY_CANDIDATES", "DBIC_THRESHOLD"]


def diagnose_sag(measurements, spec, *, model=None, nuisances=("offset",), declared=(),
                 candidates=None, problem=None, **loop_kw) -> Diagnosis:
    """Diagnose sag centerline(s) (StripMeasurement-like, one or a list of frames).

    ``problem`` may be an existing :class:`matcal.fit.modulus.SagProblem` (its
    solve cache is reused). ``declared``: effects already in the model.
    """
    from ..fit.modulus import SagProblem
    prob = problem or SagProblem(measurements, spec, model=model, nuisances=nuisances)
    return run_loop(SagDiagnosis(prob), candidates, declared=tuple(declared), **loop_kw)


def diagnose_decay(t_s, x, *, f0_hz=None, zeta0=None, mode2_hz=None, declared=(),
                   candidates=None, **loop_kw) -> Diagnosis:
    """Diagnose one decay trace ``x(t)`` (mm for video; any unit for a sensor)."""
    prob = DecayDiagnosis(t_s, x, f0_hz=f0_hz, zeta0=zeta0, mode2_hz=mode2_hz)
    return run_loop(prob, candidates, declared=tuple(declared), **loop_kw)


def diagnose(data, spec=None, **kw) -> Diagnosis:
    """Dispatch: a ``(t_s, x)`` pair, a Trace/DecayAnalysis (``t_s`` and ``x``/``signal``)
    -> :func:`diagnose_decay`; centerline measurement(s) with a sag ``spec`` ->
    :func:`diagnose_sag`."""
    if isinstance(data, tuple) and len(data) == 2 and not hasattr(data[0], "centerline_mm"):
        return diagnose_decay(data[0], data[1], **kw)
    if hasattr(data, "t_s") and (hasattr(data, "signal") or hasattr(data, "x")) \
            and not hasattr(data, "centerline_mm"):
        x = data.signal if hasattr(data, "signal") else data.x
        return diagnose_decay(data.t_s, x, **kw)
    if spec is None:
        from ..errors import InputError
        raise InputError("diagnosing a sag measurement needs its specimen")
    return diagnose_sag(data, spec, **kw)
