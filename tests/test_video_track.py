"""matcal.video.track on a synthetic decay video (matcal.synth truth, lossless FFV1)."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from matcal.errors import InputError
from matcal.synth import default_camera, render_decay
from matcal.video.io import open_media
from matcal.video.track import save_trace, track_tip
from conftest import make_specimen

PERIOD_S, AMP_MM, FPS = 0.425, 6.0, 60.0


def _swing_shapes(spec, t, n=80):
    """Inextensible hanging strip swinging in a fixed shape, tip x = A cos(2 pi t / T)."""
    L = spec.geometry.free_length_mm
    s = np.linspace(0, L, n)
    phi = 1 - np.cos(np.pi * s / (2 * L))
    ds = np.diff(s, prepend=0.0)
    out = []
    for ti in t:
        x = AMP_MM * np.cos(2 * np.pi * ti / PERIOD_S) * phi
        th = np.arctan(np.gradient(x, s))
        xx, yy = np.cumsum(np.sin(th) * ds), -np.cumsum(np.cos(th) * ds)
        out.append(np.column_stack([xx - xx[0], yy - yy[0]]))
    return np.array(out)


@pytest.fixture(scope="module")
def decay(tmp_path_factory):
    spec = make_specimen("decay")
    t = np.arange(0, 1.05, 1 / 1200)
    out = tmp_path_factory.mktemp("track") / "decay.avi"
    cam = default_camera(spec, width_px=640, height_px=480, tilt_x_deg=4.0, k1=-0.1)
    truth = render_decay(spec, t, _swing_shapes(spec, t), out, fps=FPS, camera=cam, seed=2)
    calls = []
    df = track_tip(out, spec=spec, stations_mm=[45.0],
                   progress=lambda done, total: calls.append((done, total)))
    return spec, truth, df, calls, out


def test_trace_matches_truth(decay):
    spec, truth, df, _, _ = decay
    assert list(df.columns[:4]) == ["t_s", "x_mm", "y_mm", "quality"]
    assert len(df) == len(truth.t_s)
    np.testing.assert_allclose(df.t_s, truth.t_s - truth.t_s[0], atol=1e-6)
    ex = df.x_mm.to_numpy() - truth.tip_mm[:, 0]
    ey = df.y_mm.to_numpy() - truth.tip_mm[:, 1]
    assert np.all(np.isfinite(ex)) and df.quality.min() > 0.5
    # tip-trace noise (random part) <= 0.02 mm RMS; systematic offset small
    assert np.std(ex) <= 0.02 and np.std(ey) <= 0.03
    assert abs(np.mean(ex)) < 0.05 and abs(np.mean(ey)) < 0.1
    # lab frame: hangs down from the clamp edge, y up
    assert df.y_mm.mean() == pytest.approx(-spec.geometry.free_length_mm, abs=0.5)
    assert df.attrs["camera"]["mm_per_px"] == df.attrs["mm_per_px"] > 0
    assert df.attrs["dropped_frames"] == [] and df.attrs["duplicated_frames"] == []


def sinusoid_start(t, x):
    """Start (a, T, phase, c) for ``a cos(2 pi t / T + phase) + c`` from the data, not the truth.

    T from the mean zero-crossing spacing; amplitude, phase and offset from the
    linear least-squares fit of ``A cos + B sin + c`` at that T (so the
    nonlinear fit starts in the right lobe of every parameter).
    """
    z = t[:-1][np.diff(np.sign(x - x.mean())) != 0]
    T0 = 2 * np.mean(np.diff(z))
    w = 2 * np.pi * t / T0
    A, B, c = np.linalg.lstsq(np.column_stack([np.cos(w), np.sin(w), np.ones_like(t)]), x,
                              rcond=None)[0]
    return [np.hypot(A, B), T0, np.arctan2(-B, A), c]


def test_period_recovered(decay):
    """Period of the synthetic sinusoid from the tracked trace within 0.05 %."""
    from scipy.optimize import curve_fit
    _, _, df, _, _ = decay
    t, x = df.t_s.to_numpy(), df.x_mm.to_numpy()

    def model(t, a, T, ph, c):
        return a * np.cos(2 * np.pi * t / T + ph) + c

    p, _ = curve_fit(model, t, x, p0=sinusoid_start(t, x))
    assert abs(p[1] / PERIOD_S - 1) <= 5e-4
    assert abs(p[0]) == pytest.approx(AMP_MM, rel=0.01)


def test_station_column(decay):
    _, truth, df, _, _ = decay
    c = truth.centerlines_mm                              # (nf, n, 2) lab frame
    s = np.concatenate([np.zeros((len(c), 1)),
                        np.cumsum(np.hypot(*np.diff(c, axis=1).transpose(2, 0, 1)), axis=1)], axis=1)
    xs = np.array([np.interp(45.0, s[i], c[i, :, 0]) for i in range(len(c))])
    # read along the first-frame normal: lateral position within the small-slope error
    assert np.sqrt(np.mean((df["x_s45_mm"].to_numpy() - xs) ** 2)) < 0.05


def test_progress_and_csv(decay, tmp_path):
    _, _, df, calls, media = decay
    n = open_media(media).n_frames
    assert calls[-1] == (len(df), n) and [c[0] for c in calls] == list(range(1, len(df) + 1))
    p = tmp_path / "trace.csv"
    save_trace(df, p)
    back = pd.read_csv(p)
    assert list(back.columns) == list(df.columns)
    np.testing.assert_allclose(back.x_mm, df.x_mm, atol=1e-6)


def test_bad_media(tmp_path):
    with pytest.raises(InputError):
        track_tip(tmp_path / "none.mp4", spec=make_specimen("decay"))
    with pytest.raises(InputError):
        track_tip(tmp_path / "none.mp4")


@pytest.mark.slow
def test_lossy_video_tip_noise(tmp_path):
    """MPEG-4 (mp4v) compression: the tip trace stays within 0.05 mm RMS at 1280x720."""
    spec = make_specimen("decay")
    t = np.arange(0, 1.05, 1 / 1200)
    out = tmp_path / "decay.mp4"
    cam = default_camera(spec, width_px=1280, height_px=720)
    truth = render_decay(spec, t, _swing_shapes(spec, t), out, fps=FPS, camera=cam, seed=4)
    df = track_tip(out, spec=spec)
    ex = df.x_mm.to_numpy() - truth.tip_mm[:, 0]
    assert np.std(ex) <= 0.05 and abs(np.mean(ex)) < 0.05


@pytest.fixture(scope="module")
def translucent_decay(tmp_path_factory):
    """Ecoflex 30 (translucent white) strip hanging along the u = 0 major grid line."""
    from matcal.specimen import load_specimen
    from conftest import SPECIMENS
    spec = load_specimen(SPECIMENS / "ecoflex30_decay63.toml")
    t = np.arange(0, 1.2, 1 / 1200)
    out = tmp_path_factory.mktemp("track_eco") / "eco.avi"
    cam = default_camera(spec, width_px=800, height_px=450)
    truth = render_decay(spec, t, _swing_shapes(spec, t), out, fps=FPS, camera=cam, seed=5)
    return spec, truth, track_tip(out, spec=spec)


def test_translucent_along_grid_line(translucent_decay):
    """The faint strip straddling a major line is followed to its tip in (almost) every frame.

    Measured at 800x450 (0.19 mm/px): tip found in 94 % of the frames, x error
    -0.06 +- 0.11 mm, y error 0.07 +- 0.04 mm (RMS 0.13 / 0.08 mm) -- looser
    than for an opaque strip (bounds below leave a margin over those figures).
    """
    spec, truth, df = translucent_decay
    ok = np.isfinite(df.x_mm.to_numpy())
    ex = df.x_mm.to_numpy()[ok] - truth.tip_mm[ok, 0]
    ey = df.y_mm.to_numpy()[ok] - truth.tip_mm[ok, 1]
    assert ok.mean() >= 0.9
    assert df.y_mm[ok].mean() == pytest.approx(-spec.geometry.free_length_mm, abs=0.5)
    assert np.sqrt(np.mean(ex ** 2)) <= 0.2 and np.sqrt(np.mean(ey ** 2)) <= 0.15


def test_translucent_period(translucent_decay):
    """Period of the synthetic sinusoid from the translucent tip trace within 0.1 % (measured 0.04 %)."""
    from scipy.optimize import curve_fit
    _, _, df = translucent_decay
    ok = np.isfinite(df.x_mm.to_numpy())
    t, x = df.t_s.to_numpy()[ok], df.x_mm.to_numpy()[ok]

    def model(t, a, T, ph, c):
        return a * np.cos(2 * np.pi * t / T + ph) + c

    p, _ = curve_fit(model, t, x, p0=sinusoid_start(t, x))
    assert abs(p[1] / PERIOD_S - 1) <= 1e-3
    assert abs(p[0]) == pytest.approx(AMP_MM, rel=0.02)
