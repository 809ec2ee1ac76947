"""The figures of a calibration report: which PNGs a record has data for.

:func:`render_figures` reads a record's ``series`` (and ``measurement``,
``camera``, ``diagnosis``) and draws, with :mod:`matcal.report.plots`, the
figures of :data:`FIGURE_NAMES` it has data for: overlay on the reference
frame, centerline and residual (sag), decay, log decrement, backbone and
modal damping (decay), uncertainty budget and before/after diagnosis.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from . import plots
from .text import material_or_all, rms_text, unit_label

__all__ = ["render_figures", "FIGURE_NAMES"]

#: every PNG the report may write, in page order.
FIGURE_NAMES = ("overlay.png", "centerline.png", "residual.png", "decay.png",
                "log_decrement.png", "backbone.png", "modal_damping.png", "budget.png",
                "diagnosis.png")


def render_figures(record: Mapping, out_dir, frame=None) -> list:
    """Write every figure the record has data for.

    Returns
    -------
    list of (title, path, caption)
    """
    s = record.get("series") or {}
    out = Path(out_dir)
    figs = []
    if record["test"] == "sag":
        figs += _sag_figures(record, s, out, frame)
    else:
        figs += _decay_figures(record, s, out)
    budgeted = material_or_all(record["parameters"])
    if budgeted:
        figs.append(("Uncertainty budget", plots.plot_budget(budgeted, out / "budget.png"),
                     "Share of each parameter's variance carried by each input."))
    diag = _diagnosis_figure(record, s, out, frame)
    if diag:
        figs.append(diag)
    return figs


def _arr(s, key):
    return None if s.get(key) is None else np.asarray(s[key], float)


def _noise(record, s):
    """Noise floor (1 sigma, mm): series, fit, or the diagnosis' estimate."""
    v = s.get("noise_mm", record["fit"].get("noise_mm"))
    if v is None and record.get("diagnosis"):
        v = record["diagnosis"].get("noise_floor_mm")
    return None if v is None else float(v)


def _trace_unit(record, s) -> str:
    """The trace's unit as labelled: ``series.trace_unit``, else ``measurement.signal_unit``,
    else mm (a video's tip)."""
    u = s.get("trace_unit", record["measurement"].get("signal_unit", "mm"))
    return unit_label(u)


def _px_curves(record, s, prefix=""):
    """``{"measured": px, "model": px}`` from the *_px series or via the camera."""
    cam = record.get("camera")
    out = {}
    for role in ("measured", "model"):
        key = f"{prefix if role == 'model' else ''}{role}_centerline"
        if s.get(key + "_px") is not None:
            out[role] = _arr(s, key + "_px")
        elif cam and s.get(key + "_mm") is not None:
            out[role] = plots.mm_to_px(_arr(s, key + "_mm"), cam)
    return out


def _sag_figures(record, s, out, frame):
    figs = []
    curves = _px_curves(record, s)
    if frame is not None and curves:
        figs.append(("Fitted shape over the video frame",
                     plots.plot_overlay(frame, curves, out / "overlay.png"),
                     "Measured centerline (dots) and the fitted model (line) on the reference frame."))
    m, mod = _arr(s, "measured_centerline_mm"), _arr(s, "model_centerline_mm")
    if m is not None and mod is not None:
        figs.append(("Measured vs model centerline",
                     plots.plot_centerlines(m, mod, out / "centerline.png"),
                     "Lab frame: origin at the clamp edge, y up."))
    sm, r = _arr(s, "s_mm"), _arr(s, "residual_mm")
    if sm is not None and r is not None:
        figs.append(("Residual vs arc length",
                     plots.plot_residual(sm, r, out / "residual.png", noise_mm=_noise(record, s),
                                         rms=record["fit"].get("residual_rms_mm")),
                     "Signed normal distance of the measured points from the model curve; "
                     "the band is ±2σ of the noise floor."))
    return figs


