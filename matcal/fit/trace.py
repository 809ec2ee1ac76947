"""Free-decay traces: read, isolate a mode, fit a damped sinusoid, backbone.

A decay trace is a time series of one signal -- the tip displacement from a
video (mm), or a laser/accelerometer signal from a lab sensor (any unit).
:func:`analyse_trace` turns it into a :class:`DecayAnalysis`:

1. **mode isolation** -- a zero-phase Butterworth band-pass (order 3, band in
   Hz; default: the dominant spectral peak with a band of +-40 % around it);
2. **damped-sinusoid fit** by least squares, on the raw signal when no band is
   asked for (an offset is fitted) or on the band-passed signal otherwise::

       x(t) = e^{-zeta w tau} (a cos(w_d tau) + b sin(w_d tau)) + c,
       tau = t - t_start,  w_d = w sqrt(1 - zeta^2)

   reported in the contract's convention: envelope
   ``x0 exp(-zeta w tau) / sqrt(1 - zeta^2)`` (``x0`` the displacement a
   release from rest at ``t_start`` would have), ``period_s = 2 pi / w_d``;
3. **backbone** -- instantaneous amplitude, frequency and damping ratio cycle
   by cycle from the extrema of the band-passed signal (one extremum per
   half cycle, parabolic sub-sample refinement, filter edges trimmed):
   local straight-line fits over ``2 * half_window + 1`` extrema of the
   extremum times (half period) and of ``ln|extremum|`` (decay rate), cut
   where the mode sinks into the in-band noise (:mod:`matcal.fit.cycles`,
   :func:`matcal.fit.bandcheck.above_noise`);
4. **per-cycle log decrement** ``ln(A_k / A_{k+2})`` vs amplitude and a test
   of amplitude dependence (least-squares slope of the per-cycle damping
   ratio vs amplitude over non-overlapping cycles, with its significance);
5. **band checks** (:mod:`matcal.fit.bandcheck`) -- a mode inside the band,
   the fit a mode of it, and the two-pass gain of the band-pass at the
   backbone's frequencies (:func:`band_gain`). When a mode whose frequency
   changes with amplitude reaches the sloping part of the band (gain below
   ``BAND_GAIN_WARN``), the changing gain reads as a changed decay rate, so
   the analysis warns (widen the band). This is the effect that biases a
   narrow-band analysis of the LMS record (docs/validation.md section 2).

Amplitude everywhere is the |extremum| of the isolated mode in the signal's
own unit (peak value, not peak-to-peak). For an acceleration or velocity
trace frequency and damping are those of the displacement (one damped mode
has the same exponent in all three).
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .band import band_gain, bandpass, dominant_frequency
from .band import uniform as _uniform
from .bandcheck import BAND_GAIN_WARN, peak_inside
from .bandcheck import above_noise as _above_noise
from .bandcheck import band_edge_check as _band_edge_check
from .bandcheck import check_band as _check_band
from .bandcheck import check_fit_in_band as _check_fit_in_band
from .bandcheck import no_mode_message as _no_mode
from .bandcheck import tail_indices as _tail
from .cycles import AmplitudeDependence, Backbone, signal_backbone
from .cycles import amplitude_dependence as _amplitude_dependence
from .cycles import backbone_from_extrema as _backbone
from .cycles import extrema as _extrema
from .cycles import finite_backbone as _finite_backbone
from .cycles import log_decrement as _log_decrement
from .cycles import min_gap as _min_gap
from .result import FitResult, Parameter, least_squares_fit
from .tracefile import KINDS, Trace, read_trace
from .tracefile import check_series as _check_series

__all__ = ["Trace", "Backbone", "AmplitudeDependence", "DecayAnalysis", "signal_backbone",
           "read_trace", "analyse_trace", "bandpass", "band_gain", "dominant_frequency",
           "KINDS", "DEFAULT_BAND_FRACTION", "BAND_GAIN_WARN"]

log = logging.getLogger(__name__)

#: default band: dominant peak frequency times (1 -+ this).
DEFAULT_BAND_FRACTION = 0.4


@dataclass(frozen=True)
class DecayAnalysis:
    """Outcome of :func:`analyse_trace`.

    Scalars: ``period_s`` (damped), ``frequency_hz`` (damped),
    ``natural_frequency_hz`` (w / 2 pi), ``damping_ratio``, ``x0`` (contract
    envelope convention, signal unit), ``residual_rms`` (signal unit),
    ``band_hz`` (used band or None), ``kind``, ``unit``.
    Arrays: ``t_s`` (n,) the fitted window, ``signal`` (n,) the fitted data
    (band-passed when a band was given), ``fitted`` (n,) the model curve,
    ``log_decrement`` / ``log_decrement_amplitude`` (c,) per cycle.
    ``fit`` holds the FitResult (``frequency_hz``, ``zeta``, ``a``, ``b``,
    ``offset``) with stderr; ``backbone`` and ``amplitude_dependence`` as
    documented in their classes. ``band_gain_range`` (min, max) is the
    band-pass gain over the backbone's frequencies when the backbone comes
    from the band-passed signal, else None.
    """

    period_s: float
    frequency_hz: float
    natural_frequency_hz: float
    damping_ratio: float
    x0: float
    phase_rad: float
    offset: float
    residual_rms: float
    band_hz: tuple | None
    kind: str
    unit: str
    t_s: np.ndarray
    signal: np.ndarray
    fitted: np.ndarray
    backbone: Backbone
    log_decrement: np.ndarray
    log_decrement_amplitude: np.ndarray
    amplitude_dependence: AmplitudeDependence | None
    fit: FitResult
    band_gain_range: tuple | None = None

    @property
    def period_stderr_s(self) -> float:
        f, sf = self.frequency_hz, self.fit.stderr("frequency_hz")
        return float(sf / f ** 2)

    @property
    def damping_ratio_stderr(self) -> float:
        return float(self.fit.stderr("zeta"))

    @property
    def omega_rad_s(self) -> float:
        """Undamped modal angular frequency w (rad/s)."""
        return 2.0 * math.pi * self.natural_frequency_hz

    def envelope(self, t_s: np.ndarray) -> np.ndarray:
        """Contract envelope ``x0 exp(-zeta w (t - t_start)) / sqrt(1 - zeta^2)``."""
        z = self.damping_ratio
        return (self.x0 * np.exp(-z * self.omega_rad_s * (np.asarray(t_s) - self.t_s[0]))
                / math.sqrt(1.0 - z * z))

    def to_record(self) -> dict:
        """The calibration record's ``measurement`` block for this decay."""
        out = {"period_s": self.period_s, "period_stderr_s": self.period_stderr_s,
               "frequency_hz": self.frequency_hz,
               "natural_frequency_hz": self.natural_frequency_hz,
               "damping_ratio": self.damping_ratio,
               "damping_ratio_stderr": self.damping_ratio_stderr,
               "x0": self.x0, "signal_kind": self.kind, "signal_unit": self.unit,
               "band_hz": list(self.band_hz) if self.band_hz else None,
               "residual_rms": self.residual_rms,
               "backbone": self.backbone.to_record(),
               "log_decrement": {"amplitude": self.log_decrement_amplitude.tolist(),
                                 "delta": self.log_decrement.tolist()}}
        dep = self.amplitude_dependence
        out["band_gain_range"] = list(self.band_gain_range) if self.band_gain_range else None
        out["amplitude_dependent"] = bool(dep.amplitude_dependent) if dep else None
        out["amplitude_dependence"] = dep.to_record() if dep else None
        if dep is not None and dep.amplitude_dependent:   # the line's zero-amplitude value
            out["damping_ratio_zero_amplitude"] = dep.zeta_0
        return out


