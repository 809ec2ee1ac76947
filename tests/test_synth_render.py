"""matcal.synth.render / camera: pixels agree with the projection they claim.

Checks are independent of the renderer's own geometry code: OpenCV's
``projectPoints`` for the camera, intensity centroids of rendered lines,
strip coverage solved per pixel from the rendered colours.
"""
from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from matcal.errors import InputError
from matcal.synth import RenderOptions, SynthCamera, load_truth, render_decay, render_sag
from matcal.synth.render import default_camera, render_paper
from conftest import make_specimen

CAMERAS = {
    "straight": dict(),
    "tilted": dict(tilt_x_deg=8.0, tilt_y_deg=-6.0, roll_deg=1.5),
    "distorted": dict(tilt_x_deg=-5.0, tilt_y_deg=4.0, k1=-0.25, k2=0.08),
}


def _straight(L: float, n: int = 60) -> np.ndarray:
    x = np.linspace(0.0, L, n)
    return np.column_stack([x, np.zeros(n)])


def _drooping(L: float, droop_rad: float = 1.2, n: int = 81) -> np.ndarray:
    s = np.linspace(0.0, L, n)
    th = -droop_rad * (1.0 - (1.0 - s / L) ** 2)
    mid = 0.5 * (th[1:] + th[:-1])
    steps = np.column_stack([np.cos(mid), np.sin(mid)]) * np.diff(s)[:, None]
    return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])


@pytest.mark.parametrize("name", list(CAMERAS))
def test_projection_matches_opencv(name):
    cam = SynthCamera(focal_px=2200.0, look_at_mm=(40.0, 30.0), **CAMERAS[name])
    uv = np.random.default_rng(1).uniform(0.0, 80.0, (200, 2))
    for h in (0.0, 4.0):
        px = cam.project(uv, h_mm=h)
        cv = cam.opencv()
        X = np.column_stack([uv[:, 0], -uv[:, 1], np.full(len(uv), -h)])
        ref, _ = cv2.projectPoints(X, cv["rvec"], cv["tvec"], cv["K"], cv["dist"])
        assert np.abs(ref.reshape(-1, 2) - px).max() < 1e-8
        assert np.abs(cam.unproject(px, h_mm=h) - uv).max() < 1e-8


@pytest.mark.parametrize("name", list(CAMERAS))
def test_rendered_lines_sit_at_projected_paper_positions(name):
    """Centroids of thin rendered grid lines vs cv2.projectPoints of the paper lines."""
    cam = SynthCamera(width_px=400, height_px=300, focal_px=2400.0, distance_mm=400.0,
                      look_at_mm=(5.3, 4.1), **CAMERAS[name])
    opts = RenderOptions.clean(minor_bgr=(226.0, 232.0, 236.0), major_width_mm=0.12,
                               supersample=4, optics_blur_px=0.6)
    img = render_paper(cam, 1.0, opts)[..., 2].astype(float)      # red channel: most contrast
    dark = 1.0 - img / opts.paper_bgr[2]
    cv = cam.opencv()
    errs = []
    for V in (-10.0, 0.0, 10.0, 20.0):                       # horizontal major lines v = V
        u = np.linspace(-40, 50, 4000)
        X = np.column_stack([u, np.full_like(u, -V), np.zeros_like(u)])
        p, _ = cv2.projectPoints(X, cv["rvec"], cv["tvec"], cv["K"], cv["dist"])
        p = p.reshape(-1, 2)
        for col in range(30, 370, 17):
            if not (p[:, 0].min() < col < p[:, 0].max()):
                continue
            y_true = np.interp(col, p[:, 0], p[:, 1])
            u_here = np.interp(col, p[:, 0], u)
            if abs(u_here - 10.0 * np.round(u_here / 10.0)) < 0.8:   # crossing a vertical line
                continue
            if not 6 < y_true < 294:
                continue
            rows = np.arange(int(round(y_true)) - 3, int(round(y_true)) + 4)
            w = dark[rows, col]
            errs.append(np.sum(w * rows) / np.sum(w) - y_true)
    errs = np.asarray(errs)
    assert len(errs) > 20
    assert np.abs(errs).max() < 0.05, np.abs(errs).max()


