"""Decay videos or traces -> calibration record of the damping (the ``fit-damping`` pipeline).

Each decay gives period, damping ratio and backbone; with specimens and a
modulus the modal damping is mapped to material damping (Rayleigh alpha/beta,
Kelvin-Voigt tau, Maxwell G_1/tau_1) through the prestressed modal model and
checked by a transient FE decay. The result is an in-memory record;
:func:`matcal.pipeline.write_calibration` writes it.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from .progress import say

__all__ = ["DampingResult", "calibrate_damping", "load_specimens", "modulus_input",
           "TRACE_SUFFIXES", "AMPLITUDE_EFFECTS"]

log = logging.getLogger(__name__)

TRACE_SUFFIXES = (".csv", ".txt", ".parquet", ".pq")


def _amplitude_effects() -> tuple:
    from ..diagnose.registry import REGISTRY
    return tuple(n for n, e in REGISTRY.items() if e.needs == "amplitude_change")


#: diagnosis effects that carry an amplitude-dependent part of the damping (registry)
AMPLITUDE_EFFECTS = _amplitude_effects()


@dataclass(frozen=True)
class DampingResult:
    """What :func:`calibrate_damping` found (nothing written yet).

    Attributes
    ----------
    record : dict              the calibration record
    analyses : tuple of DecayAnalysis   one per decay
    fit : FitResult or None    the material-damping fit (None: measurement only)
    check : TransientCheck or None      the transient FE check
    times : dict               seconds per step (read, decode+track, analysis, fe_modal, ...)
    """

    record: dict
    analyses: tuple
    fit: object = None
    check: object = None
    times: dict = field(default_factory=dict)


def _say(progress, msg: str) -> None:
    say(progress, msg, log)


def load_specimens(specimens, n_media: int) -> list:
    """Specimens (paths or Specimen objects), checked before any video is decoded."""
    from ..fit.damping import check_specimens
    from ..specimen import Specimen, load_specimen

    specs = [s if isinstance(s, Specimen) else load_specimen(s) for s in specimens]
    if specs:
        check_specimens(specs, n_media)
    return specs


def modulus_input(E=None, modulus=None) -> tuple[float | None, float | None]:
    """(E, stderr of E) in Pa from a number or a calibration record (stderr None when unknown)."""
    if E is not None:
        if not (np.isfinite(E) and E > 0):
            raise InputError(f"--E must be > 0 Pa, got {E}")
        return float(E), None
    if modulus is not None:
        from ..record import load_record, record_parameters
        rec = load_record(modulus) if isinstance(modulus, (str, Path)) else modulus
        E_q = record_parameters(rec).get("E")
        if E_q is None:
            raise InputError(f"{modulus} holds no parameter E")
        return E_q.value, E_q.stderr
    return None, None


def _trace(path, spec, column, time_column, times: dict, track_progress=None) -> tuple:
    """(t_s, x, kind, unit, extra measurement dict) of one MEDIA."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"media not found: {p}")
    t0 = time.perf_counter()
    if p.suffix.lower() in TRACE_SUFFIXES:
        from ..fit.trace import read_trace
        tr = read_trace(p, column=column, time_column=time_column)
        times["read"] = times.get("read", 0.0) + time.perf_counter() - t0
        return tr.t_s, tr.x, tr.kind, tr.unit, {"source": "trace", "column": tr.column}
    if spec is None:
        raise InputError(f"{p.name}: a decay video needs --specimen (strip size and clamp side "
                         "for the tracking)")
    from ..video.track import track_tip
    bar = track_progress(f"tracking {p.name}") if track_progress is not None else None
    df = track_tip(p, spec=spec, progress=bar)
    times["decode+track"] = times.get("decode+track", 0.0) + time.perf_counter() - t0
    ok = np.isfinite(df["x_mm"].to_numpy()) & np.isfinite(df["t_s"].to_numpy())
    if "lost" in df:                   # frames the tracker flagged lost are gaps
        ok &= df["lost"].to_numpy() == 0
    extra = {"source": "video", "frames": int(len(df)), "frames_lost": int((~ok).sum())}
    cam = df.attrs.get("camera") if hasattr(df, "attrs") else None
    if isinstance(cam, dict) and "mm_per_px" in cam:
        extra["scale_mm_per_px"] = float(cam["mm_per_px"])
    return (df["t_s"].to_numpy(float)[ok], df["x_mm"].to_numpy(float)[ok], "displacement",
            "mm", extra)


