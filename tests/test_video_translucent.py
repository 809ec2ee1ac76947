"""matcal.video.translucent: the end of a translucent strip's lightened band, without NumPy warnings.

The tip is located on synthetic band/rim profiles whose rim position we set,
and on the bundled Ecoflex decay video, where some frames used to make NumPy
warn "Mean of empty slice" (no paper sampled beyond the end rim).
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from conftest import DATA, SPECIMENS
from matcal.specimen import load_specimen
from matcal.video.strip import tip_translucent


def _samplers(end_px, rim_px, rim_sigma_px=1.0):
    """Band and rim along +x: lightening ~1 before ``end_px``, 0 after; a Gaussian rim at ``rim_px``."""
    def sample_L(pts):
        x = pts[..., 0]
        return 0.5 * (1.0 - np.tanh((x - end_px) / 0.8))

    def sample_E(pts):
        x = pts[..., 0]
        return 0.1 + np.exp(-0.5 * ((x - rim_px) / rim_sigma_px) ** 2)

    return sample_L, sample_E


def _no_runtime_warning(fn, *args, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn(*args, **kw)
    runtime = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert runtime == [], runtime
    return out


@pytest.mark.parametrize("w_exp", [6.0, 10.0])
@pytest.mark.parametrize("end_w, rim_offset_px", [(0.5, 0.3), (1.2, -0.4), (1.7, 0.37)])
def test_tip_on_the_end_rim_refined(w_exp, end_w, rim_offset_px):
    """Band end well inside the sampled window: the rim centroid, sub-sample accurate."""
    end = end_w * w_exp
    rim = end + rim_offset_px
    c, d = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    tip = _no_runtime_warning(tip_translucent, *_samplers(end, rim), c, d, w_exp)
    assert tip is not None
    assert abs(tip[1]) < 1e-9
    # the centroid over +-1 px of a 1 px Gaussian is pulled towards the nearest sample,
    # by less than half the 0.25 px sample spacing
    assert abs(tip[0] - rim) < 0.1


@pytest.mark.parametrize("w_exp", [6.0, 10.0])
@pytest.mark.parametrize("end_w", [2.15, 2.4, 2.6])
def test_tip_when_band_ends_near_the_window_end(w_exp, end_w):
    """Band end more than 2 widths past the axis point: no paper beyond the rim is sampled.

    This used to emit "Mean of empty slice"; now the tip is the rim's peak sample.
    """
    end = end_w * w_exp
    rim = end + 0.2
    c, d = np.array([3.0, -2.0]), np.array([0.6, 0.8])
    sL, sE = _samplers(end, rim)

    def along(f):                       # the same profiles along the tilted axis
        return lambda pts: f(np.stack([(pts - c) @ d, (pts - c) @ [-0.8, 0.6]], axis=-1))

    tip = _no_runtime_warning(tip_translucent, along(sL), along(sE), c, d, w_exp)
    assert tip is not None
    s = (tip - c) @ d
    assert abs((tip - c) @ np.array([-d[1], d[0]])) < 1e-9
    assert abs(s - rim) <= 0.125 + 1e-9          # half the 0.25 px sample spacing


def test_tracking_the_bundled_translucent_decay_emits_no_runtime_warning():
    """The first 125 frames of the bundled Ecoflex decay include a frame that used to warn."""
    from matcal.video.track import track_tip
    spec = load_specimen(SPECIMENS / "ecoflex30_decay63.toml")
    df = _no_runtime_warning(track_tip, DATA / "ecoflex30_decay63.mp4", spec=spec, max_frames=125)
    assert len(df) == 125 and df.attrs["look"] == "translucent"
    ok = df["quality"] > 0
    assert ok.mean() > 0.9
    # the free swing stays within a few mm of the hanging line, below the clamp
    assert np.all(np.abs(df.loc[ok, "x_mm"]) < 30)
    assert np.all(df.loc[ok, "y_mm"] < -0.8 * spec.geometry.free_length_mm)


class _GridCamera:
    """Paper mm = px * mm_per_px (no lens): enough for the shifted copies of the paper."""

    def __init__(self, mm_per_px):
        self.mm_per_px, self.pitch_mm = mm_per_px, 1.0

    def px_to_mm(self, px):
        return np.asarray(px, float) * self.mm_per_px

    def mm_to_px(self, mm):
        return np.asarray(mm, float) / self.mm_per_px


def _grid_with_strip(strip_bgr, alpha=0.5, x0=200, width=16, pitch=8):
    """Graph paper (1 px minor lines, 2 px major ones every 10) with a vertical translucent
    strip over ``x0 .. x0 + width`` px that runs along a major line."""
    h, w = 300, 480
    paper = np.array([215.0, 230.0, 236.0])
    ink = np.array([0.45, 0.75, 0.95])                    # blue ink: transmits blue
    dark = np.zeros((h, w))
    dark[:, ::pitch] = 0.5
    dark[::pitch, :] = 0.5
    for k in range(0, w, 10 * pitch):
        dark[:, k:k + 2] = 0.9
    for k in range(0, h, 10 * pitch):
        dark[k:k + 2, :] = 0.9
    img = paper * (1.0 - dark[..., None] * (1.0 - ink))
    band = (np.arange(w) >= x0) & (np.arange(w) < x0 + width)
    img[:, band] = (1 - alpha) * img[:, band] + alpha * np.asarray(strip_bgr, float)
    noise = np.random.default_rng(3).normal(0.0, 1.0, img.shape)
    return np.clip(img + noise, 0, 255).astype(np.uint8), band


@pytest.mark.parametrize("strip_bgr", [(215, 230, 236), (236, 238, 238)])
def test_attenuation_shows_a_strip_along_a_grid_line(strip_bgr):
    """A 50 % translucent strip keeps half the darkness of the lines behind it, whatever
    its colour against the paper's (the same colour: no lightening at all), also where it
    hangs along a major line: the attenuation is ~0.5 on it and ~0 on the open paper."""
    from matcal.video.translucent import attenuation
    img, band = _grid_with_strip(strip_bgr, x0=156)          # the major line at x = 160
    A = attenuation(img, _GridCamera(0.125), 16.0)
    cols = np.arange(img.shape[1])
    inside = (cols >= 160) & (cols < 168)
    outside = ((cols > 190) & (cols < 400)) | ((cols > 90) & (cols < 130))
    rows = slice(40, 260)
    assert 0.4 < float(np.median(A[rows][:, inside])) < 0.75
    assert float(np.median(np.abs(A[rows][:, outside]))) < 0.05
