"""The HTML calibration report: plain-word summary, tables, figures, provenance.

:func:`write_report` turns a calibration record (``matcal.record``) into
``report.html`` — self-contained (figures embedded as base64 PNG, inline CSS)
with the same PNGs written beside it. All text from the record is escaped.
:func:`summary_lines` and :func:`diagnosis_sentence` give the plain-word
summary on their own (the CLI can print them).
"""
from __future__ import annotations

import base64
import logging
import math
from html import escape
from pathlib import Path
from typing import Mapping

import numpy as np

from ..atomic import atomic_write_text, check_writable
from ..errors import InputError
from ..record import PARAMETER_UNITS, validate_record
from . import plots

__all__ = ["write_report", "render_figures", "render_html", "summary_lines", "citation",
           "diagnosis_sentence", "format_value", "determination", "REPORT_NAME", "FIGURE_NAMES"]

log = logging.getLogger(__name__)

REPORT_NAME = "report.html"
#: every PNG the report may write, in page order.
FIGURE_NAMES = ("overlay.png", "centerline.png", "residual.png", "decay.png",
                "log_decrement.png", "backbone.png", "modal_damping.png", "budget.png",
                "diagnosis.png")

_PARAM_TEXT = {"E": "Young's modulus E", "alpha": "Rayleigh mass-proportional damping α",
               "beta": "Rayleigh stiffness-proportional damping β",
               "tau": "Kelvin–Voigt retardation time τ",
               "offset_x_mm": "shift of the model curve along x (nuisance)",
               "offset_y_mm": "shift of the model curve along y (nuisance)",
               "rotation_rad": "camera roll (nuisance)", "parallax": "length scale (parallax)",
               "clamp_rotation_rad": "root angle at a compliant clamp",
               "gravity_tilt_rad": "tilt of gravity from the grid vertical",
               "initial_curvature_per_mm": "stress-free initial curvature",
               "creep_rate_per_s": "creep rate of the modulus"}
_EFFECT_TEXT = {
    "parallax": "strip lengths scaled by {v}",
    "clamp_rotation": "compliant clamp, root rotation parameter {v}",
    "gravity_tilt": "grid tilted from true gravity by {v}",
    "initial_curvature": "strip initially curved, curvature {v}",
    "creep": "sag creeping with time, rate {v}",
    "air_drag": "quadratic air drag, coefficient {v}",
    "coulomb_friction": "dry friction at the support, level {v}",
    "second_mode": "second mode excited at release, content {v}",
    "gravity_prestress": "gravity prestress (self-weight tension stiffens the strip), {v}",
}
_SI_PREFIX = {"Pa": [(1e9, "GPa"), (1e6, "MPa"), (1e3, "kPa"), (1.0, "Pa")]}


def _is_material(name: str) -> bool:
    """E and damping parameters (as opposed to nuisance and effect parameters)."""
    return name in PARAMETER_UNITS or name.startswith(("G_", "tau_"))


def _material_or_all(params: Mapping) -> dict:
    """The material parameters that carry a budget, or every parameter with one."""
    with_budget = {n: p for n, p in params.items() if p.get("budget")}
    mat = {n: p for n, p in with_budget.items() if _is_material(n)}
    return mat or with_budget


# ================================================================== entry point
def write_report(record: Mapping, out_dir, frame_image=None, record_dir=None,
                 force: bool = False) -> Path:
    """Render ``out_dir/report.html`` and its PNGs from a calibration record.

    Parameters
    ----------
    record : dict
        A calibration record (validated here).
    out_dir : path
        Where ``report.html`` and the PNGs go (typically an ``OutputDir`` staging path).
    frame_image : (h, w, 3) uint8 BGR ndarray or path, optional
        The reference video frame for the overlay. An array is also saved as
        ``out_dir/frame.png`` (or the record's ``frame_image`` name). Without
        it, the record's ``frame_image`` is looked up relative to ``record_dir``.
    record_dir : path, optional
        Directory of the record file (to resolve ``frame_image``).
    force : bool
        Overwrite existing report files.

    Returns
    -------
    Path of ``report.html``.
    """
    validate_record(record)
    out = Path(out_dir)
    for name in (REPORT_NAME, *FIGURE_NAMES):
        check_writable(out / name, force)
    out.mkdir(parents=True, exist_ok=True)
    notes = []
    frame = _frame(record, out, frame_image, record_dir, notes, force)
    figures = render_figures(record, out, frame)
    html = render_html(record, figures, notes)
    return atomic_write_text(out / REPORT_NAME, html, force=force)


