"""Decay figures of the report: trace and envelope, log decrement, backbone, modal damping.

Times in s, the signal in its own unit (mm for a video's tip). Each
``plot_*`` takes arrays, saves one PNG and returns its path.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from .style import COLORS, _figure, _rc, _save

__all__ = ["envelope_curve", "plot_decay", "plot_decays", "plot_log_decrement", "plot_backbone",
           "plot_modal_damping"]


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


def plot_decays(decays, path, unit: str = "mm",
                title: str = "Free decays and fitted envelopes") -> Path:
    """Several decays (e.g. two free lengths of one strip), one row each: trace, fit, envelope.

    Parameters
    ----------
    decays : sequence of dict
        Each with ``t_s`` (nt,) s, ``trace`` (nt,) ``unit``, optional
        ``trace_fit`` (nt,), ``envelope`` (see :func:`envelope_curve`) and
        ``label`` (the row's title, e.g. ``"95 mm free"``).
    """
    with _rc():
        fig, ax = _figure(7.0, 2.4 * len(decays) + 0.6, nrows=len(decays))
        for row, d in zip(ax[:, 0], decays):
            t, x = np.asarray(d["t_s"], float), np.asarray(d["trace"], float)
            env = d.get("envelope")
            row.plot(t, x, ".", ms=2.2, color=COLORS["measured"], label="measured")
            if d.get("trace_fit") is not None and _resolved(t, env):
                row.plot(t, np.asarray(d["trace_fit"], float), "-", lw=1.0, color=COLORS["model"],
                         label="fitted damped sinusoid")
            if env:
                e, off = envelope_curve(t, env), float(env.get("offset", 0.0))
                row.plot(t, off + e, "-", lw=1.6, color=COLORS["envelope"],
                         label=f"envelope, ζ = {float(env['zeta']):.4g}")
                row.plot(t, off - e, "-", lw=1.6, color=COLORS["envelope"])
            what = "tip displacement" if unit in ("mm", "m", "um", "µm", "px") else "signal"
            row.set(ylabel=_label(what, unit), title=d.get("label", ""))
            row.legend(loc="upper right")
        ax[-1, 0].set(xlabel="time (s)")
        fig.suptitle(title)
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
    """Markers alone for a few points (cycles: in time order, so a line joining
    them would zigzag wherever noise makes the amplitude non-monotonic), a
    line for a dense backbone."""
    return ("o",) if n <= 60 else ("-",)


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
