"""The report's figures: each function takes arrays, saves one PNG, returns its path.

matplotlib is imported inside the functions and used through its
object-oriented API on an Agg canvas (no pyplot, no global backend switch).
Lengths in mm in the lab frame (origin at the clamp edge, y up), times in s.

Functions
---------
- :func:`mm_to_px` -- lab-frame mm -> reference-frame px with the record's
  ``camera`` block (homography, then radial distortion).
- :func:`plot_overlay` -- curves drawn over the video frame.
- :func:`plot_centerlines` -- measured vs model centerline.
- :func:`plot_residual` -- residual vs arc length with the noise band.
- :func:`plot_decay` -- decay trace, fitted curve and envelope.
- :func:`plot_log_decrement` -- log decrement vs amplitude.
- :func:`plot_backbone` -- frequency and damping ratio vs amplitude.
- :func:`plot_budget` -- variance shares of each parameter's uncertainty.
- :func:`plot_diagnosis` -- before/after side by side (shape or trace, residuals).
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

__all__ = ["mm_to_px", "plot_overlay", "plot_centerlines", "plot_residual", "plot_decay",
           "plot_log_decrement", "plot_backbone", "plot_modal_damping", "plot_budget",
           "plot_diagnosis",
           "envelope_curve", "COLORS"]

#: one colour per role, used by every figure.
COLORS = {"measured": "#222222", "model": "#d95f02", "before": "#7570b3",
          "noise": "#a6cee3", "envelope": "#1b9e77", "grid": "#dddddd"}
_RC = {"font.size": 9, "axes.titlesize": 10, "axes.labelsize": 9, "legend.fontsize": 8,
       "axes.spines.top": False, "axes.spines.right": False, "axes.grid": True,
       "grid.color": COLORS["grid"], "grid.linewidth": 0.6, "savefig.dpi": 110}


# ------------------------------------------------------------------ infrastructure
def _figure(w_in: float, h_in: float, ncols: int = 1, nrows: int = 1, **kw):
    """A Figure on an Agg canvas and its axes (no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w_in, h_in), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _save(fig, path) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, format="png")
    return p


def _rc():
    import matplotlib
    return matplotlib.rc_context(_RC)


def _xy(a) -> np.ndarray:
    return np.asarray(a, float).reshape(-1, 2)


# ------------------------------------------------------------------ camera
def mm_to_px(points_mm, camera: Mapping) -> np.ndarray:
    """Lab-frame mm -> reference-frame px with a record ``camera`` block.

    Parameters
    ----------
    points_mm : (n, 2) array_like, mm
    camera : dict
        ``homography_mm_to_px`` (3, 3) and optional ``distortion``
        ``{"center_px", "k1", "k2", "norm_px"}`` (see
        :func:`matcal.record.camera_block`).

    Returns
    -------
    (n, 2) ndarray, px (x right, y down)
    """
    p = _xy(points_mm)
    H = np.asarray(camera["homography_mm_to_px"], float)
    q = p @ H[:, :2].T + H[:, 2]
    px = q[:, :2] / q[:, 2:3]
    d = camera.get("distortion")
    if d:
        c = np.asarray(d["center_px"], float)
        r0 = float(d.get("norm_px", 1.0))
        x = (px - c) / r0
        r2 = np.sum(x * x, axis=1, keepdims=True)
        px = c + r0 * x * (1.0 + d.get("k1", 0.0) * r2 + d.get("k2", 0.0) * r2 * r2)
    return px


def _crop_box(curves, shape, margin=0.25, min_px=120):
    """Integer (x0, x1, y0, y1) around all curves, widened by ``margin``, inside the image."""
    h, w = shape[:2]
    pts = np.vstack([c for c in curves if len(c)])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = np.maximum((hi - lo) * margin, min_px / 2)
    x0, y0 = np.floor(lo - pad).astype(int)
    x1, y1 = np.ceil(hi + pad).astype(int)
    return max(x0, 0), min(x1, w), max(y0, 0), min(y1, h)