# ----------------------------------------------------------------- analysis
def _sinusoid_fit(t: np.ndarray, y: np.ndarray, f0: float, z0: float, unit: str) -> FitResult:
    """Least squares of the damped sinusoid with offset on (t, y)."""
    tau = t - t[0]

    def basis(f, z):
        w = 2 * math.pi * f / math.sqrt(max(1 - z * z, 1e-12))
        e = np.exp(-z * w * tau)
        return e * np.cos(2 * math.pi * f * tau), e * np.sin(2 * math.pi * f * tau)

    c, s = basis(f0, z0)
    lin = np.linalg.lstsq(np.column_stack([c, s, np.ones_like(c)]), y, rcond=None)[0]

    def resid(p):
        c, s = basis(p[0], p[1])
        return p[2] * c + p[3] * s + p[4] - y

    def jac(p):
        f, z, a, b = p[:4]
        c, s = basis(f, z)
        w = 2 * math.pi * f / math.sqrt(1 - z * z)
        wt = 2 * math.pi * tau
        dc_df = -z * w / f * tau * c - wt * np.sin(2 * math.pi * f * tau) * np.exp(-z * w * tau)
        ds_df = -z * w / f * tau * s + wt * np.cos(2 * math.pi * f * tau) * np.exp(-z * w * tau)
        dzw_dz = 2 * math.pi * f / (1 - z * z) ** 1.5
        return np.column_stack([a * dc_df + b * ds_df,
                                -dzw_dz * tau * (a * c + b * s), c, s, np.ones_like(c)])

    span = abs(lin[0]) + abs(lin[1]) + np.ptp(y) + 1e-30
    params = [Parameter("frequency_hz", f0, min=0.5 * f0, max=1.5 * f0, unit="Hz"),
              Parameter("zeta", z0, min=-0.2, max=0.9, unit="1"),
              Parameter("a", lin[0], min=-10 * span, max=10 * span, unit=unit),
              Parameter("b", lin[1], min=-10 * span, max=10 * span, unit=unit),
              Parameter("offset", lin[2], unit=unit)]
    return least_squares_fit(resid, params, jac=jac, residual_unit=unit, xtol=1e-12,
                             ftol=1e-12, gtol=1e-12, max_nfev=400)