def calibrate_damping(media, specimens=(), *, band=None, model: str = "rayleigh",
                      E: float | None = None, modulus=None, column: str | None = None,
                      time_column: str | None = None, diagnose: bool = True,
                      verify_cycles: float = 5.0, verify_steps: int = 64,
                      verify_release: str = "mode", command: str | None = None,
                      progress=None, track_progress=None) -> DampingResult:
    """Damping from one or more free decays, as an in-memory calibration record.

    Parameters
    ----------
    media : sequence of str or Path
        Decay videos or trace files (CSV/Parquet, a time and a signal column).
    specimens : sequence of str, Path or Specimen
        None (measurement only), one for all media, or one per media (decay test).
    band : (lo_hz, hi_hz), optional
        Isolate the mode in this band (default: the dominant peak).
    model : {"rayleigh", "kelvin-voigt", "maxwell"}
    E, modulus : float (Pa) or calibration record (path or dict), optional
        The modulus the modal model uses (at most one; none: measurement only).
    column, time_column : str, optional
        Trace file columns.
    diagnose : bool
        Residual diagnosis (air drag, Coulomb friction, second mode).
    verify_cycles, verify_steps, verify_release
        Transient FE check: periods (0 skips it), steps per period, "mode" | "tip".
    command : str, optional
        The command line recorded in the provenance.
    progress : callable, optional
        ``progress(message)`` per step (default: logged).
    track_progress : callable, optional
        ``track_progress(label) -> callable(done, total)`` for the video tracking.

    Raises
    ------
    InputError, MeasurementError, ConvergenceError
        One-line messages; nothing is written.
    """
    from ..fit.trace import analyse_trace

    media = [str(m) for m in media]
    if not media:
        raise InputError("no decay media given")
    if verify_cycles > 0 and verify_steps < 8:
        raise InputError(f"--verify-steps must be >= 8 steps per period, got {verify_steps}")
    specs = load_specimens(specimens, len(media))
    E, E_std = modulus_input(E, modulus)
    if specs and E is None:
        _say(progress, "no --modulus/--E: measurement only (material damping needs the modulus)")
    times: dict = {}
    analyses, extras, modal_cache = [], [], {}
    for i, path in enumerate(media):
        spec = specs[i if len(specs) > 1 else 0] if specs else None
        t, x, kind, unit, extra = _trace(path, spec, column, time_column, times, track_progress)
        t0 = time.perf_counter()
        try:
            an = analyse_trace(t, x, band=band, kind=kind, unit=unit)
        except InputError as exc:
            raise InputError(f"{Path(path).name}: {exc}") from None
        times["analysis"] = times.get("analysis", 0.0) + time.perf_counter() - t0
        _say(progress, f"{Path(path).name}: period {an.period_s:.6g} s, damping ratio "
                       f"{an.damping_ratio:.4g} +- {an.damping_ratio_stderr:.2g}")
        diag = None
        if diagnose:
            f2 = _next_mode_hz(spec, E, an.natural_frequency_hz, modal_cache, times) \
                if spec is not None and E is not None else None
            an, diag = _diagnose(an, Path(path).name, times, mode2_hz=f2, progress=progress,
                                 mm_per_px=extra.get("scale_mm_per_px"))
        analyses.append(an)
        extras.append(dict(extra, diagnosis=diag))
    result, points, check = None, None, None
    if specs and E is not None:
        result, points, check = _material(analyses, specs, E, E_std, model, times, progress,
                                          verify_cycles, verify_steps, verify_release)
    src = (f"calibration record {modulus}" if modulus is not None
           else "--E on the command line")
    inputs = media + ([str(modulus)] if isinstance(modulus, (str, Path)) else [])
    rec = _record(media, analyses, extras, specs, (E, E_std, src), model, result, points, check,
                  inputs, command or "matcal fit-damping " + " ".join(media))
    from ..record.finite import drop_nonfinite
    rec, bad = drop_nonfinite(rec)          # a failed sub-estimate must not cost the run
    if bad:
        _say(progress, f"warning: {len(bad)} non-finite value(s) left out of the record (null): "
                       f"{', '.join(bad[:4])}{' ...' if len(bad) > 4 else ''}")
    return DampingResult(rec, tuple(analyses), result, check, times)