# ------------------------------------------------------------------ sag figures
def plot_overlay(frame_bgr: np.ndarray, curves_px: Mapping[str, np.ndarray], path,
                 title: str = "Fitted shape over the video frame", crop: bool = True) -> Path:
    """Draw curves (px) over the reference frame.

    Parameters
    ----------
    frame_bgr : (h, w, 3) uint8 ndarray
        The video frame, BGR (as matcal's video readers give it); grey (h, w) also works.
    curves_px : dict label -> (n, 2) ndarray, px
        ``"measured"`` is drawn as dots, ``"model"`` as a line, anything
        else (e.g. ``"before"``) as a dashed line.
    path : path of the PNG to write.
    crop : bool
        Zoom onto the curves (with a margin) instead of the whole frame.
    """
    img = np.asarray(frame_bgr)
    rgb = img[..., ::-1] if img.ndim == 3 else img
    curves = {k: _xy(v) for k, v in curves_px.items()}
    x0, x1, y0, y1 = (_crop_box(list(curves.values()), img.shape) if crop
                      else (0, img.shape[1], 0, img.shape[0]))
    aspect = (y1 - y0) / max(x1 - x0, 1)
    with _rc():
        fig, ax = _figure(7.0, min(max(7.0 * aspect, 3.0), 8.0))
        ax = ax[0, 0]
        ax.imshow(rgb[y0:y1, x0:x1], extent=(x0 - 0.5, x1 - 0.5, y1 - 0.5, y0 - 0.5),
                  cmap="gray" if rgb.ndim == 2 else None, interpolation="antialiased")
        for label, c in curves.items():
            _draw_role(ax, c[:, 0], c[:, 1], label, overlay=True)
        ax.set(xlim=(x0 - 0.5, x1 - 0.5), ylim=(y1 - 0.5, y0 - 0.5), title=title,
               xlabel="image x (px)", ylabel="image y (px)")
        ax.grid(False)
        ax.legend(loc="best", framealpha=0.85)
        return _save(fig, path)


def _draw_role(ax, x, y, label, overlay=False):
    if label == "measured":
        ax.plot(x, y, "o", ms=4.0 if overlay else 2.5, mew=0, alpha=0.9 if overlay else 0.8,
                color="#ffd400" if overlay else COLORS["measured"], label="measured", zorder=3)
    elif label == "model":
        ax.plot(x, y, "-", lw=1.0 if overlay else 1.3, color="#e6194b" if overlay else COLORS["model"],
                label="model (fit)", zorder=4)
    else:
        ax.plot(x, y, "--", lw=1.4, color=COLORS["before"], label=label, zorder=2)


def plot_centerlines(measured_mm, model_mm, path, before_mm=None,
                     title: str = "Measured and model centerline (lab frame)") -> Path:
    """Measured points and the fitted model curve, equal axes, mm.

    Parameters
    ----------
    measured_mm : (n, 2) array_like, mm
    model_mm : (m, 2) array_like, mm
    before_mm : (m, 2) array_like, mm, optional
        Model curve before the diagnosis (naive fit), dashed.
    """
    with _rc():
        fig, ax = _figure(6.5, 4.2)
        ax = ax[0, 0]
        if before_mm is not None:
            b = _xy(before_mm)
            _draw_role(ax, b[:, 0], b[:, 1], "model before diagnosis")
        m, mm = _xy(measured_mm), _xy(model_mm)
        _draw_role(ax, m[:, 0], m[:, 1], "measured")
        _draw_role(ax, mm[:, 0], mm[:, 1], "model")
        ax.plot([0], [0], "s", color="#444444", ms=6, label="clamp edge")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set(xlabel="x (mm)", ylabel="y (mm, up)", title=title)
        ax.legend(loc="best")
        return _save(fig, path)