def analyse_trace(t_s: np.ndarray, x: np.ndarray, band: tuple[float, float] | None = None,
                  kind: str = "displacement", unit: str = "",
                  half_window: int = 2) -> DecayAnalysis:
    """Period, damping ratio and backbone of a free decay.

    Parameters
    ----------
    t_s : (n,) ndarray, s
        Strictly increasing sample times (resampled to uniform if jittery).
    x : (n,) ndarray
        Signal in ``unit`` (displacement, velocity or acceleration: ``kind``).
    band : (lo_hz, hi_hz), optional
        Mode to isolate. Default: the dominant spectral peak f_p with the
        band f_p (1 -+ 0.4); then the sinusoid is fitted to the raw signal.
    half_window : int
        Backbone points use 2*half_window+1 consecutive extrema (default 2:
        two cycles).

    Raises
    ------
    InputError
        Bad arrays, bad band, unknown kind, or the trace is not a decay
        (no oscillation well above the noise, fewer than 3 cycles, a
        growing or non-decaying amplitude).
    """
    if kind not in KINDS:
        raise InputError(f"unknown signal kind {kind!r}; use one of {list(KINDS)}")
    t = np.asarray(t_s, float)
    xv = np.asarray(x, float)
    _check_series(t, xv)
    t, xv, fs = _uniform(t, xv)
    if np.ptp(xv) == 0:
        raise InputError("not a decay: the trace is constant")
    given = band is not None
    if given:
        lo, hi = _check_band(band, fs)
        if not peak_inside(t, xv, (lo, hi)):
            raise InputError(_no_mode(t, xv, (lo, hi), "the spectrum has no peak inside it"))
    else:
        fp = dominant_frequency(t, xv)
        lo, hi = fp * (1 - DEFAULT_BAND_FRACTION), min(fp * (1 + DEFAULT_BAND_FRACTION), 0.45 * fs)
        if fp <= 0 or lo >= hi:
            raise InputError("not a decay: no oscillation found in the trace")
    try:
        return _analyse(t, xv, fs, (lo, hi), given, kind, unit, half_window)
    except InputError as exc:
        if given and str(exc).startswith("not a decay"):
            raise InputError(_no_mode(t, xv, (lo, hi), str(exc))) from None
        raise


