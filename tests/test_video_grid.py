"""matcal.video.grid on synthetic renders from matcal.synth (truth we did not produce).

Truth comes from the renderer's own camera (``Truth.camera``): the scale at
the image centre, where paper points project, and how straight lines bend.
"""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from matcal.errors import InputError, MeasurementError
from matcal.synth import RenderOptions, SynthCamera, default_camera, render_sag
from matcal.video.grid import calibrate_grid
from conftest import make_specimen


def _sag_shape(spec, droop_deg=70.0, n=120):
    L = spec.geometry.free_length_mm
    s = np.linspace(0, L, n)
    th = -np.deg2rad(droop_deg) * (s / L) ** 1.5
    ds = np.diff(s, prepend=0.0)
    xy = np.column_stack([np.cumsum(np.cos(th) * ds), np.cumsum(np.sin(th) * ds)])
    return xy - xy[0]


CASES = {
    # name: camera keywords, render options
    "straight": (dict(), {}),
    "tilted": (dict(tilt_x_deg=12.0, tilt_y_deg=-8.0, roll_deg=4.0, k1=-0.1), {}),
    "barrel": (dict(tilt_x_deg=-5.0, k1=-0.35, k2=0.1), {}),
    "noisy": (dict(tilt_y_deg=6.0, k1=0.2), dict(read_noise=4.0, shot_noise=0.15,
                                                  texture=0.03)),
}
SLOW = {"straight", "barrel"}       # covered by the other two in the default run


@pytest.fixture(scope="module", params=[
    pytest.param(k, marks=pytest.mark.slow) if k in SLOW else k for k in CASES])
def rendered(request, tmp_path_factory):
    cam_kw, opt_kw = CASES[request.param]
    spec = make_specimen("sag")
    cam = default_camera(spec, width_px=800, height_px=600, **cam_kw)
    out = tmp_path_factory.mktemp("grid") / f"{request.param}.png"
    truth = render_sag(spec, _sag_shape(spec), out, camera=cam,
                       options=RenderOptions(**opt_kw), seed=3)
    img = cv2.imread(str(out))
    return request.param, truth, img, calibrate_grid(img, pitch_mm=1.0)


def test_scale_within_0p1_percent(rendered):
    name, truth, img, cam = rendered
    tc = truth.camera
    h, w = img.shape[:2]
    centre = np.array([[(w - 1) / 2, (h - 1) / 2]])
    true_scale = tc.mm_per_px(tc.unproject(centre)[0])
    assert abs(cam.mm_per_px / true_scale - 1) <= 1e-3
    assert 0 < cam.mm_per_px_std < 1e-3 * cam.mm_per_px
    # local scale elsewhere in the frame too (perspective changes it)
    for p in ([80.0, 60.0], [720.0, 540.0]):
        ts = tc.mm_per_px(tc.unproject(np.array([p]))[0])
        assert abs(cam.mm_per_px_at(p) / ts - 1) <= 2e-3


def test_pixels_map_to_paper_mm(rendered):
    """px -> paper mm agrees with the true camera up to the major-line origin (10 mm steps)."""
    _, truth, img, cam = rendered
    tc = truth.camera
    assert cam.majors_found
    rng = np.random.default_rng(0)
    px = rng.uniform([20, 20], [780, 580], size=(200, 2))
    d = cam.px_to_mm(px) - tc.unproject(px)
    off = 10.0 * np.round(np.median(d, axis=0) / 10.0)
    err = np.hypot(*(d - off).T)
    assert np.sqrt(np.mean(err ** 2)) < 0.02 and err.max() < 0.06      # mm
    back = cam.mm_to_px(cam.px_to_mm(px))
    assert np.abs(back - px).max() < 1e-6


def test_lines_straight_after_model(rendered):
    """True grid lines, projected by the TRUE camera, are straight (<= 0.05 px RMS)
    once undistorted by the fitted model."""
    _, truth, img, cam = rendered
    tc = truth.camera
    u0, v0 = tc.unproject(np.array([[400.0, 300.0]]))[0]
    rms = []
    for k in range(-20, 21, 4):
        t = np.linspace(-25, 25, 200)
        for pts in (np.column_stack([np.full_like(t, round(u0) + k), v0 + t]),
                    np.column_stack([u0 + t, np.full_like(t, round(v0) + k)])):
            px = tc.project(pts)
            inside = (px[:, 0] > 0) & (px[:, 0] < 799) & (px[:, 1] > 0) & (px[:, 1] < 599)
            if inside.sum() < 50:
                continue
            q = cam.undistort_px(px[inside])
            c = q.mean(axis=0)
            _, s, _ = np.linalg.svd(q - c, full_matrices=False)
            rms.append(s[1] / np.sqrt(len(q)))
    assert len(rms) > 10
    assert np.sqrt(np.mean(np.square(rms))) <= 0.05
    # the fit's own figure on the image lines (major lines, 5 mm segment means)
    # also carries the line-centre estimator's pixel-locking at < 5 px/mm
    assert cam.straightness_px <= 0.1
    assert cam.residual_px < 0.3 and min(cam.n_lines) >= 20


def _no_grid_images():
    rng = np.random.default_rng(1)
    blank = np.full((480, 640, 3), 228, np.uint8)
    noise = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
    texture = cv2.GaussianBlur(noise, (0, 0), 2.0)
    texture = cv2.normalize(texture, None, 0, 255, cv2.NORM_MINMAX)
    return {"blank": blank, "noise": noise, "texture": texture}


@pytest.mark.parametrize("kind", ["blank", "noise", "texture"])
def test_no_grid_is_never_found(kind):
    with pytest.raises(MeasurementError, match="grid"):
        calibrate_grid(_no_grid_images()[kind])


def test_hand_over_most_of_the_grid(tmp_path):
    spec = make_specimen("sag")
    cam = default_camera(spec, width_px=640, height_px=480)
    out = tmp_path / "hand.png"
    render_sag(spec, _sag_shape(spec), out, camera=cam)
    img = cv2.imread(str(out))
    hand = img.copy()
    cv2.ellipse(hand, (300, 250), (330, 260), 10, 0, 360, (120, 150, 205), -1)   # skin tone
    calibrate_grid(img)                                                          # fine without
    with pytest.raises(MeasurementError, match="grid"):
        calibrate_grid(hand)


def test_bad_input():
    with pytest.raises(InputError):
        calibrate_grid(np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(InputError):
        calibrate_grid(np.zeros((100, 100), np.float64))


@pytest.mark.parametrize("pitch_px", [7, 8])
def test_rough_pitch_is_the_fundamental_of_thin_lines(pitch_px):
    """Lines one pixel wide form a comb whose harmonics are as strong as its
    fundamental (up to 3/pitch inside the search band): the pitch is still
    the lines' spacing, not a half or a third of it."""
    from matcal.video.gridlines import rough_pitch
    d = np.zeros((512, 512), np.float32)
    d[:, ::pitch_px] = 100.0
    d[::pitch_px, :] = 100.0
    d[:, ::10 * pitch_px] = 160.0                          # major lines
    d += np.random.default_rng(1).normal(0.0, 2.0, d.shape).astype(np.float32)
    assert rough_pitch(d) == pytest.approx(pitch_px, rel=0.02)
