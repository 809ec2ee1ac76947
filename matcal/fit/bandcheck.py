"""Checks around a band: a mode in it, the in-band noise, the fit's and the backbone's place.

- :func:`check_band` -- a band ``LO:HI`` that the trace's sampling can hold;
- :func:`peak_inside` / :func:`no_mode_message` -- is there a mode in the
  band (a spectral peak inside, well above the local floor), and if not, one
  line naming the spectrum's strongest peaks;
- :func:`check_fit_in_band` -- the band-passed damped-sinusoid fit is a mode
  of the band (frequency inside, bandwidth narrower than the band);
- the backbone's **noise cut**: :func:`side_band_rms` (the in-band noise a
  white measurement noise leaves, from the bands beside it) and
  :func:`above_noise` (extrema end where the isolated mode sinks into it);
- :func:`band_edge_check` -- the two-pass gain of the band-pass at the
  backbone's frequencies: when a mode whose frequency changes with
  amplitude reaches the sloping part of the band (gain below
  :data:`BAND_GAIN_WARN`), the changing gain reads as a changed decay rate,
  so the analysis warns (widen the band). This is the effect that biases a
  narrow-band analysis of the LMS record (docs/validation.md section 2).
"""
from __future__ import annotations

import dataclasses
import logging

import numpy as np

from ..errors import InputError
from .band import band_gain, bandpass, spectral_peaks, uniform

__all__ = ["check_band", "side_band_rms", "peak_inside", "no_mode_message", "tail_indices",
           "above_noise", "check_fit_in_band", "band_edge_check", "PEAK_OVER_FLOOR",
           "NOISE_FACTOR", "BAND_GAIN_WARN"]

#: a mode's spectral peak stands at least this many times above the spectrum's median.
PEAK_OVER_FLOOR = 5.0
#: extrema of the isolated mode count while their running median exceeds this
#: many times the in-band noise (RMS beside the band): later ones are noise.
NOISE_FACTOR = 5.0
#: warn when the band-pass gain at a backbone frequency falls below this.
BAND_GAIN_WARN = 0.95

_log = logging.getLogger(__name__)


def check_band(band, fs: float) -> tuple[float, float]:
    lo, hi = float(band[0]), float(band[1])
    if not (0 < lo < hi):
        raise InputError(f"bad band {lo}:{hi} Hz: need 0 < LO < HI")
    if hi >= 0.5 * fs:
        raise InputError(f"bad band {lo}:{hi} Hz: HI must be below the Nyquist "
                         f"frequency {0.5 * fs:.4g} Hz of this trace")
    return lo, hi


def side_band_rms(x: np.ndarray, fs_hz: float, band_hz: tuple[float, float],
                  sel: np.ndarray | slice = slice(None)) -> float | None:
    """RMS of ``x`` band-passed in the bands of equal width beside ``band_hz``.

    The smaller of the two (lower: ``lo - w .. lo``, upper: ``hi .. hi + w``,
    ``w = hi - lo``; each only where it fits between 0 and Nyquist) over the
    samples ``sel``: the in-band noise a white measurement noise would leave
    (another mode in one side band does not raise it). None when neither fits.
    """
    lo, hi = band_hz
    w = hi - lo
    vals = []
    for b in ((lo - w, lo), (hi, hi + w)):
        if b[0] > 0 and b[1] < 0.45 * fs_hz:
            y = bandpass(x, fs_hz, b)[sel]
            vals.append(float(np.sqrt(np.mean(y * y))))
    return min(vals) if vals else None


def peak_inside(t_s: np.ndarray, x: np.ndarray, band_hz: tuple[float, float]) -> bool:
    """Whether the spectrum of ``x`` has a peak inside ``band_hz`` (a mode to isolate).

    Hann window, 4x zero padding. True when the largest amplitude between
    ``lo`` and ``hi`` is an interior local maximum at least 10 % above the
    spectrum at both band edges and :data:`PEAK_OVER_FLOOR` times above the
    spectrum's median from ``lo - w`` to ``hi + w`` (``w = hi - lo``; the
    local floor: noise, or the tails of strong modes elsewhere). A band holding only the sloping
    flank of a mode outside it has its maximum at an edge; one holding only
    noise has no maximum far above the floor (the largest of a few hundred
    noise bins is ~4 times their median).
    """
    t, y, fs = uniform(np.asarray(t_s, float), np.asarray(x, float))
    y = y - np.mean(y)
    n = 4 * y.size
    spec = np.abs(np.fft.rfft(y * np.hanning(y.size), n))
    f = np.fft.rfftfreq(n, 1.0 / fs)
    lo, hi = band_hz
    sel = np.flatnonzero((f >= lo) & (f <= hi))
    if sel.size < 3:
        return bool(sel.size and spec[sel].max() > 0)
    s = spec[sel]
    k = int(np.argmax(s))
    w = hi - lo
    near = (f >= max(lo - w, 2.0 / (t[-1] - t[0]))) & (f <= hi + w)
    floor = float(np.median(spec[near]))
    return bool(0 < k < s.size - 1 and s[k] > 1.1 * max(s[0], s[-1])
                and s[k] > PEAK_OVER_FLOOR * floor)