def _frame(record, out, frame_image, record_dir, notes, force):
    """The reference frame as a BGR array, or None (with a note saying why)."""
    import cv2

    if frame_image is not None and not isinstance(frame_image, (str, Path)):
        img = np.asarray(frame_image)
        if img.dtype != np.uint8 or img.ndim not in (2, 3):
            raise InputError("report: frame_image must be a uint8 (h, w) or (h, w, 3) image")
        name = Path(record.get("frame_image") or "frame.png").name
        ok, buf = cv2.imencode(".png", img)
        check_writable(out / name, force)
        (out / name).write_bytes(buf.tobytes())
        return img
    path = frame_image
    if path is None and record.get("frame_image"):
        path = Path(record_dir or ".") / record["frame_image"]
    if path is None:
        return None
    img = cv2.imread(str(path), cv2.IMREAD_COLOR) if Path(path).is_file() else None
    if img is None:
        notes.append(f"reference frame {path} not found or unreadable: overlay not drawn")
        log.warning(notes[-1])
    return img


# ================================================================== figures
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
    budgeted = _material_or_all(record["parameters"])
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
    unit = s.get("trace_unit", "mm")
    t, x = _arr(s, "t_s"), _arr(s, "trace")
    if t is not None and x is not None:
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
    labels = (f"before: no effects (RMS {_rms_text(diag['before'])})",
              f"after: {', '.join(e['name'] for e in diag['effects']) or 'no effect added'}"
              f" (RMS {_rms_text(diag['after'])})")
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
                                 unit=s.get("trace_unit", "mm"), kind="trace")
    return ("Diagnosis: before and after", p,
            "Left: the model without the effects; right: with them. Top: shape; bottom: residuals.")


# ================================================================== words
def format_value(value, stderr=None, unit: str = "", like=None) -> str:
    """``1.000 ± 0.012 MPa``: stderr to 2 significant digits, the value to match.

    The SI prefix (Pa only) follows the magnitude of ``like`` (default ``value``).
    """
    if value is None:
        return "—"
    scale, u = _prefix("" if unit == "1" else unit, value if like is None else like)
    v = value / scale
    if stderr is None or not math.isfinite(stderr) or stderr <= 0:
        return f"{v:#.4g} {u}".strip()
    dec = _decimals(stderr / scale)
    return f"{v:.{dec}f} ± {stderr / scale:.{dec}f} {u}".strip()


def _prefix(unit, like):
    for f, name in _SI_PREFIX.get(unit, []):
        if abs(like) >= 0.5 * f:
            return f, name
    return 1.0, unit


def _decimals(se) -> int:
    """Decimals that show ``se`` to two significant digits."""
    return max(0, 1 - int(math.floor(math.log10(se))))


def _interval(ci, unit, value=None, stderr=None) -> str:
    """``0.976 – 1.024 MPa`` in the value's prefix and decimals."""
    if not ci:
        return "—"
    scale, u = _prefix(unit, value if value is not None else ci[1])
    if stderr:
        dec = _decimals(stderr / scale)
        return f"{ci[0] / scale:.{dec}f} – {ci[1] / scale:.{dec}f} {u}".strip()
    return f"{ci[0] / scale:#.4g} – {ci[1] / scale:#.4g} {u}".strip()


def _si(v) -> str:
    """A plain SI number: 4 significant digits, exponent form when large or small."""
    return f"{v:.4e}" if v != 0 and not 1e-3 <= abs(v) < 1e4 else f"{v:#.5g}"


def _rms_of(block: Mapping):
    """(value, unit) of a before/after block: ``residual_rms_mm`` or another ``residual_rms_<unit>``."""
    if block.get("residual_rms_mm") is not None:
        return block["residual_rms_mm"], "mm"
    for k, v in block.items():
        if k.startswith("residual_rms") and isinstance(v, (int, float)) and not isinstance(v, bool):
            return v, k[len("residual_rms_"):] if k.startswith("residual_rms_") else ""
    return None, ""


