"""matcal.video on scenes of the independent generator (tests/indep, not matcal.synth).

Sag photos at 1280x720 whose root leaves the clamp rotated (the
``clamp_rotation`` effect), exactly at the clamp block's split line. The
truth is the generator's: ``clamp_edge_px`` (the lab origin) and the
mid-line in the lab frame. Measured with the cases below (seeds 100 + i of
``docs/measurement.md``'s table): origin within 0.40 px, mid-line RMS within
0.048 mm, tip within 0.056 mm on the anodised block.
"""
from __future__ import annotations

import numpy as np
import pytest

from indep import as_specimen, random_look, random_specimen, render_sag
from matcal.video.grid import calibrate_grid
from matcal.video.strip import measure_strip


def _sag(clamp, strip, rot, seed):
    rng = np.random.default_rng(seed)
    look = random_look(rng, clamp=clamp, strip=strip, size=(1280, 720))
    d = random_specimen(rng, "sag", "Mold Star 30", 1.0e6)
    img, truth = render_sag(d, 1.0e6, look, effect=("clamp_rotation", rot), seed=seed - 100)
    spec = as_specimen(d)
    return spec, truth, measure_strip(img, calibrate_grid(img), spec)


def _errors(truth, m):
    from scipy.spatial import cKDTree
    cl = np.asarray(truth["centerline_mm"])
    rms = float(np.sqrt(np.mean(cKDTree(cl).query(m.centerline_mm)[0] ** 2)))
    return (float(np.hypot(*(m.origin_px - np.asarray(truth["clamp_edge_px"])))), rms,
            float(np.hypot(*(m.tip_mm - np.asarray(truth["tip_mm"])))))


@pytest.mark.parametrize("strip, rot, seed", [
    ("black", -8.0, 100),
    pytest.param("black", -3.0, 101, marks=pytest.mark.slow),
    pytest.param("blue", -8.0, 102, marks=pytest.mark.slow),
    pytest.param("blue", -3.0, 103, marks=pytest.mark.slow)])
def test_rotated_root_at_the_split_line_of_an_anodised_block(strip, rot, seed):
    spec, truth, m = _sag("anodised", strip, rot, seed)
    origin_px, rms_mm, tip_mm = _errors(truth, m)
    assert m.look == "opaque"
    assert origin_px < 0.5 and rms_mm < 0.06 and tip_mm < 0.07



def _tilted(strip, tilt, seed, material="Ecoflex 30", E=7.0e4):
    rng = np.random.default_rng(seed)
    look = random_look(rng, clamp="anodised", strip=strip, size=(1280, 720))
    d = random_specimen(rng, "sag", material, E)
    img, truth = render_sag(d, E, look, effect=("gravity_tilt", tilt), seed=seed - 100)
    return as_specimen(d), truth, img


def _face_deg(cam, m):
    """The measured clamp face's angle from the grid's v axis, degrees (paper mm)."""
    face = np.diff(cam.px_to_mm(m.clamp_edge_px), axis=0)[0]
    return float(np.degrees(np.arctan(face[0] / face[1])))


@pytest.mark.parametrize("strip, tilt, seed", [
    ("white_translucent", 1.5, 110),
    pytest.param("white_translucent", -3.0, 111, marks=pytest.mark.slow),
    pytest.param("blue", 3.0, 112, marks=pytest.mark.slow)])
def test_face_of_a_tilted_block(strip, tilt, seed):
    """A gravity tilt turns the clamp block with the strip against the grid:
    the face is found at the tilt (measured within 0.23 deg), the strip
    followed over its free length from an origin within 0.86 px of the truth."""
    spec, truth, img = _tilted(strip, tilt, seed)
    cam = calibrate_grid(img)
    m = measure_strip(img, cam, spec)
    assert _face_deg(cam, m) == pytest.approx(tilt, abs=0.4)
    assert np.hypot(*(m.origin_px - np.asarray(truth["clamp_edge_px"]))) < 1.0
    assert m.s_mm[-1] == pytest.approx(spec.geometry.free_length_mm, abs=0.6)