def _analyse(t, xv, fs, band, given, kind, unit, half_window) -> DecayAnalysis:
    """:func:`analyse_trace` on a uniform trace once the band (Hz) is known."""
    lo, hi = band
    yf = bandpass(xv, fs, (lo, hi))
    trim = 4.0 / (hi - lo) if given else 0.0    # band-pass edge ringing, s
    keep = (t >= t[0] + trim) & (t <= t[-1] - trim)
    if keep.sum() < 20:
        raise InputError(f"trace too short ({t[-1] - t[0]:.3g} s) for the band {lo:.4g}:{hi:.4g} Hz")
    hw = max(1, int(round(fs / (8.0 * 0.5 * (lo + hi)))))   # +-1/8 period
    gap = _min_gap(fs, 0.5 * (lo + hi))
    tp, vp = _extrema(t[keep], yf[keep], half_width=hw, min_gap=gap)
    if tp.size < 6:
        raise InputError(f"not a decay: only {tp.size // 2} oscillation cycles found "
                         f"in the band {lo:.4g}:{hi:.4g} Hz")
    f0 = 0.5 / np.mean(np.diff(tp))
    mid = slice(tp.size // 4, max(tp.size // 4 + 3, 3 * tp.size // 4))
    delta, _ = _log_decrement(vp[mid])
    z0 = float(np.clip(np.median(delta) / (2 * math.pi), 1e-4, 0.5))
    step = max(1, int(fs / (40.0 * hi))) if given else 1   # band-limited: 40 samples/cycle do
    tw, yw = (t[keep][::step], yf[keep][::step]) if given else (t, xv)
    fit = _sinusoid_fit(tw, yw, f0, z0, unit)
    if given:
        _check_fit_in_band(fit, t, xv, (lo, hi))
        tp, vp = _above_noise(tp, vp, xv, fs, (lo, hi), _tail(keep))
    filtered = given                             # backbone from the band-passed signal?
    if given:                                    # band-passed residual is coloured:
        ratio = max(1.0, 0.5 * fs / step / (hi - lo))   # ~ samples per independent one
        fit = fit._rebuilt(fit.covariance * ratio, fit.budget)
    else:
        r2 = 1.0 - np.var(fit.residual) / np.var(xv)
        filtered = r2 < 0.9
        if r2 >= 0.9:                            # one dominant mode: refine on the raw signal
            tp, vp = _extrema(t, yf, raw=xv - fit.value("offset"), half_width=hw,
                              min_gap=gap)
        else:                                    # several modes: filtered, edges trimmed
            trim = 4.0 / (hi - lo)
            keep = (t >= t[0] + trim) & (t <= t[-1] - trim)
            tp, vp = _extrema(t[keep], yf[keep], half_width=hw, min_gap=gap)
            tp, vp = _above_noise(tp, vp, xv, fs, (lo, hi), _tail(keep))
            log.warning("the trace holds more than one mode (R^2 %.2f of one damped "
                        "sinusoid); consider --band", r2)
        if tp.size < 6:
            raise InputError(f"not a decay: only {tp.size // 2} oscillation cycles found")
    delta, damp = _log_decrement(vp)
    an = _assemble(fit, tw, yw, tp, vp, delta, damp, (lo, hi) if given else None,
                   kind, unit, half_window)
    return _band_edge_check(an, fs, (lo, hi)) if filtered else an


def _warn(fit: FitResult, msg: str) -> FitResult:
    log.warning(msg)
    return fit.with_warning(msg)


def _assemble(fit, tw, yw, tp, vp, delta, damp, band, kind, unit, half_window) -> DecayAnalysis:
    f, z = fit.value("frequency_hz"), fit.value("zeta")
    a, b, c = fit.value("a"), fit.value("b"), fit.value("offset")
    amp0 = math.hypot(a, b)
    fitted = fit.residual + yw
    rms = fit.rms
    if not amp0 > 3.0 * rms:
        raise InputError(f"not a decay: the fitted oscillation ({amp0:.3g} {unit}) is not "
                         f"well above the residual ({rms:.3g} {unit})".replace("  ", " "))
    zse = fit.stderr("zeta")
    if not all(math.isfinite(v) for v in (f, z, a, b, c, zse, fit.stderr("frequency_hz"))):
        raise InputError(f"the damped-sinusoid fit does not determine the decay (frequency "
                         f"{f:.4g} Hz, damping ratio {z:.3g} +- {zse:.2g}): the trace holds no "
                         "resolvable decay" + (f" in the band {band[0]:.4g}:{band[1]:.4g} Hz"
                                               if band else ""))
    if not (z > 0 and z > 2 * zse):
        raise InputError(f"not a decay: the amplitude does not decrease (damping ratio "
                         f"{z:.3g} +- {zse:.2g})")
    wn = 2 * math.pi * f / math.sqrt(1 - z * z)
    x0 = amp0 * math.sqrt(1 - z * z)
    phase = math.atan2(-b, a)
    bb, dropped = _finite_backbone(_backbone(tp, vp, half_window))
    ok = np.isfinite(delta) & np.isfinite(damp)
    delta, damp = delta[ok], damp[ok]
    dep = _amplitude_dependence(delta, damp)
    if dep is not None and not all(math.isfinite(v) for v in (
            dep.zeta_0, dep.slope, dep.slope_stderr, dep.p_value, dep.relative_change)):
        dep = None
        fit = _warn(fit, "the amplitude-dependence test of the per-cycle damping failed "
                         "(non-finite slope); it is left out of the record")
    if dropped or not ok.all():
        fit = _warn(fit, f"{dropped} backbone point(s) and {int((~ok).sum())} per-cycle log "
                         "decrement(s) were not finite and are left out")
    log.info("decay: f_d %.6g Hz, zeta %.4g, %d backbone points", f, z, bb.t_s.size)
    return DecayAnalysis(period_s=1.0 / f, frequency_hz=f, natural_frequency_hz=wn / (2 * math.pi),
                         damping_ratio=z, x0=x0, phase_rad=phase, offset=c, residual_rms=rms,
                         band_hz=band, kind=kind, unit=unit, t_s=tw, signal=yw, fitted=fitted,
                         backbone=bb, log_decrement=delta, log_decrement_amplitude=damp,
                         amplitude_dependence=dep, fit=fit)