def _rms_text(block: Mapping) -> str:
    v, u = _rms_of(block)
    return "—" if v is None else f"{v:.3g} {u}".strip()


def _rms_pair(diag: Mapping) -> tuple:
    """Before/after RMS texts; the unit is written once, after the second."""
    (b, ub), (a, ua) = _rms_of(diag["before"]), _rms_of(diag["after"])
    if b is None or a is None:
        return "—", "—"
    return (f"{b:.3g}" if ub == ua else f"{b:.3g} {ub}".strip()), f"{a:.3g} {ua}".strip()


def _num(x, digits=3) -> str:
    return "—" if x is None else f"{x:.{digits}g}"


def determination(p: Mapping, name: str | None = None) -> str:
    """How well a record parameter is determined, in words.

    A nuisance or effect parameter (``name`` not E or a damping parameter)
    whose value is within 2σ of zero is called "consistent with zero".
    """
    if p.get("fixed"):
        return "fixed (not fitted)"
    if name is not None and not _is_material(name) and p.get("stderr") is not None \
            and abs(p["value"]) <= 2 * p["stderr"]:
        return "consistent with zero (|value| < 2σ)"
    if p.get("identified") is False or p.get("stderr") is None:
        return "not determined by these data"
    rel = p["stderr"] / abs(p["value"]) if p["value"] else math.inf
    for limit, word in ((0.02, "well determined"), (0.10, "determined"),
                        (0.30, "poorly determined")):
        if rel <= limit:
            return f"{word} (±{100 * rel:.2g} %)"
    return f"barely determined (±{100 * rel:.2g} %) — treat with caution"


def _main_contributor(p: Mapping) -> str | None:
    shares = plots._shares(p.get("budget"))
    if not shares:
        return None
    k = max(shares, key=shares.get)
    return f"the largest share of its uncertainty comes from {k} ({100 * shares[k]:.0f} % of the variance)"


def _evidence(delta_bic: float) -> str:
    d = -delta_bic
    for limit, word in ((10, "very strong"), (6, "strong"), (2, "positive")):
        if d > limit:
            return f"{word} evidence"
    return "weak evidence"


def diagnosis_sentence(diag: Mapping | None) -> str:
    """The diagnosis in plain words (one or two sentences)."""
    if diag is None:
        return "No diagnosis was run."
    parts = []
    for e in diag["effects"]:
        v = f"{e['value']:.4g}" if e.get("stderr") is None else \
            format_value(e["value"], e["stderr"], "").strip()
        unit = "" if e["unit"] in ("1", "") else f" {e['unit']}"
        low = " — low confidence: structure remains" if e.get("confidence") == "low" else ""
        parts.append(f"found {e['name']}: " + _EFFECT_TEXT.get(e["name"], "{v}").format(v=v + unit)
                     + f" ({_evidence(e['delta_bic'])}, ΔBIC {e['delta_bic']:.1f}{low})")
    rb, ra = _rms_pair(diag)
    change = f"residual RMS {rb} → {ra}" if rb != "—" else ""
    if parts:
        text = "; ".join(parts) + (f"; {change}" if change else "") + "."
    elif not diag["unexplained_structure"]:
        text = "No effect found; residual at the noise floor."
    else:
        text = ""
    if diag["unexplained_structure"]:
        text += (" " if text else "") + ("Unexplained structure remains — the model does not "
                                         "explain the data; treat the parameters with caution.")
    return text[0].upper() + text[1:]


def _what_was_measured(rec) -> str:
    sp, n_in = rec["specimen"], len(rec["provenance"]["inputs"])
    test = {"sag": "A sag test (horizontal cantilever under its own weight)",
            "decay": "A free-vibration decay test"}[rec["test"]]
    src = f" from {n_in} input file{'s' if n_in != 1 else ''}" if n_in else ""
    if sp is None:
        return f"{test}{src}; no specimen was given, so this record holds the measurement only."
    g, m = sp["geometry"], rec["model"]
    model = ", ".join(v for v in (m["kinematics"], m["material"],
                                  m["plane"] and f"plane {m['plane']}") if v)
    return (f"{test} of '{sp['name']}' ({sp['material']['name']}, {g['length_mm']:g} × "
            f"{g['width_mm']:g} × {g['thickness_mm']:g} mm, {g['length_mm'] - g['clamp_mm']:g} mm "
            f"free of the clamp){src}, fitted with a {model or 'the'} model"
            f" ({rec['fit']['n_points']} points).")


