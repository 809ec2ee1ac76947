"""Isolating one mode of a decay trace: spectral peak, zero-phase band-pass, its gain.

The checks around a band (is there a mode in it, the in-band noise, where
the isolated mode sinks into it, the fit's and the backbone's place in the
band) are :mod:`matcal.fit.bandcheck`; their names stay importable from here.

Used by :mod:`matcal.fit.trace`. The band-pass is a Butterworth filter in
second-order sections run forward and backward (``sosfiltfilt``): zero phase,
the section's magnitude squared, free of the round-off a transfer-function
([b, a]) form suffers when the band is a small fraction of the sampling rate.
"""
from __future__ import annotations

import numpy as np

__all__ = ["dominant_frequency", "bandpass", "band_gain", "uniform", "spectral_peaks"]

#: names defined in :mod:`matcal.fit.bandcheck`, served from here as before.
_CHECKS = ("check_band", "side_band_rms", "peak_inside", "no_mode_message", "tail_indices",
           "above_noise", "PEAK_OVER_FLOOR", "NOISE_FACTOR")


def __getattr__(name):
    if name in _CHECKS:
        from . import bandcheck
        return getattr(bandcheck, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
