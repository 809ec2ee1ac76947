"""Cycle by cycle: the extrema of a decay, its backbone, per-cycle log decrements.

From the extrema of a signal that holds one mode (one per half cycle,
parabolic sub-sample refinement):

- :class:`Backbone` -- instantaneous amplitude, frequency and damping ratio,
  from local straight-line fits over ``2 * half_window + 1`` extrema of the
  extremum times (half period) and of ``ln|extremum|`` (decay rate);
- per-cycle log decrements ``ln(A_k / A_{k+2})`` and
  :class:`AmplitudeDependence`, the least-squares slope of the per-cycle
  damping ratio against amplitude over non-overlapping cycles.

Amplitude is the |extremum| in the signal's own unit (peak, not
peak-to-peak). Used by :mod:`matcal.fit.trace` and by the ``backbone``
effect's start values (:mod:`matcal.diagnose.backbone`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Backbone", "AmplitudeDependence", "signal_backbone", "extrema", "min_gap",
           "backbone_from_extrema", "finite_backbone", "log_decrement", "amplitude_dependence"]


@dataclass(frozen=True)
class Backbone:
    """Instantaneous decay properties, one point per half cycle.

    ``t_s``, ``amplitude`` (signal unit), ``frequency_hz`` (damped),
    ``damping_ratio``: (m,) ndarrays, in time order.
    """

    t_s: np.ndarray
    amplitude: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray

    def at(self, amplitude: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(frequency_hz, damping_ratio) linearly interpolated at ``amplitude``."""
        o = np.argsort(self.amplitude)
        a = self.amplitude[o]
        return (np.interp(amplitude, a, self.frequency_hz[o], left=np.nan, right=np.nan),
                np.interp(amplitude, a, self.damping_ratio[o], left=np.nan, right=np.nan))

    def to_record(self) -> dict:
        """``{"amplitude": [...], "frequency_hz": [...], "damping_ratio": [...]}``."""
        return {"amplitude": [float(v) for v in self.amplitude],
                "frequency_hz": [float(v) for v in self.frequency_hz],
                "damping_ratio": [float(v) for v in self.damping_ratio]}


@dataclass(frozen=True)
class AmplitudeDependence:
    """Least-squares line ``zeta = zeta_0 + slope * amplitude`` over cycles.

    ``slope`` in 1/(signal unit) with ``slope_stderr``, two-sided
    ``p_value`` of slope = 0, ``relative_change`` = slope * (amplitude range)
    / mean zeta; ``amplitude_dependent`` when p < 1e-3 and
    |relative_change| > 0.1.
    """

    zeta_0: float
    slope: float
    slope_stderr: float
    p_value: float
    relative_change: float
    amplitude_dependent: bool
    n_cycles: int

    def to_record(self) -> dict:
        return {"slope_per_unit": self.slope, "slope_stderr": self.slope_stderr,
                "p_value": self.p_value, "relative_change": self.relative_change,
                "zeta_0": self.zeta_0, "n_cycles": self.n_cycles}