def summary_lines(rec: Mapping) -> list:
    """The plain-word summary: what was measured, values, quality, warnings."""
    lines = [_what_was_measured(rec)]
    others = [n for n in rec["parameters"] if not _is_material(n)]
    for name, p in rec["parameters"].items():
        if not _is_material(name):
            continue
        if p.get("fixed"):
            lines.append(f"{_PARAM_TEXT.get(name, name)} was held at "
                         f"{format_value(p['value'], None, p['unit'])} (not fitted).")
            continue
        ci = p.get("ci95")
        ci_txt = (f"; 95 % interval {_interval(ci, p['unit'], p['value'], p['stderr'])}"
                  if ci else "")
        main = _main_contributor(p)
        lines.append(f"{_PARAM_TEXT.get(name, name)} = {format_value(p['value'], p['stderr'], p['unit'])}"
                     f" (1σ{ci_txt}): {determination(p, name)}" + (f"; {main}." if main else "."))
    if others:
        lines.append(f"Also fitted: {', '.join(others)} (nuisance and effect parameters, see the "
                     "table).")
    lines += _measurement_lines(rec)
    return lines


def _measurement_lines(rec):
    m, f, out = rec["measurement"], rec["fit"], []
    if m.get("period_s"):
        z, sz, st = m.get("damping_ratio"), m.get("damping_ratio_stderr"), m.get("period_stderr_s")
        T = (format_value(m["period_s"], st, "s") if st else f"{m['period_s']:.5g} s")
        zt = format_value(z, sz, "") if (z is not None and sz) else (f"{z:.4g}" if z is not None else None)
        out.append(f"Period T = {T} (frequency {1 / m['period_s']:.5g} Hz)"
                   + (f", damping ratio ζ = {zt}." if zt is not None else "."))
    bb = m.get("backbone")
    if bb and len(bb["amplitude"]) >= 2:
        a, z = np.asarray(bb["amplitude"], float), np.asarray(bb["damping_ratio"], float)
        out.append(f"Cycle by cycle, over amplitudes {np.nanmin(a):.3g}–{np.nanmax(a):.3g}, the damping "
                   f"ratio ranges {np.nanmin(z):.4g}–{np.nanmax(z):.4g} (see the backbone).")
    dep = m.get("amplitude_dependence")
    if m.get("amplitude_dependent") is True and isinstance(dep, Mapping):
        out.append(f"The damping is amplitude-dependent: ζ changes by "
                   f"{100 * dep.get('relative_change', float('nan')):+.0f} % over the amplitude range "
                   f"(p = {dep.get('p_value', float('nan')):.2g}); a single ζ does not describe "
                   "this decay — see the backbone.")
    elif m.get("amplitude_dependent") is False:
        out.append("No significant amplitude dependence of the damping was found.")
    if f.get("residual_rms_mm") is not None:
        noise = f.get("noise_mm")
        out.append(f"The model follows the measurement to {f['residual_rms_mm']:.3g} mm RMS"
                   + (f" (noise floor {noise:.3g} mm)." if noise is not None else "."))
    elif f.get("residual_rms") is not None:
        out.append(f"Fit residual {f['residual_rms']:.3g} {f.get('residual_unit', '')} RMS.")
    return out


def _warnings(rec, notes) -> list:
    w = [str(x) for x in rec["fit"].get("warnings", [])]
    for name, p in rec["parameters"].items():
        if p.get("identified") is False and _is_material(name):
            w.append(f"{name} is not determined by these data (reported for completeness only).")
    d = rec.get("diagnosis")
    if d and d["unexplained_structure"]:
        w.append("Unexplained structure remains in the residual.")
    return w + list(notes)