def plot_residual(s_mm, residual_mm, path, noise_mm: float | None = None,
                  before_residual_mm=None, unit: str = "mm", rms: float | None = None,
                  xlabel: str = "arc length s from the clamp (mm)",
                  title: str = "Residual vs arc length") -> Path:
    """Signed residual against arc length (or time) with a ±2σ noise band.

    Parameters
    ----------
    s_mm : (n,) array_like
    residual_mm : (n,) array_like
    noise_mm : float, optional
        1-sigma noise floor; the band is ±2 sigma.
    before_residual_mm : (n,) array_like, optional
        Residual of the naive fit (before the diagnosis).
    rms : float, optional
        RMS to print (e.g. the fit's weighted RMS); default: of ``residual_mm``.
    """
    s, r = np.asarray(s_mm, float), np.asarray(residual_mm, float)
    with _rc():
        fig, ax = _figure(6.5, 3.0)
        ax = ax[0, 0]
        if noise_mm is not None and np.isfinite(noise_mm):
            ax.axhspan(-2 * noise_mm, 2 * noise_mm, color=COLORS["noise"], alpha=0.45, lw=0,
                       label=f"noise floor ±2σ (σ = {noise_mm:.3g} {unit})")
        ax.axhline(0, color="#888888", lw=0.8)
        if before_residual_mm is not None:
            ax.plot(s, np.asarray(before_residual_mm, float), "-", color=COLORS["before"],
                    lw=1.0, label=f"before diagnosis (RMS {_rms(before_residual_mm):.3g} {unit})")
        ax.plot(s, r, ".-", color=COLORS["model"], lw=0.8, ms=2.5,
                label=f"residual (RMS {_rms(r) if rms is None else rms:.3g} {unit})")
        ax.set(xlabel=xlabel, ylabel=f"residual ({unit})", title=title)
        ax.legend(loc="best")
        return _save(fig, path)


def _rms(a) -> float:
    a = np.asarray(a, float)
    a = a[np.isfinite(a)]
    return float(np.sqrt(np.mean(a * a))) if a.size else float("nan")


# ------------------------------------------------------------------ decay figures
def envelope_curve(t_s, envelope: Mapping) -> np.ndarray:
    """Upper envelope ``offset + x0 exp(-zeta omega (t - t0)) / sqrt(1 - zeta^2)``, (nt,)."""
    t = np.asarray(t_s, float)
    z, w = float(envelope["zeta"]), float(envelope["omega_rad_s"])
    x0, t0 = float(envelope["x0"]), float(envelope.get("t0_s", 0.0))
    return x0 * np.exp(-z * w * (t - t0)) / np.sqrt(1.0 - z * z)


def plot_decay(t_s, trace, path, fit=None, envelope: Mapping | None = None, unit: str = "mm",
               title: str = "Free decay and fitted envelope") -> Path:
    """The decay trace with the fitted damped sinusoid and its envelope.

    Top: the signal; bottom: its peaks on a log scale, where an exponential
    (linear, viscous) decay is a straight line and amplitude-dependent
    damping bends it.

    Parameters
    ----------
    t_s : (nt,) array_like, s
    trace : (nt,) array_like, ``unit``
    fit : (nt,) array_like, optional
        Fitted signal at ``t_s``.
    envelope : dict, optional
        ``x0, zeta, omega_rad_s, t0_s, offset`` (see :func:`envelope_curve`).
    """
    t, x = np.asarray(t_s, float), np.asarray(trace, float)
    off = float(envelope.get("offset", 0.0)) if envelope else 0.0
    e = envelope_curve(t, envelope) if envelope else None
    with _rc():
        fig, ax = _figure(7.0, 5.2, nrows=2, sharex=True,
                          gridspec_kw={"height_ratios": (1.3, 1.0)})
        top, bot = ax[0, 0], ax[1, 0]
        top.plot(t, x, ".", ms=2.2, color=COLORS["measured"], label="measured")
        if fit is not None and _resolved(t, envelope):
            top.plot(t, np.asarray(fit, float), "-", lw=1.0, color=COLORS["model"],
                     label="fitted damped sinusoid")
        if e is not None:
            top.plot(t, off + e, "-", lw=1.6, color=COLORS["envelope"],
                     label=f"envelope, ζ = {float(envelope['zeta']):.4g}")
            top.plot(t, off - e, "-", lw=1.6, color=COLORS["envelope"])
        what = "tip displacement" if unit in ("mm", "m", "um", "µm", "px") else "signal"
        top.set(ylabel=_label(what, unit), title=title if envelope or fit is not None else "Free decay")
        top.legend(loc="upper right")
        _log_peaks(bot, t, x - off, e, unit)
        return _save(fig, path)


