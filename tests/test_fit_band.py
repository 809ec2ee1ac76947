"""matcal.fit.band: the zero-phase band-pass and its gain."""
from __future__ import annotations

import math

import numpy as np
import pytest

from matcal.fit.band import band_gain, bandpass, dominant_frequency

BANDS = [((143.9, 163.9), 51200.0), ((148.9, 158.9), 51200.0), ((1.5, 3.5), 60.0)]


@pytest.mark.parametrize("band,fs", BANDS)
def test_band_gain_is_half_at_the_corners_and_one_at_the_centre(band, fs):
    """Butterworth: |H| = 1/sqrt(2) at the corners, 1 at the (pre-warped) centre; two passes."""
    lo, hi = band
    centre = fs / math.pi * math.atan(math.sqrt(math.tan(math.pi * lo / fs)
                                                * math.tan(math.pi * hi / fs)))
    g = band_gain(np.array([lo, hi, centre]), fs, band)
    np.testing.assert_allclose(g, [0.5, 0.5, 1.0], rtol=1e-6)
    assert band_gain(0.5 * lo, fs, band) < 0.02 and band_gain(2.0 * hi, fs, band) < 0.02


@pytest.mark.parametrize("band,fs", BANDS)
def test_bandpass_of_a_steady_sinusoid_has_the_band_gain(band, fs):
    lo, hi = band
    t = np.arange(0.0, 60.0 / (hi - lo) + 200.0 / lo, 1.0 / fs)   # many filter memories
    for f in (lo - 0.1 * (hi - lo), lo + 0.15 * (hi - lo), 0.5 * (lo + hi), hi):
        y = bandpass(np.cos(2 * np.pi * f * t), fs, band)
        mid = slice(t.size // 3, 2 * t.size // 3)
        amp = 0.5 * np.ptp(y[mid])
        assert amp == pytest.approx(float(band_gain(f, fs, band)), rel=2e-3, abs=1e-4)


def test_dominant_frequency_picks_the_largest_peak():
    fs = 5000.0
    t = np.arange(0.0, 2.0, 1 / fs)
    x = 3.0 * np.sin(2 * np.pi * 151.3 * t) + np.sin(2 * np.pi * 556.0 * t) + 0.2
    assert dominant_frequency(t, x) == pytest.approx(151.3, rel=1e-3)


# ------------------------------------------------- peaks, side bands
def _two_modes(fs=5000.0, dur=2.0, noise=0.05, seed=0):
    t = np.arange(0.0, dur, 1 / fs)
    x = (np.exp(-3.0 * t) * np.cos(2 * np.pi * 151.0 * t)
         + 10.0 * np.exp(-8.0 * t) * np.cos(2 * np.pi * 556.0 * t)
         + noise * np.random.default_rng(seed).standard_normal(t.size))
    return t, x


def test_spectral_peaks_strongest_first():
    from matcal.fit.band import spectral_peaks
    t, x = _two_modes()
    (f1, a1), (f2, a2), (f3, a3) = spectral_peaks(t, x, n=3)
    assert sorted([f1, f2]) == pytest.approx([151.0, 556.0], abs=1.0)
    assert a1 == 1.0 and 0 < a3 <= a2 < 1 and a3 < 0.1    # the third is noise


@pytest.mark.parametrize("band,inside", [((140.0, 160.0), True), ((540.0, 570.0), True),
                                         ((600.0, 700.0), False), ((500.0, 540.0), False),
                                         ((200.0, 300.0), False)])
def test_peak_inside(band, inside):
    from matcal.fit.band import peak_inside
    t, x = _two_modes()
    assert peak_inside(t, x, band) is inside


def test_side_band_rms_is_the_in_band_white_noise():
    from matcal.fit.band import side_band_rms
    fs, sigma = 5000.0, 0.05
    t, x = _two_modes(noise=sigma, dur=8.0)
    tail = np.flatnonzero(t > 6.0)                 # both modes below 1e-20 of the noise there
    expected = sigma * np.sqrt(2 * 20.0 / fs)      # white noise through a 20 Hz band
    assert side_band_rms(x, fs, (141.0, 161.0), tail) == pytest.approx(expected, rel=0.25)
    # neither side band fits between 0 and 0.45 fs
    assert side_band_rms(np.random.default_rng(1).standard_normal(600), 60.0, (5.0, 20.0)) is None
