"""Isolating one mode of a decay trace: spectral peak, zero-phase band-pass, its gain.

Also the checks around a band: is there a mode in it (:func:`peak_inside`,
:func:`no_mode_message` naming the spectrum's strongest peaks), how large is
the in-band noise (:func:`side_band_rms`) and where the isolated mode sinks
into it (:func:`above_noise`).

Used by :mod:`matcal.fit.trace`. The band-pass is a Butterworth filter in
second-order sections run forward and backward (``sosfiltfilt``): zero phase,
the section's magnitude squared, free of the round-off a transfer-function
([b, a]) form suffers when the band is a small fraction of the sampling rate.
"""
from __future__ import annotations

import logging

import numpy as np

from ..errors import InputError

#: a mode's spectral peak stands at least this many times above the spectrum's median.
PEAK_OVER_FLOOR = 5.0
#: extrema of the isolated mode count while their running median exceeds this
#: many times the in-band noise (RMS beside the band): later ones are noise.
NOISE_FACTOR = 5.0

_log = logging.getLogger(__name__)

__all__ = ["dominant_frequency", "bandpass", "band_gain", "uniform", "check_band",
           "side_band_rms", "spectral_peaks", "peak_inside",
           "no_mode_message", "tail_indices", "above_noise", "PEAK_OVER_FLOOR", "NOISE_FACTOR"]


def uniform(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Resample onto a uniform grid when sampling jitters by more than 1 %."""
    dt = np.diff(t)
    step = float(np.median(dt))
    if np.max(np.abs(dt - step)) <= 0.01 * step:
        return t, x, 1.0 / step
    tu = np.arange(t[0], t[-1] + 0.5 * step, step)
    tu = tu[tu <= t[-1]]
    return tu, np.interp(tu, t, x), 1.0 / step


def dominant_frequency(t_s: np.ndarray, x: np.ndarray, fmin_hz: float | None = None) -> float:
    """Frequency (Hz) of the largest spectral peak above ``fmin_hz``.

    Hann window, 8x zero padding, parabolic peak refinement; ``fmin_hz``
    defaults to 2 / duration (so a drift is not taken for a mode).
    """
    t, y, fs = uniform(np.asarray(t_s, float), np.asarray(x, float))
    y = y - np.mean(y)
    n = 8 * y.size
    spec = np.abs(np.fft.rfft(y * np.hanning(y.size), n))
    f = np.fft.rfftfreq(n, 1.0 / fs)
    fmin = 2.0 / (t[-1] - t[0]) if fmin_hz is None else fmin_hz
    spec[f < fmin] = 0.0
    k = int(np.argmax(spec))
    if 0 < k < spec.size - 1:
        a, b, c = np.log(spec[k - 1:k + 2] + 1e-300)
        den = a - 2 * b + c
        k = k + (0.5 * (a - c) / den if den < 0 else 0.0)
    return float(k * fs / n)


def bandpass(x: np.ndarray, fs_hz: float, band_hz: tuple[float, float], order: int = 3) -> np.ndarray:
    """Zero-phase Butterworth band-pass (``sosfiltfilt``) of ``x`` (n,)."""
    from scipy.signal import butter, sosfiltfilt

    lo, hi = band_hz
    sos = butter(order, [lo, hi], btype="bandpass", fs=fs_hz, output="sos")
    return sosfiltfilt(sos, x - np.mean(x))


def band_gain(f_hz: np.ndarray, fs_hz: float, band_hz: tuple[float, float],
              order: int = 3) -> np.ndarray:
    """Amplitude gain of :func:`bandpass` at ``f_hz`` (any shape, Hz).

    The zero-phase filter passes the Butterworth section twice, so the steady
    gain is ``|H(exp(2 pi i f / fs))|^2`` (1 at the band centre, 0.5 at the
    corners).
    """
    from scipy.signal import butter, sosfreqz

    f = np.asarray(f_hz, float)
    sos = butter(order, list(band_hz), btype="bandpass", fs=fs_hz, output="sos")
    _, h = sosfreqz(sos, worN=f.ravel(), fs=fs_hz)
    return (np.abs(h) ** 2).reshape(f.shape)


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


def spectral_peaks(t_s: np.ndarray, x: np.ndarray, n: int = 3,
                   fmin_hz: float | None = None) -> list[tuple[float, float]]:
    """The ``n`` strongest spectral peaks: [(frequency Hz, relative amplitude 0-1), ...].

    Hann-windowed amplitude spectrum above ``fmin_hz`` (default 2 / duration,
    as :func:`dominant_frequency`); peaks at least 0.25 % of the Nyquist
    frequency apart, strongest first, amplitude relative to the strongest.
    """
    from scipy.signal import find_peaks

    t, y, fs = uniform(np.asarray(t_s, float), np.asarray(x, float))
    y = y - np.mean(y)
    spec = np.abs(np.fft.rfft(y * np.hanning(y.size)))
    f = np.fft.rfftfreq(y.size, 1.0 / fs)
    fmin = 2.0 / (t[-1] - t[0]) if fmin_hz is None else fmin_hz
    spec[f < fmin] = 0.0
    if not spec.any():
        return []
    pk, _ = find_peaks(spec, distance=max(3, spec.size // 400))
    pk = pk[np.argsort(spec[pk])[::-1][:n]]
    return [(float(f[k]), float(spec[k] / spec[pk[0]])) for k in pk]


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