def no_mode_message(t, x, band, why: str) -> str:
    """One line: no mode in ``band``, and where the spectrum's strongest peaks are."""
    peaks = spectral_peaks(t, x, n=3)
    where = ", ".join(f"{f:.4g} Hz" for f, _ in peaks) or "none found"
    return (f"no mode in the band {band[0]:.4g}:{band[1]:.4g} Hz ({why}); the spectrum's "
            f"strongest peaks are at {where}")


def tail_indices(keep: np.ndarray) -> np.ndarray:
    """Sample indices of the last quarter of the analysed window ``keep`` (bool mask)."""
    idx = np.flatnonzero(keep)
    return idx[3 * idx.size // 4:]


def above_noise(tp, vp, x, fs, band, tail: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Extrema before the isolated mode sinks into the in-band noise.

    Noise: :func:`side_band_rms` of ``x`` over the samples ``tail`` (the
    last quarter of the analysed window, where a decay recorded to its end
    is smallest). The extrema end at the first whose running median of five
    |extrema| falls below :data:`NOISE_FACTOR` times it.
    """
    if tp.size < 5:
        return tp, vp
    sigma = side_band_rms(x, fs, band, sel=tail)
    if sigma is None or not sigma > 0:
        return tp, vp
    from scipy.ndimage import median_filter
    med = median_filter(np.abs(vp), size=5, mode="nearest")
    low = np.flatnonzero(med < NOISE_FACTOR * sigma)
    if low.size == 0:
        return tp, vp
    n = int(low[0])
    _log.info("backbone: %d of %d extrema below %g x the in-band noise (%.3g) dropped",
              tp.size - n, tp.size, NOISE_FACTOR, sigma)
    return tp[:n], vp[:n]


def check_fit_in_band(fit, t, x, band) -> None:
    """The band-passed fit (a FitResult with ``frequency_hz`` and ``zeta``) must be a
    mode of the band: frequency inside, bandwidth narrower.

    A damped sinusoid fitted to a band holding no mode takes the leakage of
    one outside (its frequency lands outside the band) or the filter's own
    ringing (a half-power bandwidth ``2 zeta f`` as wide as the band).
    """
    lo, hi = band
    f, z = fit.value("frequency_hz"), fit.value("zeta")
    if not (lo <= f <= hi):
        raise InputError(no_mode_message(t, x, band, f"the fitted oscillation is at {f:.4g} Hz"))
    if not (2.0 * abs(z) * f < hi - lo):
        raise InputError(no_mode_message(t, x, band, f"the fitted damping ratio {z:.3g} is as "
                                                     "wide as the band: the filter's own ringing"))


def band_edge_check(an, fs: float, band: tuple[float, float]):
    """``an`` (a DecayAnalysis) with the band-pass gain over its backbone frequencies
    recorded (``band_gain_range``); a warning when they reach a band edge."""
    f = an.backbone.frequency_hz
    if f.size == 0:
        return an
    g = band_gain(f, fs, band)
    rng = (float(g.min()), float(g.max()))
    fit = an.fit
    if rng[0] < BAND_GAIN_WARN:
        f_edge = float(f[int(np.argmin(g))])
        msg = (f"the mode reaches the sloping edge of the band {band[0]:.4g}:{band[1]:.4g} Hz "
               f"(gain {rng[0]:.2f} at {f_edge:.4g} Hz): the backbone damping ratio is biased "
               f"where its frequency changes; widen the band")
        _log.warning(msg)
        fit = fit.with_warning(msg)
    return dataclasses.replace(an, band_gain_range=rng, fit=fit)