def test_rows_past_the_face_corner_are_not_face_points():
    """The scene of a reported failure (translucent Ecoflex, anodised block,
    1280x720, tilt +1.5 deg): the rows just past the face's upper corner meet
    the block's slanted top edge ~125 px back from the face; with them the
    fitted face came out at 45 deg and no strip was found at it."""
    from indep import random_case
    c = random_case(np.random.default_rng(15841), "gravity_tilt", "sag", supported=True)
    spec = as_specimen(c.spec)
    img, truth = render_sag(spec, c.E, c.look, effect=c.effect, seed=c.seed)
    cam = calibrate_grid(img)
    m = measure_strip(img, cam, spec)
    assert _face_deg(cam, m) == pytest.approx(c.effect.value, abs=0.4)
    assert np.hypot(*(m.origin_px - np.asarray(truth["clamp_edge_px"]))) < 1.0
    assert m.s_mm[-1] == pytest.approx(spec.geometry.free_length_mm, abs=0.6)


def _matrix_case(cid):
    """Specimen, truth and measurement of one photo case of the independent confusion matrix."""
    from indep import random_case
    from indep.confusion import case_list
    _, injected, test, seed = {c[0]: c for c in case_list(30, 0)}[cid]
    c = random_case(np.random.default_rng(seed), None if injected == "clean" else injected, test,
                    supported=True)
    spec = as_specimen(c.spec)
    img, truth = render_sag(spec, c.E, c.look, effect=c.effect, seed=c.seed)
    return spec, truth, measure_strip(img, calibrate_grid(img), spec)


@pytest.mark.parametrize("cid", [
    "clean-sag-018",                                    # 720p JPEG, lines crossing at shallow angles
    pytest.param("clean-sag-027", marks=pytest.mark.slow),   # 1080p JPEG
    "parallax-sag-018",                                 # 720p JPEG, a major line leaves the clamp
    pytest.param("parallax-sag-020", marks=pytest.mark.slow)])
def test_translucent_jpeg_strip_followed_across_grid_lines(cid):
    """White translucent Ecoflex strips in JPEG photos whose faint rims a major grid line
    hides where it crosses at a shallow angle (and, parallax-sag-018, where a line leaves
    the clamp face above the strip): once 'strip not found: only 2.9-9.8 mm followed'.
    Followed clamp edge to tip, origin within 1.5 px of the truth, tip within 0.15 mm
    and mid-line RMS within 0.05 mm of the truth, both in the image (paper mm/px).
    Measured (benchmarks/sag_track.py): RMS 0.005-0.027 mm, tip 0.04-0.06 mm short."""
    spec, truth, m = _matrix_case(cid)
    assert m.look == "translucent" and not m.band
    mmpp = truth["mm_per_px_paper"]
    assert np.hypot(*(m.origin_px - np.asarray(truth["clamp_edge_px"]))) < 1.5
    par = truth["effect"]["value"] if truth["effect"] else 1.0
    assert m.s_mm[-1] == pytest.approx(par * spec.geometry.free_length_mm, rel=0.02)
    true_px = _truth_px(truth)
    from scipy.spatial import cKDTree
    rms_px = np.sqrt(np.mean(cKDTree(true_px).query(m.centerline_px)[0] ** 2))
    assert rms_px * mmpp < 0.05
    assert np.hypot(*(m.tip_px - true_px[-1])) * mmpp < 0.15


def _truth_px(truth, n: int = 2000):
    """The true mid-line in observed image px, (n, 2): lab mm -> strip plane -> the
    generator's camera (so neither matcal's camera model nor the effect enters)."""
    import math

    from indep.camera import Camera
    cd, lay = truth["camera"], truth["layout"]
    cam = Camera(tuple(cd["size"]), cd["f_px"], np.asarray(cd["c_px"]), np.asarray(cd["R"]),
                 np.asarray(cd["C_mm"]), cd["k1"], cd["k2"])
    s, xy = np.asarray(truth["s_mm"]), np.asarray(truth["centerline_mm"])
    sg = np.linspace(s[0], s[-1], n)
    xy = np.column_stack([np.interp(sg, s, xy[:, k]) for k in (0, 1)])
    sign = -1.0 if lay["clamp_side"] == "right" else 1.0
    a = -math.radians(lay["gravity_tilt_deg"])
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    uv = np.asarray(lay["clamp_edge_uv_mm"]) + (xy * [sign, 1.0]) @ R.T
    return cam.project(np.column_stack([uv, np.full(n, lay["strip_plane_z_mm"])]))