def _log_peaks(ax, t, x, e, unit):
    """Peaks of |x| (local maxima) on a log axis, with the envelope."""
    from scipy.signal import find_peaks

    a = np.abs(np.nan_to_num(x, nan=0.0))
    idx, _ = find_peaks(a)
    if idx.size:
        ax.semilogy(t[idx], a[idx], ".", ms=2.5, color=COLORS["measured"], label="|signal| peaks")
    if e is not None:
        ax.semilogy(t, e, "-", lw=1.6, color=COLORS["envelope"], label="envelope")
    if idx.size or e is not None:
        ax.legend(loc="upper right")
        from matplotlib.ticker import FormatStrFormatter, NullFormatter
        lo, hi = ax.get_ylim()
        narrow = hi / lo < 30 if lo > 0 else False
        ax.yaxis.set_minor_formatter(FormatStrFormatter("%g") if narrow else NullFormatter())
        ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
    ax.set(xlabel="time (s)", ylabel=_label("peak amplitude", unit))


def _label(what: str, unit: str) -> str:
    return f"{what} ({unit})" if unit else what


def _resolved(t, envelope, min_points_per_cycle: float = 8.0) -> bool:
    """Whether the stored samples resolve each cycle well enough to draw a curve through."""
    if not envelope or len(t) < 2:
        return True
    cycles = float(envelope["omega_rad_s"]) / (2 * np.pi) * (t[-1] - t[0])
    return cycles <= 0 or len(t) / cycles >= min_points_per_cycle


def plot_log_decrement(amplitude, log_decrement, path, unit: str = "mm",
                       title: str = "Log decrement vs amplitude") -> Path:
    """Log decrement against amplitude (per cycle or from the backbone).

    A flat line is linear (viscous) damping; a trend is amplitude-dependent
    damping (drag grows with amplitude, dry friction with falling amplitude).
    """
    a, d = np.asarray(amplitude, float), np.asarray(log_decrement, float)
    with _rc():
        fig, ax = _figure(5.6, 3.2)
        ax = ax[0, 0]
        ax.plot(a, d, *_marker_style(len(a)), color=COLORS["model"])
        ax.set(xlabel=_label("amplitude", unit), ylabel="log decrement δ", title=title)
        return _save(fig, path)


def _marker_style(n: int):
    """Open markers for a few points (cycles), a line for a dense backbone."""
    return ("o-",) if n <= 60 else ("-",)


def plot_backbone(amplitude, frequency_hz, damping_ratio, path, unit: str = "mm",
                  title: str = "Backbone: frequency and damping ratio vs amplitude") -> Path:
    """Instantaneous frequency and damping ratio against amplitude (two panels)."""
    a = np.asarray(amplitude, float)
    with _rc():
        fig, ax = _figure(7.5, 3.0, ncols=2)
        style = _marker_style(len(a))
        ax[0, 0].plot(a, np.asarray(frequency_hz, float), *style, ms=3.5, lw=1.0,
                      color=COLORS["model"])
        ax[0, 0].set(xlabel=_label("amplitude", unit), ylabel="frequency (Hz)")
        ax[0, 0].ticklabel_format(axis="y", useOffset=False)
        ax[0, 1].plot(a, np.asarray(damping_ratio, float), *style, ms=3.5, lw=1.0,
                      color=COLORS["envelope"])
        ax[0, 1].set(xlabel=_label("amplitude", unit), ylabel="damping ratio ζ")
        fig.suptitle(title)
        return _save(fig, path)