def _material(analyses, specs, E, E_std, model, times, progress, verify_cycles, verify_steps,
              verify_release):
    from ..fit.damping import (damping_model, fit_material_damping, modal_points,
                               propagate_inputs, verify_transient)

    t0 = time.perf_counter()
    _say(progress, f"modal analysis of {len(set(s.geometry.free_length_mm for s in specs))} strip "
                   f"length(s) at E = {E:.4g} Pa ...")
    points = modal_points(analyses, specs, E)
    times["fe_modal"] = times.get("fe_modal", 0.0) + time.perf_counter() - t0
    t0 = time.perf_counter()
    result = fit_material_damping(analyses, specs, E, model, points=points)
    times["optimisation"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    result = propagate_inputs(result, analyses, specs, E, model, E_std=E_std)
    times["fe_modal"] += time.perf_counter() - t0
    check = None
    if verify_cycles > 0:
        t0 = time.perf_counter()
        _say(progress, f"transient FE check over {verify_cycles:g} periods ...")
        damp = damping_model(result, model, E)
        check = verify_transient(damp, analyses[0], specs[0], E, cycles=verify_cycles,
                                 steps_per_period=verify_steps, mode=points[0].mode,
                                 release=verify_release)
        times["fe_transient"] = time.perf_counter() - t0
        _say(progress, f"transient check ({check.release} release): damping ratio "
                       f"{100 * check.zeta_error:+.1f} %, period "
                       f"{100 * check.period_error:+.2f} %, trace rms "
                       f"{100 * check.trace_rms_relative:.1f} % of the amplitude")
    return result, points, check


def _next_mode_hz(spec, E: float, f_hz: float, cache: dict, times: dict) -> float | None:
    """Predicted frequency (Hz) of the prestressed mode above the measured one, or None.

    Given to the diagnosis as the ``second_mode`` frequency, so that it tests
    the strip's own next mode rather than whatever residual peak lies above
    1.5 f (e.g. an odd harmonic of a large swing).
    """
    from ..solid import StripModel, modal_analysis

    t0 = time.perf_counter()
    key = (spec.geometry, spec.material)
    if key not in cache:
        cache[key] = modal_analysis(StripModel.from_specimen(spec), E, n_modes=3).frequencies_hz
    times["fe_modal"] = times.get("fe_modal", 0.0) + time.perf_counter() - t0
    f = np.asarray(cache[key])
    k = int(np.argmin(np.abs(np.log(f / f_hz))))
    return float(f[k + 1]) if k + 1 < f.size else None


def _diagnose(an, name: str, times: dict, mode2_hz: float | None = None, progress=None,
              mm_per_px: float | None = None):
    """Run the decay diagnosis on the analysed (band-limited) signal.

    Returns the analysis to use downstream and the Diagnosis. When the
    diagnosis adds an effect, the returned analysis carries the refit with it
    (:func:`matcal.diagnose.best.decay_analysis`): with air drag or Coulomb
    friction its damping ratio is the amplitude-independent (linear) part, as
    the record contract asks -- whatever the effect's confidence, which is
    reported, not used to keep the plain fit.
    """
    from ..diagnose import diagnose_decay
    from ..diagnose.best import decay_analysis
    from ..video.accuracy import RESOLUTION_PX

    t0 = time.perf_counter()
    # a video's tip is found from sub-pixel edges: their systematic error (RESOLUTION_PX)
    # is the scale below which an effect the tracker's error shapes can mimic is not told
    # from the tracker (matcal.video.accuracy, matcal.diagnose.trackerror)
    sys_err = RESOLUTION_PX * mm_per_px if mm_per_px and an.unit == "mm" else 0.0
    diag = diagnose_decay(an.t_s, an.signal, f0_hz=an.frequency_hz, zeta0=an.damping_ratio,
                          mode2_hz=mode2_hz, unit=an.unit, systematic=sys_err)
    if an.unit == "mm":
        diag = _with_limits(diag, an, mode2_hz, sys_err)
    times["diagnosis"] = times.get("diagnosis", 0.0) + time.perf_counter() - t0
    found = [e.name for e in diag.effects]
    _say(progress, f"{name}: diagnosis: {diag.summary()}")
    best = decay_analysis(an, diag)
    if best is not an:
        log.info("%s: %s found; damping ratio %.4g (plain fit %.4g), period %.6g s (%.6g s)",
                 name, ", ".join(found), best.damping_ratio, an.damping_ratio, best.period_s,
                 an.period_s)
    return best, diag


def _with_limits(diag, an, mode2_hz, systematic):
    """``diag`` carrying the trace's detection limits
    (:func:`matcal.diagnose.limits.record_decay_limits`); unchanged when they fail."""
    import dataclasses

    from ..diagnose.limits import record_decay_limits
    from ..errors import MatcalError
    try:
        lim = record_decay_limits(an.t_s, an.signal, diag, mode2_hz=mode2_hz,
                                  systematic_mm=systematic)
    except (MatcalError, np.linalg.LinAlgError, ValueError, KeyError) as exc:
        log.warning("detection limits not computed: %s", exc)
        return diag
    return dataclasses.replace(diag, limits=lim)


def _diagnosis_block(extras) -> dict | None:
    """The record's diagnosis: the first decay's, plus one block per decay."""
    diags = [e.get("diagnosis") for e in extras]
    if not any(d is not None for d in diags):
        return None
    first = next(d for d in diags if d is not None).to_record()
    if len(diags) > 1:
        first["per_decay"] = [d.to_record() if d is not None else None for d in diags]
        first["effects"] = [dict(e, decay=i) for i, d in enumerate(diags) if d is not None
                            for e in d.to_record()["effects"]]
        first["unexplained_structure"] = any(d.unexplained_structure for d in diags
                                             if d is not None)
    return first


def _measurement(an, extra) -> dict:
    m = an.to_record()
    m.update({k: v for k, v in extra.items() if k not in ("scale_mm_per_px", "diagnosis")})
    m["scale_mm_per_px"] = extra.get("scale_mm_per_px")
    return m


def _record(media, analyses, extras, specs, modulus, model, result, points, check, inputs,
            command) -> dict:
    from ..record import build_record

    E, E_std, src = modulus
    an = analyses[0]
    meas = _measurement(an, extras[0])
    if len(analyses) > 1:
        meas["decays"] = [dict(_measurement(a, e), media=str(m))
                          for a, e, m in zip(analyses, extras, media)]
    if points is not None:
        meas["modal"] = [{"label": p.label, "free_length_mm": p.free_length_mm,
                          "omega_rad_s": p.omega_rad_s, "model_omega_rad_s": p.model_omega_rad_s,
                          "material_share": p.material_share, "damping_ratio": p.zeta,
                          "damping_ratio_stderr": p.zeta_stderr, "mode": p.mode}
                         for p in points]
    if result is not None:
        params = _parameters(result)
        params["E"] = _modulus_parameter(E, E_std, src)
        fit = {"residual_rms_mm": None, "n_points": int(result.n_points), "dof": int(result.dof),
               "residual_rms": float(result.rms), "residual_unit": "stderr of zeta",
               "warnings": list(result.warnings), "E_Pa": E,
               "trace_residual_rms": an.residual_rms, "trace_unit": an.unit}
        if check is not None:
            fit["transient_check"] = check.to_record()
    else:
        params = {}
        notes = [] if not specs else ["no modulus given (--modulus/--E): material damping "
                                      "not fitted, measurement only"]
        fit = {"residual_rms_mm": an.residual_rms if an.unit == "mm" else None,
               "n_points": int(an.fit.n_points), "residual_rms": an.residual_rms,
               "residual_unit": an.unit, "warnings": notes + list(an.fit.warnings)}
    model_block = {"kinematics": "large-deformation",
                   "material": "neo-hookean" if specs else None,
                   "damping": model if result is not None else None,
                   "effects": sorted({e.name for x in extras if x.get("diagnosis") is not None
                                      for e in x["diagnosis"].effects})}
    spec_arg = None if not specs else (specs if len(specs) > 1 else specs[0])
    series = {"t_s": an.t_s, "trace": an.signal, "trace_fit": an.fitted, "trace_unit": an.unit,
              **_before_fit(extras[0].get("diagnosis"), an),
              "envelope": {"x0": an.x0, "zeta": an.damping_ratio, "omega_rad_s": an.omega_rad_s,
                           "t0_s": float(an.t_s[0]), "offset": an.offset},
              "cycle_amplitude": an.log_decrement_amplitude, "log_decrement": an.log_decrement}
    if len(analyses) > 1:
        series["decays"] = _decay_series(analyses, specs, media)
    return build_record(spec_arg, "decay", model=model_block, parameters=params, fit=fit,
                        measurement=meas, diagnosis=_diagnosis_block(extras), inputs=inputs,
                        command=command, series=series)


def _decay_series(analyses, specs, media) -> list:
    """Report series of each decay of a joint fit (downsampled), labelled by its free length."""
    from ..record import decay_series, downsample_series

    out = []
    for i, (an, m) in enumerate(zip(analyses, media)):
        sp = specs[i] if specs and len(specs) == len(analyses) else None
        label = (f"{sp.geometry.free_length_mm:g} mm free ({Path(str(m)).name})" if sp is not None
                 else Path(str(m)).name)
        out.append(dict(downsample_series(decay_series(an)), label=label))
    return out


def _before_fit(diag, an) -> dict:
    """``{"before_trace_fit": ...}``: the plain fit's curve when the diagnosis changed it."""
    if diag is None or diag.after is diag.before:
        return {}
    r = np.asarray(diag.before.result.residual, float)
    return {"before_trace_fit": np.asarray(an.signal, float) + r} if r.shape == an.signal.shape \
        else {}


def _modulus_parameter(E: float, E_std: float | None, src: str) -> dict:
    """E as an input of the damping fit (held fixed here), so the record is self-contained."""
    from ..fit.result import ci95_interval

    ci = None if E_std is None else list(ci95_interval(E, E_std))
    return {"value": float(E), "unit": "Pa", "stderr": E_std, "ci95": ci, "fixed": True,
            "note": f"input, not fitted here: from {src}"}


def _parameters(result) -> dict:
    from ..record import parameters_from_fit

    params = parameters_from_fit(result)
    for name, p in params.items():
        if p.get("fixed"):
            p["identified"] = False
            p["note"] = "not measured: held fixed because the decays do not determine it"
    return params
