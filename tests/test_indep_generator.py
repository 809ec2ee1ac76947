"""The independent scene generator (tests/indep) is self-consistent.

Its physics against matcal's FE model and against the closed-form envelope
laws of the injected effects, its camera against its own definition of
parallax, its specimen files against matcal.specimen, and its rendered grid
against matcal.video.grid's claimed scale uncertainty.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from indep import (Effect, as_specimen, random_look, random_modulus, random_specimen,
                   render_sag, write_specimen)
from indep.camera import make_camera
from indep.elastica import heavy_elastica
from indep.physics import DecayMotion, sag_shape
from matcal.specimen import load_specimen


@pytest.mark.parametrize("seed,material", [(0, "Mold Star 30"), (1, "Mold Star 30"),
                                           (2, "Ecoflex 30")])
def test_elastica_tip_matches_fe_static_tip(seed, material):
    rng = np.random.default_rng(seed)
    E = random_modulus(rng, material)
    spec = as_specimen(random_specimen(rng, "sag", material, E))
    s_el, xy_el = sag_shape(spec, E)
    s_fe, xy_fe = sag_shape(spec, E, physics="fe")
    L = spec.geometry.free_length_mm
    assert np.linalg.norm(xy_el[-1] - xy_fe[-1]) < 0.01 * L
    assert abs(xy_el[-1, 1] / xy_fe[-1, 1] - 1) < 0.01


def test_elastica_small_deflection_limit():
    """w L^4 / (8 D) for a stiff strip (the linear cantilever)."""
    L, h, E, rho, nu = 50.0, 3.0, 5e7, 1100.0, 0.4
    sh = heavy_elastica(L, h, E, rho, nu)
    D = E * (h * 1e-3) ** 3 / (12 * (1 - nu * nu))
    w = rho * 9.81 * h * 1e-3
    assert sh.tip_mm[1] == pytest.approx(-1e3 * w * (L * 1e-3) ** 4 / (8 * D), rel=2e-3)


def test_clamp_rotation_and_curvature_act_as_stated():
    spec = as_specimen(random_specimen(np.random.default_rng(4), "sag", "Mold Star 30", 1e6))
    _, clean = sag_shape(spec, 1e6)
    s, rot = sag_shape(spec, 1e6, Effect("clamp_rotation", -3.0))
    g, m = spec.geometry, spec.material
    sh = heavy_elastica(g.free_length_mm, g.thickness_mm, 1e6, m.density_kg_m3, m.poisson,
                        theta_root=math.radians(-3.0))
    assert math.degrees(sh.theta[0]) == pytest.approx(-3.0, abs=1e-6)
    assert np.allclose(sh.xy_mm, rot)
    assert rot[-1, 1] < clean[-1, 1]                    # gives way in the moment's direction
    _, up = sag_shape(spec, 1e6, Effect("initial_curvature", 2e-3))
    assert up[-1, 1] > clean[-1, 1]


def _peaks(t, q):
    i = np.flatnonzero((q[1:-1] > q[:-2]) & (q[1:-1] >= q[2:])) + 1
    return t[i], q[i]


@pytest.fixture(scope="module")
def decay_spec():
    return as_specimen(random_specimen(np.random.default_rng(5), "decay", "Mold Star 30", 1e6))


def test_decay_modes_and_damping_follow_the_fe_model(decay_spec):
    from matcal.solid import StripModel, modal_analysis
    mot = DecayMotion(decay_spec, 1e6, zeta1=0.02, release_mm=8.0, duration_s=3.0)
    md = modal_analysis(StripModel.from_specimen(decay_spec), 1e6, n_modes=2)
    assert np.allclose(mot.f_hz, md.frequencies_hz, rtol=1e-9)
    assert mot.zeta[0] == pytest.approx(0.02, rel=1e-9)
    t = np.linspace(0, 3, 30001)
    tp, qp = _peaks(t, mot.q(t)[0])
    zeta = np.log(qp[0] / qp[-1]) / (len(qp) - 1) / (2 * math.pi)
    assert zeta == pytest.approx(0.02, rel=0.02)
    assert 1 / np.mean(np.diff(tp)) == pytest.approx(mot.f_hz[0] * math.sqrt(1 - 0.02 ** 2),
                                                     rel=1e-3)


def test_injected_friction_and_drag_obey_their_envelope_laws(decay_spec):
    t = np.linspace(0, 2.5, 25001)
    mu = 15.0
    mot = DecayMotion(decay_spec, 1e6, zeta1=1e-6, release_mm=8.0, duration_s=2.5,
                      effect=Effect("coulomb_friction", mu))
    _, qp = _peaks(t, mot.q(t)[0])
    w = mot.w[0]
    assert np.median(-np.diff(qp[:6])) == pytest.approx(4 * mu / w ** 2, rel=0.03)
    cd = 0.004
    mot = DecayMotion(decay_spec, 1e6, zeta1=1e-6, release_mm=8.0, duration_s=2.5,
                      effect=Effect("air_drag", cd))
    tp, qp = _peaks(t, mot.q(t)[0])
    slope = np.polyfit(tp, 1 / qp, 1)[0]
    assert slope == pytest.approx(4 * cd * w / (3 * math.pi), rel=0.05)


def test_second_mode_is_released_at_the_stated_ratio(decay_spec):
    mot = DecayMotion(decay_spec, 1e6, zeta1=0.01, release_mm=8.0, duration_s=1.0,
                      effect=Effect("second_mode", 0.1))
    q1, q2 = mot.q(0.0)
    assert q2[0] / q1[0] == pytest.approx(0.1)
    assert mot.f_hz[1] > 2.5 * mot.f_hz[0]             # a mode, not a harmonic of f1


def test_parallax_is_a_magnification_about_the_principal_point():
    cam = make_camera((1280, 720), 0.15, (50.0, 50.0), distance_mm=400.0)
    k = 1.03
    z = 400.0 * (1 - 1 / k)
    uv = np.array([[30.0, 70.0], [80.0, 20.0]])
    p0 = cam.project(np.column_stack([uv, np.zeros(2)]))
    pk = cam.project(np.column_stack([uv, np.full(2, z)]))
    r0, rk = (np.linalg.norm(p - cam.c_px, axis=1) for p in (p0, pk))
    assert np.allclose(rk / r0, k, rtol=1e-9)


@pytest.mark.parametrize("test", ["sag", "decay"])
def test_specimen_files_load_in_matcal(tmp_path, test):
    d = random_specimen(np.random.default_rng(6), test, "Ecoflex 30", 7e4)
    spec = load_specimen(write_specimen(d, tmp_path / "s.toml"))
    assert spec.to_dict()["geometry"] == pytest.approx(d["geometry"])
    assert spec.setup.test == test


@pytest.mark.parametrize("seed", [10, 11, 12, 13])
def test_grid_scale_within_matcal_claimed_uncertainty(seed):
    """matcal.video.grid on randomised paper, ink, lens, tilt and light."""
    from matcal.video.grid import calibrate_grid
    rng = np.random.default_rng(seed)
    look = random_look(rng, clamp="anodised")
    spec = random_specimen(rng, "sag", "Mold Star 30", 1e6)
    img, truth = render_sag(spec, 1e6, look, seed=seed)
    cam = calibrate_grid(img, pitch_mm=1.0)
    err = cam.mm_per_px / truth["mm_per_px_paper"] - 1
    assert abs(err) < 3 * cam.mm_per_px_std / cam.mm_per_px, (err, look)


def _full_frame(stage, curve, travel_n, travel_t_end):
    """The same frame with foot points and coverage at every work pixel (no band cull)."""
    from indep.raster import band_sample
    y0, y1, x0, x1 = stage.roi
    img = stage.paper.copy()
    band = band_sample(stage.lab, curve, stage.half_thickness, stage.sigma_mm, None,
                       travel_n, travel_t_end)
    out = stage._composite(np.arange(len(stage.lab)), band, curve, travel_t_end)
    win = img[y0:y1, x0:x1].reshape(-1, 3)
    win[stage.mask] = out
    img[y0:y1, x0:x1] = win.reshape(y1 - y0, x1 - x0, 3)
    return img


@pytest.mark.parametrize("strip", ["blue", "white_translucent"])
def test_band_culled_frames_equal_the_full_computation(decay_spec, strip):
    """Drawing only the pixels near each frame's band (warm-started foot points) gives
    the frame the full distance field gives, through a swing with motion blur."""
    from indep.raster import Curve
    from indep.scene import make_stage
    rng = np.random.default_rng(5)
    spec = decay_spec
    mot = DecayMotion(spec, 1.0e6, zeta1=0.01, release_mm=8.0, duration_s=1.0)
    T1 = 1.0 / mot.f_hz[0]
    probe = [mot.centerline(t) for t in np.linspace(0, T1, 9)]
    look = random_look(rng, video=True, strip=strip, size=(1280, 720))
    st = make_stage(look, "decay", "top", probe, spec.geometry.thickness_mm,
                    spec.geometry.clamp_mm, rng, hull=True)
    state, h = None, 0.5e-3
    for t in np.linspace(0.0, T1, 7):
        c = mot.centerline(t)
        cv = Curve.with_root(mot.s_mm, c, spec.geometry.clamp_mm + 2.0)
        vel = (mot.centerline(t + h) - mot.centerline(t - h)) / (2 * h)
        tan = np.gradient(c, axis=0)
        tan /= np.linalg.norm(tan, axis=1, keepdims=True)
        vn = np.interp(cv.s, mot.s_mm, tan[:, 0] * vel[:, 1] - tan[:, 1] * vel[:, 0],
                       left=0.0) * look.shutter_s
        vt = float(vel[-1] @ tan[-1]) * look.shutter_s
        fast, state = st.frame(cv, state, vn, vt)
        full = _full_frame(st, cv, vn, vt)
        assert np.abs(fast - full).max() < 1e-3 * full.max()
        y0, y1, x0, x1 = st.roi
        strip = np.abs(fast[y0:y1, x0:x1].reshape(-1, 3)[st.mask] - st._static).max(axis=1)
        assert (strip > 5.0).sum() > 1000                 # the strip is drawn