def plot_modal_damping(points: Mapping, path,
                       title: str = "Modal damping: measured and model ζ of each decay") -> Path:
    """Measured ζ (±1σ) of each decay against its frequency, with the fitted model's ζ.

    Parameters
    ----------
    points : dict
        ``omega_rad_s``, ``zeta``, ``zeta_stderr``, optional ``zeta_model``,
        ``label``, ``free_length_mm`` (lists of equal length).
    """
    f = np.asarray(points["omega_rad_s"], float) / (2 * np.pi)
    z = np.asarray(points["zeta"], float)
    se = np.asarray(points.get("zeta_stderr") or np.zeros_like(z), float)
    with _rc():
        fig, ax = _figure(6.0, 3.4)
        ax = ax[0, 0]
        ax.errorbar(f, z, yerr=se, fmt="o", ms=5, capsize=3, color=COLORS["measured"],
                    label="measured ±1σ")
        if points.get("zeta_model") is not None:
            ax.plot(f, np.asarray(points["zeta_model"], float), "x", ms=9, mew=2,
                    color=COLORS["model"], label="fitted model")
        labels = points.get("label") or [""] * len(f)
        lengths = points.get("free_length_mm") or [None] * len(f)
        for fi, zi, lab, L in zip(f, z, labels, lengths):
            text = lab or (f"{L:g} mm" if L else "")
            if L and lab and f"{L:g}" not in lab:
                text = f"{lab} ({L:g} mm)"
            ax.annotate(text, (fi, zi), xytext=(6, 6), textcoords="offset points", fontsize=7)
        ax.set(xlabel="frequency (Hz)", ylabel="damping ratio ζ", title=title)
        ax.margins(x=0.2, y=0.15)
        ax.legend(loc="best")
        return _save(fig, path)


# ------------------------------------------------------------------ parameters
def plot_budget(parameters: Mapping[str, Mapping], path,
                title: str = "Uncertainty budget (share of each parameter's variance)") -> Path:
    """Stacked horizontal bars: which input carries how much of each variance.

    Parameters
    ----------
    parameters : dict name -> record parameter block
        Each block's ``budget`` is ``{input: {"share": 0-1, ...}}`` or
        ``{input: share}``; parameters without a budget are skipped.
    """
    rows = {n: _shares(p.get("budget")) for n, p in parameters.items() if p.get("budget")}
    inputs = sorted({k for r in rows.values() for k in r},
                    key=lambda k: -sum(r.get(k, 0.0) for r in rows.values()))
    from matplotlib import colormaps
    cmap = colormaps["tab10"]
    with _rc():
        fig, ax = _figure(7.0, 1.2 + 0.55 * max(len(rows), 1))
        ax = ax[0, 0]
        names = list(rows)
        for j, inp in enumerate(inputs):
            left = [sum(rows[n].get(k, 0.0) for k in inputs[:j]) for n in names]
            width = [rows[n].get(inp, 0.0) for n in names]
            bars = ax.barh(names, width, left=left, color=cmap(j % 10), label=inp, height=0.6)
            for b, w in zip(bars, width):
                if w >= 0.08:
                    ax.text(b.get_x() + w / 2, b.get_y() + b.get_height() / 2, f"{100 * w:.0f}%",
                            ha="center", va="center", fontsize=8, color="white")
        ax.set(xlim=(0, 1), xlabel="share of variance", title=title)
        ax.set_axisbelow(True)
        ax.invert_yaxis()
        ax.grid(axis="y", visible=False)
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
        return _save(fig, path)


def _shares(budget) -> dict:
    out = {}
    for k, t in (budget or {}).items():
        v = t.get("share") if isinstance(t, Mapping) else t
        if v is not None and np.isfinite(v):
            out[k] = float(v)
    return out