def extrema(t: np.ndarray, y: np.ndarray, raw: np.ndarray | None = None,
             half_width: int = 1, min_gap: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """One extremum per half cycle of ``y`` (between its zero crossings).

    Each extremum is refined by a least-squares parabola through the
    ``2 * half_width + 1`` samples of ``raw`` (default ``y``) around it.
    Half cycles shorter than ``min_gap`` samples are taken for noise
    crossings and skipped (:func:`min_gap`). Returns times (s) and signed
    values, alternating in sign.
    """
    raw = y if raw is None else raw
    if y.size < 2:                        # nothing left (e.g. edges trimmed off a short trace)
        return np.empty(0), np.empty(0)
    s = np.signbit(y)
    cross = np.flatnonzero(s[1:] != s[:-1]) + 1
    m = max(1, int(half_width))
    u = np.arange(-m, m + 1, dtype=float)
    V = np.column_stack([np.ones_like(u), u, u * u])
    P = np.linalg.pinv(V)
    dt = t[1] - t[0]
    tp, vp = [], []
    for i0, i1 in zip(cross[:-1], cross[1:]):
        if i1 - i0 < min_gap:
            continue
        k = i0 + int(np.argmax(np.abs(y[i0:i1])))
        if k - m < 0 or k + m >= y.size:
            continue
        c0, c1, c2 = P @ raw[k - m:k + m + 1]
        d = -c1 / (2 * c2) if c2 != 0 else 0.0
        if abs(d) > m:
            d, val = 0.0, raw[k]
        else:
            val = c0 + c1 * d + c2 * d * d
        tp.append(t[k] + d * dt)
        vp.append(val)
    tp, vp = np.asarray(tp), np.asarray(vp)
    if tp.size > 1:                       # keep a strictly alternating sequence
        ok = np.r_[True, np.signbit(vp[1:]) != np.signbit(vp[:-1])]
        tp, vp = tp[ok], vp[ok]
    return tp, vp


def min_gap(fs: float, f_hz: float) -> int:
    """Shortest half cycle (samples) taken for a real one: 3, or 0.3 of the mode's
    half period when the sampling is coarse (a 1.9 kHz mode sampled at 10 kHz
    has 2.6 samples per half cycle)."""
    return int(min(3, max(1, int(0.3 * fs / (2.0 * f_hz)))))


def backbone_from_extrema(tp: np.ndarray, vp: np.ndarray, half_window: int) -> Backbone:
    """Local straight-line fits over 2*half_window+1 extrema."""
    h = half_window
    n = tp.size
    amp, fr, ze, tt = [], [], [], []
    idx = np.arange(-h, h + 1, dtype=float)
    for k in range(h, n - h):
        sl = slice(k - h, k + h + 1)
        half_period = np.polyfit(idx, tp[sl], 1)[0]
        with np.errstate(divide="ignore", invalid="ignore"):   # a zero extremum: dropped later
            lv = np.log(np.abs(vp[sl]))
        if not np.all(np.isfinite(lv)):
            for lst in (amp, fr, ze):
                lst.append(math.nan)
            tt.append(tp[k])
            continue
        slope, icpt = np.polyfit(tp[sl] - tp[k], lv, 1)
        wd = math.pi / half_period
        ze.append(-slope / math.hypot(wd, slope))
        fr.append(wd / (2 * math.pi))
        amp.append(math.exp(icpt))
        tt.append(tp[k])
    return Backbone(np.asarray(tt), np.asarray(amp), np.asarray(fr), np.asarray(ze))


def signal_backbone(t_s: np.ndarray, y: np.ndarray, f_hz: float,
                    half_window: int = 2) -> Backbone:
    """The backbone of a signal that holds one mode already (e.g. band-passed).

    ``t_s``, ``y`` : (n,) uniform samples (s, signal unit); ``f_hz`` the mode's
    frequency (sets the extremum refinement). Non-finite points are left out.
    """
    t, y = np.asarray(t_s, float), np.asarray(y, float)
    fs = 1.0 / float(np.median(np.diff(t)))
    hw = max(1, int(round(fs / (8.0 * f_hz))))
    tp, vp = extrema(t, y - np.median(y), half_width=hw, min_gap=min_gap(fs, f_hz))
    return finite_backbone(backbone_from_extrema(tp, vp, half_window))[0]


def log_decrement(vp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.abs(vp)
    with np.errstate(divide="ignore", invalid="ignore"):   # zero extrema: dropped by the caller
        delta = np.log(a[:-2] / a[2:])
    return delta, np.sqrt(a[:-2] * a[2:])


def amplitude_dependence(delta: np.ndarray, amp: np.ndarray) -> AmplitudeDependence | None:
    """Slope of the per-cycle zeta vs amplitude over non-overlapping cycles."""
    from scipy.stats import t as student

    d, a = delta[::2], amp[::2]
    if d.size < 5:
        return None
    z = d / np.sqrt(4 * math.pi ** 2 + d * d)
    A = np.column_stack([np.ones_like(a), a])
    coef, *_ = np.linalg.lstsq(A, z, rcond=None)
    r = z - A @ coef
    dof = z.size - 2
    s2 = float(r @ r) / dof
    try:
        cov = s2 * np.linalg.inv(A.T @ A)
    except np.linalg.LinAlgError:              # all cycles at one amplitude: no slope
        return None
    se = math.sqrt(cov[1, 1])
    tstat = coef[1] / se if se > 0 else math.inf
    p = float(2 * student.sf(abs(tstat), dof))
    rel = float(coef[1] * (a.max() - a.min()) / np.mean(z)) if np.mean(z) != 0 else math.inf
    return AmplitudeDependence(float(coef[0]), float(coef[1]), float(se), p, rel,
                               bool(p < 1e-3 and abs(rel) > 0.1), int(z.size))


def finite_backbone(bb: Backbone) -> tuple[Backbone, int]:
    """The backbone without points where any estimate is not finite; (backbone, number dropped)."""
    ok = (np.isfinite(bb.t_s) & np.isfinite(bb.amplitude) & np.isfinite(bb.frequency_hz)
          & np.isfinite(bb.damping_ratio))
    if ok.all():
        return bb, 0
    return Backbone(bb.t_s[ok], bb.amplitude[ok], bb.frequency_hz[ok], bb.damping_ratio[ok]), \
        int((~ok).sum())