def _decay_figures(record, s, out):
    figs = []
    unit = _trace_unit(record, s)
    t, x = _arr(s, "t_s"), _arr(s, "trace")
    several = [d for d in s.get("decays") or [] if isinstance(d, Mapping) and d.get("trace")]
    if len(several) > 1:
        figs.append(("Free decays", plots.plot_decays(several, out / "decay.png", unit=unit),
                     "Each decay: measured trace, fitted damped sinusoid and its exponential "
                     "envelope."))
    elif t is not None and x is not None:
        figs.append(("Free decay", plots.plot_decay(t, x, out / "decay.png", fit=_arr(s, "trace_fit"),
                                                   envelope=s.get("envelope"), unit=unit),
                     "Measured trace, fitted damped sinusoid and its exponential envelope."))
    bb = record["measurement"].get("backbone")
    amp, dec = _arr(s, "cycle_amplitude"), _arr(s, "log_decrement")
    ld = record["measurement"].get("log_decrement")
    if (amp is None or dec is None) and isinstance(ld, Mapping) and ld.get("delta"):
        amp, dec = np.asarray(ld["amplitude"], float), np.asarray(ld["delta"], float)
    if (amp is None or dec is None) and bb:
        z = np.asarray(bb["damping_ratio"], float)
        amp, dec = np.asarray(bb["amplitude"], float), 2 * np.pi * z / np.sqrt(1 - z * z)
    if amp is not None and dec is not None and len(amp):
        figs.append(("Log decrement vs amplitude",
                     plots.plot_log_decrement(amp, dec, out / "log_decrement.png", unit=unit),
                     "Flat: linear (viscous) damping. A trend with amplitude: nonlinear damping."))
    if bb and len(bb["amplitude"]):
        figs.append(("Backbone", plots.plot_backbone(bb["amplitude"], bb["frequency_hz"],
                                                     bb["damping_ratio"], out / "backbone.png",
                                                     unit=unit),
                     "Frequency and damping ratio cycle by cycle, against amplitude."))
    mp = s.get("modal_points")
    if isinstance(mp, Mapping) and mp.get("zeta"):
        figs.append(("Modal damping", plots.plot_modal_damping(mp, out / "modal_damping.png"),
                     "Each decay's damping ratio at its frequency, and what the fitted damping "
                     "model predicts there through the prestressed modal model."))
    return figs


def _diagnosis_figure(record, s, out, frame):
    diag = record.get("diagnosis")
    if not diag or not diag["effects"]:
        return None                      # nothing added: before and after are the same fit
    labels = (f"before: no effects (RMS {rms_text(diag['before'])})",
              f"after: {', '.join(e['name'] for e in diag['effects']) or 'no effect added'}"
              f" (RMS {rms_text(diag['after'])})")
    if record["test"] == "sag":
        needed = ("measured_centerline_mm", "model_centerline_mm", "before_model_centerline_mm",
                  "s_mm", "residual_mm", "before_residual_mm")
        if any(s.get(k) is None for k in needed):
            return None
        cur, bef = _px_curves(record, s), _px_curves(record, s, "before_")
        use_px = frame is not None and {"measured", "model"} <= set(cur) and "model" in bef
        if use_px:
            x, cb, ca = cur["measured"], bef["model"], cur["model"]
        else:
            x, cb, ca = (_arr(s, k) for k in ("measured_centerline_mm", "before_model_centerline_mm",
                                               "model_centerline_mm"))
        p = plots.plot_diagnosis(
            out / "diagnosis.png",
            {"curve": cb, "residual": _arr(s, "before_residual_mm"), "label": labels[0]},
            {"curve": ca, "residual": _arr(s, "residual_mm"), "label": labels[1]},
            x=x, residual_x=_arr(s, "s_mm"), noise=_noise(record, s),
            frame_bgr=frame if use_px else None)
    else:
        if any(s.get(k) is None for k in ("t_s", "trace", "trace_fit", "before_trace_fit")):
            return None
        t, x = _arr(s, "t_s"), _arr(s, "trace")
        fb, fa = _arr(s, "before_trace_fit"), _arr(s, "trace_fit")
        p = plots.plot_diagnosis(out / "diagnosis.png", {"curve": fb, "residual": x - fb,
                                                         "label": labels[0]},
                                 {"curve": fa, "residual": x - fa, "label": labels[1]},
                                 x=x, residual_x=t, xlabel="time (s)",
                                 unit=_trace_unit(record, s), kind="trace")
    return ("Diagnosis: before and after", p,
            "Left: the model without the effects; right: with them. Top: shape; bottom: residuals.")