def _coverage(img, paper, strip_bgr):
    """Per-pixel opaque-strip coverage solved from the colours (red channel).

    ``img = paper (1 - a) + strip a`` with both sides quantised like the image.
    """
    p, i, c = np.rint(paper[..., 2]), img[..., 2].astype(float), strip_bgr[2]
    a = (p - i) / np.where(p == c, 1.0, p - c)
    return np.where(np.abs(p - c) > 40, np.clip(a, 0.0, 1.0), 0.0)


@pytest.mark.parametrize("tilt_deg, tol_px", [(0.0, 0.02), (3.0, 0.015)])
def test_strip_band_width_equals_thickness_over_scale(tmp_path, tilt_deg, tol_px):
    """Column sums of the solved coverage = thickness / (mm/px) / cos(tilt).

    Edges aligned with the pixel rows are resolved to 1/(4 strip_supersample) px
    by the staggered fill passes; oblique edges average the sampling out.
    """
    spec = make_specimen("sag")
    opts = RenderOptions.clean(clamp_bgr=(226.0, 232.0, 236.0))
    cam = default_camera(spec, width_px=800, height_px=450)
    tr = render_sag(spec, _straight(spec.geometry.free_length_mm), tmp_path / "s.png",
                    camera=cam, options=opts, effects={"gravity_tilt": tilt_deg})
    img = cv2.imread(str(tmp_path / "s.png"))
    paper = render_paper(tr.camera, 1.0, opts)
    a = _coverage(img, paper, (170.0, 90.0, 30.0))
    c_px = tr.centerlines_px[0]
    cols = np.arange(int(c_px[10, 0]), int(c_px[-5, 0]))
    rows = np.interp(cols, c_px[:, 0], c_px[:, 1]).round().astype(int)
    width_px = np.array([a[r - 15:r + 16, k].sum() for r, k in zip(rows, cols)])
    # the band's centre in each column sits on the true pixel centerline
    y_c = np.array([np.sum(a[r - 15:r + 16, k] * np.arange(r - 15, r + 16)) / a[r - 15:r + 16, k].sum()
                    for r, k in zip(rows, cols)])
    y_true = np.interp(cols, c_px[:, 0], c_px[:, 1])
    assert np.median(np.abs(y_c - y_true)) < 0.01
    width_px = np.median(width_px[: len(width_px) // 10 * 10].reshape(-1, 10), axis=1)  # ink
    expect = spec.geometry.thickness_mm / tr.data["scale"]["mm_per_px_strip"]
    expect /= np.cos(np.deg2rad(tilt_deg))
    assert abs(np.mean(width_px) - expect) < tol_px, (np.mean(width_px), expect)


def test_parallax_scales_strip_lengths_by_factor(tmp_path):
    """Strip images at parallax f are the f-scaled images about the principal point.

    Measured from the pixels: the coverage-weighted centroid's distance from
    the principal point scales by f, the covered area by f^2.
    """
    spec = make_specimen("sag")
    opts = RenderOptions.clean(clamp_bgr=(226.0, 232.0, 236.0))
    c = _drooping(spec.geometry.free_length_mm)
    cam = default_camera(spec)          # then aim off-centre: a long lever arm
    cam = SynthCamera.from_scale(0.32, width_px=960, height_px=540,
                                 look_at_mm=np.add(cam.look_at_mm, (-95.0, 10.0)))
    paper = render_paper(cam, 1.0, opts)
    pp = np.array([(cam.width_px - 1) / 2, (cam.height_px - 1) / 2])
    yy, xx = np.mgrid[0:cam.height_px, 0:cam.width_px]
    area, arm = {}, {}
    for f in (1.0, 1.04):
        out = tmp_path / f"p{f}.png"
        tr = render_sag(spec, c, out, camera=cam, effects={"parallax": f}, options=opts)
        a = _coverage(cv2.imread(str(out)), paper, (170.0, 90.0, 30.0))
        area[f] = a.sum()
        arm[f] = np.hypot(*(np.array([(a * xx).sum(), (a * yy).sum()]) / a.sum() - pp))
        assert tr.data["scale"]["parallax_factor"] == pytest.approx(f, rel=1e-12)
    assert arm[1.04] / arm[1.0] == pytest.approx(1.04, abs=2e-4)
    assert np.sqrt(area[1.04] / area[1.0]) == pytest.approx(1.04, abs=1.5e-3)


@pytest.mark.parametrize("cam_kw", [dict(), dict(tilt_x_deg=6.0, k1=-0.2)])
def test_truth_keys_and_pixel_centerline(tmp_path, cam_kw):
    spec = make_specimen("sag")
    cam = default_camera(spec, width_px=480, height_px=270, **cam_kw)
    tr = render_sag(spec, _drooping(spec.geometry.free_length_mm), tmp_path / "s.jpg",
                    camera=cam, effects=["gravity_tilt=2.0", "parallax=1.02"], seed=3)
    d = json.loads((tmp_path / "s.jpg.truth.json").read_text())
    for key in ("schema", "kind", "media", "specimen", "camera", "scale", "scene", "clamp",
                "grid", "frames", "effects", "centerlines_mm", "centerlines_px", "tip_mm",
                "tip_px", "tip_apparent_paper_mm"):
        assert key in d
    assert {e["name"] for e in d["effects"]} == {"gravity_tilt", "parallax"}
    assert d["frames"]["count"] == 1
    # independent: lab -> paper (scene affine from the truth) -> cv2 at the strip depth
    A = np.asarray(d["scene"]["lab_to_paper"])
    c = np.asarray(d["centerlines_mm"][0])
    uv = c @ A[:, :2].T + A[:, 2]
    h = d["scale"]["strip_depth_mm"]
    cv = d["camera"]
    X = np.column_stack([uv[:, 0], -uv[:, 1], np.full(len(uv), -h)])
    ref, _ = cv2.projectPoints(X, np.array(cv["rvec"]), np.array(cv["tvec_mm"]),
                               np.array(cv["K"]), np.array(cv["dist_coeffs"]))
    assert np.abs(ref.reshape(-1, 2) - np.asarray(d["centerlines_px"][0])).max() < 1e-3
    # the tilt turns the strip relative to the paper by -2 deg
    assert np.rad2deg(np.arctan2(A[1, 0], A[0, 0])) == pytest.approx(-2.0)
    back = load_truth(tmp_path / "s.jpg")
    assert np.allclose(back.tip_px, tr.tip_px, atol=1e-4)


def test_translucent_strip_is_faint_and_shows_lines(tmp_path):
    spec = make_specimen("sag", material={"name": "Ecoflex 30", "density_kg_m3": 1070.0})
    opts = RenderOptions.clean()
    c = _straight(40.0)
    cam = default_camera(spec, width_px=800, height_px=450)
    tr = render_sag(spec, c, tmp_path / "e.png", camera=cam, options=opts)
    assert tr.data["strip"]["look"] == "translucent"
    img = cv2.imread(str(tmp_path / "e.png")).astype(float)
    paper = render_paper(tr.camera, 1.0, opts)
    x, y = np.round(tr.centerlines_px[0, 30]).astype(int)
    inside = img[y - 2:y + 3, x - 40:x + 40, 2]
    below = paper[y - 2:y + 3, x - 40:x + 40, 2]
    # lines show through, with reduced contrast; the strip is brighter than ink but low contrast
    assert 0.1 < np.ptp(inside) / np.ptp(below) < 0.8
    assert abs(np.median(inside) - np.median(below)) < 30


def test_seed_reproducible_and_noise_changes(tmp_path):
    spec = make_specimen("sag")
    cam = default_camera(spec, width_px=480, height_px=270)
    c = _drooping(spec.geometry.free_length_mm)
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        render_sag(spec, c, tmp_path / f"{name}.png", camera=cam, seed=seed)
    a, b, cc = (cv2.imread(str(tmp_path / f"{n}.png")) for n in "abc")
    assert np.array_equal(a, b)
    assert not np.array_equal(a, cc)


def test_refuses_overwrite_and_bad_input(tmp_path):
    spec = make_specimen("sag")
    cam = default_camera(spec, width_px=320, height_px=180)
    c = _straight(spec.geometry.free_length_mm)
    render_sag(spec, c, tmp_path / "s.png", camera=cam)
    with pytest.raises(InputError, match="already exists"):
        render_sag(spec, c, tmp_path / "s.png", camera=cam)
    render_sag(spec, c, tmp_path / "s.png", camera=cam, force=True)
    with pytest.raises(InputError, match="unknown effect"):
        render_sag(spec, c, tmp_path / "t.png", camera=cam, effects=["wobble=1"])
    with pytest.raises(InputError, match="clamp edge"):
        render_sag(spec, c + 1.0, tmp_path / "t.png", camera=cam)
    with pytest.raises(InputError, match="decay"):
        render_sag(make_specimen("decay"), c, tmp_path / "t.png", camera=cam)
    with pytest.raises(InputError, match="media type"):
        render_sag(spec, c, tmp_path / "t.xyz", camera=cam)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.png", "s.png.truth.json"]


def _swing(L=95.0, n=41, T=0.2, dt=1e-3, speed_mm_s=0.0, amp=0.0, omega=0.0, t_mid=0.0):
    """Hanging straight strip rotating rigidly about the clamp edge, (nt,), (nt, n, 2)."""
    t = np.arange(0.0, T + 1e-12, dt)
    ang = (speed_mm_s * (t - t_mid) + amp * np.sin(omega * t)) / L
    s = np.linspace(0.0, L, n)
    c = np.stack([np.column_stack([s * np.sin(a), -s * np.cos(a)]) for a in ang])
    return t, c


@pytest.mark.parametrize("suffix", [".mp4", ".avi", ""])
def test_decay_video_frame_count_and_timestamps(tmp_path, suffix):
    spec = make_specimen("decay")
    cam = default_camera(spec, width_px=320, height_px=240)
    t, c = _swing(spec.geometry.free_length_mm, T=0.2, amp=8.0, omega=30.0)
    opts = RenderOptions(shutter_s=1 / 200)
    out = tmp_path / f"d{suffix}"
    tr = render_decay(spec, t, c, out, fps=30, camera=cam, options=opts, seed=2)
    n_expect = int(np.floor((0.2 - 0.5 / 200) * 30)) + 1
    assert tr.data["frames"]["count"] == n_expect == len(tr.t_s)
    assert np.allclose(tr.t_s, np.arange(n_expect) / 30)
    if suffix:
        cap = cv2.VideoCapture(str(out))
        n = 0
        while cap.read()[0]:
            n += 1
        assert n == n_expect
        assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(30)
    else:
        assert len(list(out.glob("frame_*.png"))) == n_expect
    # the truth centerline at frame i is the motion at t = i/fps
    ang = 8.0 * np.sin(30.0 * tr.t_s) / spec.geometry.free_length_mm
    L = spec.geometry.free_length_mm
    assert np.allclose(tr.tip_mm[:, 0], L * np.sin(ang), atol=2e-3)
    assert not list(tmp_path.glob(".*"))                     # no staging leftovers
    d = tr.data                                              # pixels: independent cv2 check
    A, cv = np.asarray(d["scene"]["lab_to_paper"]), d["camera"]
    uv = tr.centerlines_mm.reshape(-1, 2) @ A[:, :2].T + A[:, 2]
    X = np.column_stack([uv[:, 0], -uv[:, 1], np.zeros(len(uv))])
    ref, _ = cv2.projectPoints(X, np.array(cv["rvec"]), np.array(cv["tvec_mm"]),
                               np.array(cv["K"]), np.array(cv["dist_coeffs"]))
    assert np.abs(ref.reshape(-1, 2) - tr.centerlines_px.reshape(-1, 2)).max() < 1e-6


def test_motion_blur_spreads_over_shutter_travel(tmp_path):
    """Constant-speed strip: blurred coverage centroid = position at exposure centre,
    and its spread matches the travel during the shutter (uniform smear)."""
    spec = make_specimen("decay")
    cam = default_camera(spec, width_px=480, height_px=360)
    L = spec.geometry.free_length_mm
    v = 1500.0                                              # tip mm/s
    t, c = _swing(L, T=0.1, dt=2e-4, speed_mm_s=v, t_mid=0.04)   # vertical at frame 2
    shutter = 1 / 100
    opts = RenderOptions.clean(shutter_s=shutter, clamp_bgr=(226.0, 232.0, 236.0),
                               blur_subframes=64)
    tr = render_decay(spec, t, c, tmp_path / "b", fps=50, camera=cam, options=opts)
    img = cv2.imread(str(tmp_path / "b" / "frame_00002.png"))
    a = _coverage(img, render_paper(cam, 1.0, opts), (170.0, 90.0, 30.0))
    # a row near the tip: the band is smeared along x by v_row * shutter
    y_tip = tr.tip_px[2, 1]
    row = int(round(y_tip - 30))
    frac = (row - tr.centerlines_px[2, 0, 1]) / (y_tip - tr.centerlines_px[2, 0, 1])
    x = np.arange(a.shape[1])
    prof = a[row]
    x_true = np.interp(row, tr.centerlines_px[2, :, 1], tr.centerlines_px[2, :, 0])
    centroid = np.sum(prof * x) / np.sum(prof)
    assert centroid == pytest.approx(x_true, abs=0.05)
    mmpp = tr.data["scale"]["mm_per_px_strip"]
    travel_px = v * frac * shutter / mmpp
    width_px = spec.geometry.thickness_mm / mmpp
    var_expect = (travel_px ** 2 + width_px ** 2) / 12          # box (*) box
    var = np.sum(prof * (x - centroid) ** 2) / np.sum(prof)
    assert var == pytest.approx(var_expect, rel=0.03)
    # exposure-mean tip at the vertical instant: mean of L (sin a, -cos a), |a| <= d
    d = v * shutter / 2 / L
    assert np.allclose(tr.data["tip_exposure_mean_mm"][2], [0.0, -L * np.sin(d) / d], atol=1e-4)


def test_sag_creep_video_drifts_and_keeps_length(tmp_path):
    spec = make_specimen("sag")
    cam = default_camera(spec, width_px=320, height_px=180)
    c = _drooping(spec.geometry.free_length_mm, droop_rad=0.8)
    tr = render_sag(spec, c, tmp_path / "c.mkv", camera=cam, effects=["creep=0.05"],
                    fps=10, duration_s=1.0)
    assert tr.data["frames"]["count"] == 10
    tip_y = tr.tip_mm[:, 1]
    assert np.all(np.diff(tip_y) < 0)                         # sag grows
    arc = np.hypot(*np.diff(tr.centerlines_mm, axis=1).transpose(2, 0, 1)).sum(axis=1)
    assert np.allclose(arc, arc[0], rtol=1e-12)
    with pytest.raises(InputError, match="decay motion"):
        render_sag(spec, c, tmp_path / "x.png", camera=cam, effects=["air_drag=0.01"])


@pytest.mark.parametrize("given, expect", [
    (["parallax=1.02"], {"parallax": 1.02}),
    (["gravity_tilt=-0.5deg", "creep=0.01/s"], {"gravity_tilt": -0.5, "creep": 0.01}),
    ({"air_drag": 0.02, "second_mode": "0.1"}, {"air_drag": 0.02, "second_mode": 0.1}),
    (None, {}),
])
def test_parse_effects(given, expect):
    from matcal.synth import parse_effects

    assert parse_effects(given) == expect


@pytest.mark.parametrize("given, msg", [
    (["wobble=1"], "allowed: parallax, clamp_rotation, gravity_tilt"),
    (["parallax"], "NAME=VALUE"),
    (["parallax=abc"], "cannot read"),
    (["gravity_tilt=1rad"], "unit must be deg"),
    (["parallax=0.9"], "out of range"),
    (["creep=0.1", "creep=0.2"], "twice"),
    (["gravity_prestress=1"], "cannot be injected"),
])
def test_parse_effects_rejects(given, msg):
    from matcal.synth import parse_effects

    with pytest.raises(InputError, match=msg):
        parse_effects(given)


def test_sag_right_is_mirrored_and_decay_tilt_turns_the_strip(tmp_path):
    spec = make_specimen("sag", setup={"clamp_side": "right"})
    cam = default_camera(spec, width_px=320, height_px=180)
    tr = render_sag(spec, _drooping(spec.geometry.free_length_mm), tmp_path / "r.png", camera=cam)
    edge = np.asarray(tr.data["clamp"]["edge_px"])
    assert tr.tip_px[0, 0] < edge[0] - 50 and tr.tip_px[0, 1] > edge[1] + 50
    assert tr.tip_mm[0, 0] > 0                                   # lab x still away from the clamp
    dspec = make_specimen("decay")
    t, c = _swing(dspec.geometry.free_length_mm, T=0.05)          # hangs straight, at rest
    cam = default_camera(dspec, width_px=320, height_px=240)
    tr = render_decay(dspec, t, c, tmp_path / "d", fps=60, camera=cam, effects=["gravity_tilt=2"],
                      options=RenderOptions.clean())
    uv_tip = tr.data["tip_apparent_paper_mm"][0]
    uv_edge = tr.data["clamp"]["edge_paper_mm"]
    drop = dspec.geometry.free_length_mm
    # the paper turned +2 deg: at rest the tip sits off the grid vertical through the clamp
    assert uv_tip[0] - uv_edge[0] == pytest.approx(-drop * np.sin(np.deg2rad(2.0)), abs=2e-5)


def test_polygon_fill_area_is_unbiased():
    """Filled random rectangles: area error per unit perimeter (an edge offset) ~ 0."""
    from matcal.synth.render import _cover

    rng = np.random.default_rng(0)
    errs = {"oblique": [], "aligned": []}
    for _ in range(30):
        w, h = rng.uniform(5, 30, 2)
        rect = np.array([[0, 0], [w, 0], [w, h], [0, h]])
        a = rng.uniform(0, np.pi)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        for kind, P in (("oblique", rect @ rot.T + 40 + rng.uniform(0, 1, 2)),
                        ("aligned", rect + 20 + rng.uniform(0, 1, 2))):
            cov = _cover([P[::-1] if rng.uniform() < 0.5 else P], (0, 0, 80, 80), 8)
            errs[kind].append((cov.sum() - w * h) / (2 * (w + h)))
    for kind, e in errs.items():
        assert abs(np.mean(e)) < 0.008 and np.std(e) < 0.01, (kind, np.mean(e), np.std(e))


def test_lossless_and_lossy_containers(tmp_path):
    """FFV1 (.mkv) decodes to exactly the PNG frames of the same seed; mp4v is lossy."""
    spec = make_specimen("decay")
    cam = default_camera(spec, width_px=320, height_px=240)
    t, c = _swing(spec.geometry.free_length_mm, T=0.1, amp=8.0, omega=30.0)
    for name in ("f", "f.mkv", "f.mp4"):
        render_decay(spec, t, c, tmp_path / name, fps=30, camera=cam, seed=4)
    ref = [cv2.imread(str(p)) for p in sorted((tmp_path / "f").glob("frame_*.png"))]
    for name, bound in (("f.mkv", 0.0), ("f.mp4", 10.0)):
        cap = cv2.VideoCapture(str(tmp_path / name))
        rms = []
        for r in ref:
            ok, img = cap.read()
            assert ok
            rms.append(np.sqrt(np.mean((img.astype(float) - r) ** 2)))
        assert max(rms) <= bound, (name, max(rms))


def test_force_never_replaces_a_foreign_directory(tmp_path):
    spec = make_specimen("decay")
    cam = default_camera(spec, width_px=160, height_px=120)
    t, c = _swing(spec.geometry.free_length_mm, T=0.05)
    out = tmp_path / "frames"
    render_decay(spec, t, c, out, camera=cam)
    render_decay(spec, t, c, out, camera=cam, force=True)          # its own frames: fine
    (out / "notes.txt").write_text("keep me")
    with pytest.raises(InputError, match="other files"):
        render_decay(spec, t, c, out, camera=cam, force=True)
    assert (out / "notes.txt").read_text() == "keep me"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_rolling_shutter_skews_a_moving_strip(tmp_path):
    """Row y shows the strip at t + (y/(H-1) - 1/2) R (rigid rotation, predicted analytically)."""
    spec = make_specimen("decay")
    L = spec.geometry.free_length_mm
    cam = default_camera(spec, width_px=480, height_px=360)
    v, R, fps = 1500.0, 1 / 100, 50
    t, c = _swing(L, T=0.05, dt=2e-4, speed_mm_s=v, t_mid=0.04)     # 3 frames
    opts = RenderOptions.clean(shutter_s=0.0, rolling_shutter_s=R, clamp_bgr=(226.0, 232.0, 236.0))
    tr = render_decay(spec, t, c, tmp_path / "r", fps=fps, camera=cam, options=opts)
    a = _coverage(cv2.imread(str(tmp_path / "r" / "frame_00002.png")),
                  render_paper(cam, 1.0, opts), (170.0, 90.0, 30.0))
    H, mmpp = cam.height_px, cam.mm_per_px()
    (cx, cy), (u0, v0) = cam.principal, cam.look_at_mm
    ou, ov = tr.data["scene"]["origin_paper_mm"]
    x = np.arange(a.shape[1])
    y_tip = tr.tip_px[2, 1]
    errs, skew = [], []
    y_edge = tr.data["clamp"]["edge_px"][1]
    for row in np.linspace(y_edge + 20, y_tip - 10, 8).astype(int):
        y_lab = (v0 - (row - cy) * mmpp) - ov
        t_row = 2 / fps + (row / (H - 1) - 0.5) * R
        ang = v * (t_row - 0.04) / L
        x_pred = cx + (ou - y_lab * np.tan(ang) - u0) / mmpp
        prof = a[row]
        errs.append(np.sum(prof * x) / np.sum(prof) - x_pred)
        skew.append(x_pred - (cx + (ou - u0) / mmpp))          # global shutter: strip vertical
    assert np.max(np.abs(errs)) < 0.1, errs
    assert np.max(np.abs(skew)) > 5.0
    assert tr.data["tip_row_time_s"][2] == pytest.approx(2 / fps + (y_tip / (H - 1) - 0.5) * R,
                                                          abs=1e-6)


def test_flicker_modulates_rows_by_the_exposure_averaged_light(tmp_path):
    spec = make_specimen("decay")
    cam = default_camera(spec, width_px=160, height_px=120)
    t, c = _swing(spec.geometry.free_length_mm, T=0.08)
    base = RenderOptions.clean(shutter_s=1 / 300)
    imgs = {}
    for name, o in (("off", base), ("on", base.replace(flicker=0.1, rolling_shutter_s=0.01))):
        render_decay(spec, t, c, tmp_path / name, fps=60, camera=cam, options=o)
        imgs[name] = [cv2.imread(str(p)).astype(float)
                      for p in sorted((tmp_path / name).glob("frame_*.png"))]
    H = cam.height_px
    for i, (on, off) in enumerate(zip(imgs["on"], imgs["off"])):
        for row in (5, 60, 115):
            t_row = i / 60 + (row / (H - 1) - 0.5) * 0.01
            expect = 1 + 0.1 * np.sinc(100 / 300) * np.sin(2 * np.pi * 100 * t_row)
            ratio = on[row, :20].sum() / off[row, :20].sum()
            assert ratio == pytest.approx(expect, abs=3e-3)


def test_sensor_noise_variance_is_read_plus_shot(tmp_path):
    """Two seeds, same scene: var(difference) = 2 (read^2 + shot * I)."""
    spec = make_specimen("sag")
    cam = default_camera(spec, width_px=320, height_px=180)
    opts = RenderOptions.clean(read_noise=2.0, shot_noise=0.05)
    c = _straight(30.0)
    for s in (1, 2):
        render_sag(spec, c, tmp_path / f"n{s}.png", camera=cam, options=opts, seed=s)
    a, b = (cv2.imread(str(tmp_path / f"n{s}.png")).astype(float) for s in (1, 2))
    mean = 0.5 * (a + b)
    bright = mean > 200                                         # plain paper, red channel ~236
    diff = (a - b)[bright]
    expect = 2 * (2.0 ** 2 + 0.05 * mean[bright].mean()) + 2 / 12   # + rounding of both
    assert diff.var() == pytest.approx(expect, rel=0.05)