# ================================================================== HTML
_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:980px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.5em;margin-bottom:.2em}h2{font-size:1.15em;border-bottom:1px solid #ddd;
padding-bottom:.2em;margin-top:1.6em}.sub{color:#666;margin-top:0}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em}
th,td{border-bottom:1px solid #e3e3e3;padding:.3em .7em;text-align:left;vertical-align:top}
th{background:#f6f6f6}td.num{font-variant-numeric:tabular-nums;white-space:nowrap}
.summary p{margin:.35em 0}.warn{background:#fff4e0;border-left:4px solid #e69500;padding:.5em 1em}
.ok{background:#eef8ee;border-left:4px solid #3a3;padding:.5em 1em}
.bad{background:#fdeaea;border-left:4px solid #c33;padding:.5em 1em}
figure{margin:1.2em 0}figure img{max-width:100%;border:1px solid #eee}
figcaption{color:#555;font-size:.9em}code{font-size:.88em;word-break:break-all}
"""


def render_html(rec: Mapping, figures: list, notes=()) -> str:
    """The report page (a string) for a record and its rendered figures."""
    e = escape
    sp = rec["specimen"]
    title = f"matcal calibration — {sp['name'] if sp else 'measurement only'} ({rec['test']})"
    body = [f"<h1>{e(title)}</h1>",
            f"<p class='sub'>{e(rec['provenance']['created'])} · matcal "
            f"{e(rec['provenance']['matcal_version'])} · schema {e(rec['schema'])}</p>",
            "<h2>Summary</h2><div class='summary'>",
            *(f"<p>{e(line)}</p>" for line in summary_lines(rec)), "</div>"]
    warns = _warnings(rec, notes)
    if warns:
        body.append("<div class='warn'><b>Warnings</b><ul>"
                    + "".join(f"<li>{e(w)}</li>" for w in warns) + "</ul></div>")
    body += _parameter_section(rec) + _diagnosis_section(rec) + _figure_section(figures)
    body += _provenance_section(rec)
    return ("<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            f"<title>{e(title)}</title><style>{_CSS}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")


def _parameter_section(rec) -> list:
    e, ps = escape, rec["parameters"]
    if not ps:
        return ["<h2>Parameters</h2><p>No material parameters (measurement only).</p>"]
    rows = []
    for name, p in ps.items():
        ci = p.get("ci95")
        rows.append("<tr>" + "".join([
            f"<td><b>{e(name)}</b></td>", f"<td>{e(_PARAM_TEXT.get(name, ''))}</td>",
            f"<td class='num'>{e(format_value(p['value'], p.get('stderr'), p['unit']))}</td>",
            f"<td class='num'>{_si(p['value'])} {e(p['unit'] if p['unit'] != '1' else '')}</td>",
            f"<td class='num'>{e(_interval(ci, p['unit'], p['value'], p.get('stderr')))}</td>",
            f"<td>{e(determination(p, name))}</td>"]) + "</tr>")
    out = ["<h2>Parameters</h2><table><tr><th>name</th><th>meaning</th><th>value ± 1σ</th>"
           "<th>value (SI)</th><th>95 % interval</th><th>how well determined</th></tr>",
           *rows, "</table>"]
    for name, p in _material_or_all(ps).items():
        b = p["budget"]
        terms = sorted(b.items(), key=lambda kv: -(plots._shares({0: kv[1]}).get(0, 0.0)))
        out.append(f"<p><b>Uncertainty budget of {e(name)}</b></p><table><tr><th>input</th>"
                   "<th>kind</th><th>1σ contribution</th><th>share of variance</th></tr>")
        for k, t in terms:
            t = t if isinstance(t, Mapping) else {"share": t}
            se = t.get("stderr")
            out.append(f"<tr><td>{e(k)}</td><td>{e(str(t.get('kind', '')))}</td>"
                       f"<td class='num'>{e(format_value(se, None, p['unit']) if se else '—')}</td>"
                       f"<td class='num'>{100 * (t.get('share') or 0):.1f} %</td></tr>")
        out.append("</table>")
    return out


def _diagnosis_section(rec) -> list:
    d, e = rec.get("diagnosis"), escape
    if d is None:
        return []
    cls = "bad" if d["unexplained_structure"] else ("ok" if not d["effects"] else "warn")
    out = ["<h2>Diagnosis</h2>", f"<div class='{cls}'>{e(diagnosis_sentence(d))}</div>"]
    if d["effects"]:
        out.append("<table><tr><th>effect</th><th>value</th><th>unit</th><th>ΔBIC</th>"
                   "<th>evidence</th></tr>")
        for x in d["effects"]:
            out.append(f"<tr><td>{e(x['name'])}</td>"
                       f"<td class='num'>{e(format_value(x['value'], x.get('stderr'), ''))}</td>"
                       f"<td>{e(x['unit'])}</td><td class='num'>{x['delta_bic']:.1f}</td>"
                       f"<td>{e(_evidence(x['delta_bic']))}</td></tr>")
        out.append("</table>")
    names = sorted(set(d["before"]["parameters"]) | set(d["after"]["parameters"]))
    out.append("<table><tr><th></th><th>before</th><th>after</th></tr>"
               f"<tr><td>residual RMS</td><td class='num'>{e(_rms_text(d['before']))}"
               f"</td><td class='num'>{e(_rms_text(d['after']))}</td></tr>")
    for n in names:
        unit = rec["parameters"].get(n, {}).get("unit", "")
        b, a = d["before"]["parameters"].get(n), d["after"]["parameters"].get(n)
        like = rec["parameters"].get(n, {}).get("value", a if a is not None else b)
        out.append(f"<tr><td>{e(n)}</td><td class='num'>{e(format_value(b, None, unit, like))}</td>"
                   f"<td class='num'>{e(format_value(a, None, unit, like))}</td></tr>")
    out.append("</table>")
    return out


def _figure_section(figures) -> list:
    if not figures:
        return []
    out = ["<h2>Figures</h2>"]
    for title, path, caption in figures:
        data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
        out.append(f"<figure><img alt='{escape(title)}' src='data:image/png;base64,{data}'>"
                   f"<figcaption><b>{escape(title)}.</b> {escape(caption)} "
                   f"(<a href='{escape(Path(path).name)}'>{escape(Path(path).name)}</a>)"
                   "</figcaption></figure>")
    return out


def citation(rec: Mapping) -> str:
    """One line to cite the record: material values, model, version, time, input hashes."""
    vals = [f"{n} = {format_value(p['value'], p.get('stderr'), p['unit'])}"
            for n, p in rec["parameters"].items() if _is_material(n) and not p.get("fixed")
            and p.get("identified", True)]
    m = rec["model"]
    model = ", ".join(x for x in (m["plane"] and f"plane {m['plane']}", m["material"],
                                  m["damping"]) if x)
    meas = rec["measurement"]
    if not vals and meas.get("period_s"):
        vals = [f"T = {meas['period_s']:.5g} s", f"ζ = {meas['damping_ratio']:.4g}"]
    who = f"'{rec['specimen']['name']}'" if rec["specimen"] else "a measurement"
    hashes = ", ".join(i["sha256"][:12] for i in rec["provenance"]["inputs"])
    return (f"{'; '.join(vals) or 'no parameters'}" + (f" (1σ; {model})" if model else "")
            + f" — matcal {rec['provenance']['matcal_version']} calibration of {who}, "
            f"created {rec['provenance']['created']}"
            + (f"; inputs sha256 {hashes}…" if hashes else "") + ".")


def _provenance_section(rec) -> list:
    e, p = escape, rec["provenance"]
    rows = "".join(f"<tr><td><code>{e(i['path'])}</code></td><td><code>{e(i['sha256'])}</code></td></tr>"
                   for i in p["inputs"]) or "<tr><td colspan='2'>none recorded</td></tr>"
    m = rec["model"]
    model = ", ".join(f"{k}: {m[k]}" for k in ("kinematics", "plane", "material", "damping")
                      if m.get(k)) + (f"; effects: {', '.join(m['effects'])}" if m["effects"] else "")
    return ["<h2>Provenance</h2>", f"<p><b>Cite as:</b> {e(citation(rec))}</p><table>",
            f"<tr><th>command</th><td><code>{e(p['command'])}</code></td></tr>",
            f"<tr><th>created (UTC)</th><td>{e(p['created'])}</td></tr>",
            f"<tr><th>matcal</th><td>{e(p['matcal_version'])}</td></tr>",
            f"<tr><th>model</th><td>{e(model or '—')}</td></tr></table>",
            "<table><tr><th>input</th><th>sha256</th></tr>", rows, "</table>"]