# ------------------------------------------------------------------ diagnosis
def plot_diagnosis(path, before: Mapping, after: Mapping, x=None, residual_x=None,
                   xlabel: str = "arc length s from the clamp (mm)", unit: str = "mm",
                   noise: float | None = None, frame_bgr=None, kind: str = "shape") -> Path:
    """Before/after the diagnosis side by side: top the shape (or trace), bottom the residuals.

    Parameters
    ----------
    before, after : dict
        ``"curve"``: model curve, (m, 2) mm for ``kind="shape"`` (or px when
        ``frame_bgr`` is given), (nt,) for ``kind="trace"``; ``"residual"``:
        (n,) residual at ``residual_x``; ``"label"``: panel title.
    x : (n, 2) measured points (shape) or (nt,) measured trace (trace).
    residual_x : (n,) arc length (shape) or time (trace).
    kind : {"shape", "trace"}
    """
    with _rc():
        fig, ax = _figure(10.0, 7.0, ncols=2, nrows=2, sharey="row",
                          gridspec_kw={"height_ratios": (1.4, 1.0)})
        for j, side in enumerate((before, after)):
            top, bot = ax[0, j], ax[1, j]
            _diag_top(top, side, x, residual_x, kind, frame_bgr, unit)
            if noise is not None and np.isfinite(noise):
                bot.axhspan(-2 * noise, 2 * noise, color=COLORS["noise"], alpha=0.45, lw=0,
                            label="noise ±2σ")
            r = np.asarray(side["residual"], float)
            bot.axhline(0, color="#888888", lw=0.8)
            bot.plot(residual_x, r, ".-", lw=0.7, ms=2,
                     color=COLORS["before"] if j == 0 else COLORS["model"],
                     label="residual")
            bot.set(xlabel=xlabel, ylabel=f"residual ({unit})" if j == 0 else None)
            bot.legend(loc="upper left" if j == 1 else "best")
        _zoom_inset(ax[1, 1], residual_x, np.asarray(after["residual"], float),
                    np.asarray(before["residual"], float), noise, unit)
        fig.suptitle("Diagnosis: before (left) and after (right) adding the effects")
        return _save(fig, path)


def _zoom_inset(ax, x, r_after, r_before, noise, unit):
    """A magnified view of the after-residual when it is much smaller than the before one."""
    big, small = np.nanmax(np.abs(r_before)), np.nanmax(np.abs(r_after))
    if not (np.isfinite(big) and np.isfinite(small)) or small <= 0 or small > 0.15 * big:
        return
    ins = ax.inset_axes([0.42, 0.5, 0.55, 0.45])
    if noise is not None and np.isfinite(noise):
        ins.axhspan(-2 * noise, 2 * noise, color=COLORS["noise"], alpha=0.45, lw=0)
    ins.axhline(0, color="#888888", lw=0.6)
    ins.plot(x, r_after, "-", lw=0.7, color=COLORS["model"])
    ins.set_title(f"zoom ×{big / small:.0f}", fontsize=7)
    ins.tick_params(labelsize=6)
    ins.set_ylabel(unit, fontsize=6)


def _diag_top(ax, side, x, residual_x, kind, frame_bgr, unit):
    curve = np.asarray(side["curve"], float)
    ax.set_title(side.get("label", ""))
    if kind == "trace":
        ax.plot(residual_x, np.asarray(x, float), ".", ms=1.8, color=COLORS["measured"],
                label="measured")
        ax.plot(residual_x, curve, "-", lw=0.9, color=COLORS["model"], label="model")
        ax.set(xlabel="time (s)", ylabel=f"trace ({unit})")
    else:
        m = _xy(x)
        if frame_bgr is not None:
            img = np.asarray(frame_bgr)
            x0, x1, y0, y1 = _crop_box([m, _xy(curve)], img.shape)
            ax.imshow((img[..., ::-1] if img.ndim == 3 else img)[y0:y1, x0:x1],
                      extent=(x0 - 0.5, x1 - 0.5, y1 - 0.5, y0 - 0.5),
                      cmap="gray" if img.ndim == 2 else None)
            ax.grid(False)
        _draw_role(ax, m[:, 0], m[:, 1], "measured", overlay=frame_bgr is not None)
        c = _xy(curve)
        _draw_role(ax, c[:, 0], c[:, 1], "model", overlay=frame_bgr is not None)
        if frame_bgr is None:
            ax.set_aspect("equal", adjustable="datalim")
            ax.set(xlabel="x (mm)", ylabel="y (mm, up)")
        else:
            ax.set(xlim=(x0 - 0.5, x1 - 0.5), ylim=(y1 - 0.5, y0 - 0.5), xlabel="image x (px)")
    ax.legend(loc="best")
