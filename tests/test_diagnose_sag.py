"""diagnose on sag centerlines: each undeclared effect is found, clean data stays clean.

Truth shapes: the independent collocation elastica of test_fit_modulus
(``truth_sag``) with the effect built into the physics (compliant clamp
spring, stress-free curvature, thickness taper) or the camera (parallax
scale, grid turned relative to gravity); white noise 0.05 mm per point.
The fit uses the library's rod model (a different discretisation).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import make_specimen
from matcal.diagnose import diagnose, diagnose_sag
from matcal.fit.geometry import rotate
from test_fit_modulus import measure, truth_sag

E_TRUE = 1.0e6
NOISE = 0.05


@pytest.fixture(scope="module")
def spec():
    return make_specimen("sag")


def _case(spec, name):
    if name == "parallax":
        s, xy = truth_sag(spec, E_TRUE)
        return s, xy * 1.03, 1.03
    if name == "gravity_tilt":     # the strip turned ccw against the grid in the lab frame of a
        s, xy = truth_sag(spec, E_TRUE)  # left clamp = the grid turned cw from gravity: -2 deg
        return s, rotate(xy, math.radians(2.0)), -2.0
    if name == "clamp_rotation":
        s, xy = truth_sag(spec, E_TRUE, clamp_k=0.5)
        return s, xy, math.degrees(math.atan2(xy[1, 1] - xy[0, 1], xy[1, 0] - xy[0, 0]))
    if name == "initial_curvature":
        s, xy = truth_sag(spec, E_TRUE, kappa0_per_mm=0.002)
        return s, xy, 0.002
    raise KeyError(name)


@pytest.mark.parametrize("effect", ["parallax", "gravity_tilt", "clamp_rotation",
                                    "initial_curvature"])
def test_undeclared_effect_is_found_and_fixed(spec, effect):
    s, xy, truth = _case(spec, effect)
    d = diagnose_sag(measure(s, xy, noise=NOISE, seed=11, every=2), spec, model="rod")
    names = [e.name for e in d.effects]
    assert names[:1] == [effect], d.trials
    assert len(names) == 1
    e = d.effects[0]
    assert e.delta_bic < -10 and e.extra["confidence"] == "high"
    assert abs(e.value - truth) < max(4 * e.stderr, 0.05 * abs(truth))
    # naive fit visibly off (residual well above the noise, or E off by > 5 %),
    # refit at the noise floor
    assert d.before.rms > 1.2 * NOISE or abs(d.before.params["E"] / E_TRUE - 1) > 0.05
    assert d.after.rms < 1.1 * NOISE
    assert d.structure_after.noise_floor == pytest.approx(NOISE, rel=0.25)
    assert d.after.params["E"] == pytest.approx(E_TRUE, rel=0.02)
    assert not d.unexplained_structure
    rec = d.to_record()
    assert rec["effects"][0]["name"] == effect
    assert set(rec["before"]) == {"residual_rms_mm", "parameters"}
    assert rec["after"]["parameters"]["E"] == pytest.approx(d.after.params["E"])


@pytest.mark.parametrize("effect,naive_off", [("gravity_tilt", 0.05), ("initial_curvature", 0.08),
                                              ("clamp_rotation", 0.05)])
def test_naive_E_is_off(spec, effect, naive_off):
    s, xy, _ = _case(spec, effect)
    d = diagnose_sag(measure(s, xy, noise=NOISE, seed=2, every=2), spec, model="rod")
    assert abs(d.before.params["E"] / E_TRUE - 1) > naive_off
    assert abs(d.after.params["E"] / E_TRUE - 1) < 0.02


def test_clean_claims_nothing(spec):
    s, xy = truth_sag(spec, E_TRUE)
    d = diagnose(measure(s, xy, noise=NOISE, seed=5, every=2), spec, model="rod")
    assert d.effects == ()
    assert not d.unexplained_structure
    assert d.after.params["E"] == pytest.approx(E_TRUE, rel=0.01)
    assert "consistent with measurement noise" in d.summary()


def test_taper_is_unexplained(spec):
    """A thickness taper (30 % thinner at the tip) is outside the vocabulary."""
    s, xy = truth_sag(spec, E_TRUE, taper=0.3)
    d = diagnose_sag(measure(s, xy, noise=NOISE, seed=3, every=2), spec, model="rod")
    assert d.unexplained_structure
    assert all(e.extra["confidence"] == "low" for e in d.effects)
    assert d.to_record()["unexplained_structure"] is True
    assert "outside the vocabulary" in d.summary()


def test_creep_needs_frames_in_time_and_is_found(spec):
    from matcal.fit.geometry import elastica_sag
    one = measure(*truth_sag(spec, E_TRUE), noise=NOISE, every=2)
    from matcal.diagnose import SagDiagnosis
    from matcal.fit.modulus import SagProblem
    assert "creep" not in SagDiagnosis(SagProblem(one, spec, model="rod")).candidates()
    rate = 0.02                                        # compliance +2 %/s
    frames = []
    for k, t in enumerate(np.linspace(0.0, 10.0, 6)):
        s, xy = truth_sag(spec, E_TRUE / (1 + rate * t))
        frames.append(measure(s, xy, noise=NOISE, seed=20 + k, every=3, t_s=float(t)))
    d = diagnose_sag(frames, spec, model="rod")
    assert [e.name for e in d.effects] == ["creep"]
    assert d.effects[0].value == pytest.approx(rate, rel=0.1)
    assert d.after.params["E"] == pytest.approx(E_TRUE, rel=0.02)
    assert abs(d.before.params["E"] / E_TRUE - 1) > 0.05
    del elastica_sag


@pytest.mark.slow
def test_false_alarm_rate_clean_sag(spec):
    """Clean data, 20 noise seeds: an effect is claimed in at most 1 (5 %)."""
    s, xy = truth_sag(spec, E_TRUE)
    claims = 0
    for seed in range(20):
        d = diagnose_sag(measure(s, xy, noise=NOISE, seed=200 + seed, every=2), spec, model="rod")
        claims += bool(d.effects)
    assert claims <= 1, claims


# ------------------------------------------------------------------ naming rules
def _names(d):
    return [e.name for e in d.effects]


@pytest.mark.parametrize("case", ["shrunk", "clamp_against_moment", "tilt_beyond_3deg"])
def test_impossible_values_are_never_named(spec, case):
    """The residual of each case is fitted best by an effect at a value the set-up cannot
    have: a strip shown *smaller* than its declared length (parallax < 1: a strip in front
    of the paper only magnifies), a root turned *against* the root moment, a 6 deg grid
    tilt (more than the 3 deg a level set-up allows unless declared). Nothing is named at
    such a value; the record says the structure is unexplained."""
    if case == "shrunk":
        s, xy = truth_sag(spec, E_TRUE)
        xy = xy * 0.97
    elif case == "clamp_against_moment":
        s, xy = truth_sag(spec, E_TRUE, clamp_k=-0.5)
        assert xy[1, 1] > xy[0, 1]            # the root really turns up
    else:
        s, xy = truth_sag(spec, E_TRUE)
        xy = rotate(xy, math.radians(6.0))
    d = diagnose_sag(measure(s, xy, noise=NOISE, seed=11, every=2), spec, model="rod")
    rec = d.to_record()
    for e in rec["effects"]:
        lo, hi = e["range"]
        assert (lo is None or e["value"] >= lo) and (hi is None or e["value"] <= hi), e
    wrong = {"shrunk": "parallax", "clamp_against_moment": "clamp_rotation",
             "tilt_beyond_3deg": "gravity_tilt"}[case]
    assert wrong not in _names(d), d.trials
    assert d.unexplained_structure or d.ambiguous, d.summary()
    if d.out_of_range:
        assert rec["out_of_range"][0]["name"] == wrong
        assert "outside its physical range" in d.summary()


def test_declared_large_tilt_is_named(spec):
    """The same 6 deg tilt with the set-up declaring tilts up to 10 deg: named."""
    from matcal.diagnose import SetUp
    s, xy = truth_sag(spec, E_TRUE)
    d = diagnose_sag(measure(s, rotate(xy, math.radians(6.0)), noise=NOISE, seed=11, every=2),
                     spec, model="rod", setup=SetUp.from_specimen(spec, max_tilt_deg=10.0))
    assert _names(d) == ["gravity_tilt"]
    assert d.effects[0].value == pytest.approx(-6.0, abs=0.3)   # grid turned cw
    assert d.to_record()["effects"][0]["range"] == [-10.0, 10.0]


@pytest.mark.parametrize("noise,seed", [(0.010, 1), (0.010, 2), (0.002, 3)])
def test_clean_sag_at_a_tiny_residual_is_not_flagged(spec, noise, seed):
    """A clean sag whose residual is already ~0.01 mm: any structure the BIC may see is
    below what the measurement can claim (0.01 mm resolution bound): nothing named."""
    s, xy = truth_sag(spec, E_TRUE)
    d = diagnose_sag(measure(s, xy, noise=noise, seed=seed, every=2), spec, model="rod",
                     min_floor=0.01)
    assert d.effects == (), d.trials
    assert not d.ambiguous and not d.unexplained_structure
    assert d.after.params["E"] == pytest.approx(E_TRUE, rel=0.01)


def test_named_effect_says_how_it_passed(spec):
    s, xy, truth = _case(spec, "parallax")
    d = diagnose_sag(measure(s, xy, noise=NOISE, seed=11, every=2), spec, model="rod")
    e = d.to_record()["effects"][0]
    assert e["name"] == "parallax" and e["range"][0] == 1.0 and e["range"][1] > 1.03
    p = e["passed"]
    assert p["in_range"] is True and p["delta_bic"] < -10
    assert "residual" in p["matters_by"] and p["explained_rms"] > p["noise_floor"]
    assert set(p["parameter_shift"]) == {"E"}
    sh = p["parameter_shift"]["E"]
    assert sh["before"] == pytest.approx(d.before.params["E"])
    assert sh["after"] == pytest.approx(d.after.params["E"])


def test_taper_record_keeps_the_plain_fit(spec):
    """A taper: the curvature that lowers most of its residual leaves structure and
    the strip's root, middle and tip parts still need different moduli, so it is not
    named (``inconsistent``); the record's E is the plain fit's, not a refit with an
    effect the data contradict."""
    from matcal.diagnose.best import sag_result
    from matcal.fit.modulus import SagProblem
    s, xy = truth_sag(spec, E_TRUE, taper=0.3)
    prob = SagProblem(measure(s, xy, noise=NOISE, seed=11, every=2), spec, model="rod")
    d = diagnose_sag(None, spec, problem=prob)
    assert d.unexplained_structure and not d.effects, d.summary()
    assert [c["name"] for c in d.inconsistent] == ["initial_curvature"]
    res = sag_result(d, d.before.state)
    assert res.params["E"].value == pytest.approx(d.before.params["E"])
    assert abs(res.params["E"].value / E_TRUE - 1) < 0.05        # the plain fit: +2.8 %
    # a clean diagnosis is left alone
    c = diagnose_sag(measure(*_case(spec, "parallax")[:2], noise=NOISE, seed=11, every=2), spec,
                     model="rod")
    assert "ambiguity" not in sag_result(c, c.before.state).budget["E"]


# ------------------------------------------------------------- the clamp face as a plumb line
FACE_SIGMA_MM = 0.012             # the points' accuracy (0.1 px at 0.12 mm/px)
FACE_STD_DEG = 0.15               # the face angle's (matcal.pipeline.modulus.FACE_ANGLE_STD_DEG)


@pytest.fixture(scope="module")
def soft_spec():
    """A 35 mm overhang of a soft (Ecoflex-like) strip: it hangs steeply at 70 kPa."""
    return make_specimen("sag", material={"name": "Ecoflex 30", "density_kg_m3": 1070.0},
                         geometry={"length_mm": 16.7 + 35.0})


def _soft(spec, *, tilt_deg=0.0, clamp_k=None, face_deg=None, seed=1):
    import dataclasses

    from matcal.fit.modulus import as_centerline
    s, xy = truth_sag(spec, 7.0e4, clamp_k=clamp_k)
    m = as_centerline(measure(s, rotate(xy, math.radians(tilt_deg)), noise=FACE_SIGMA_MM,
                              seed=seed, every=8))
    if face_deg is not None:
        m = dataclasses.replace(m, clamp_angle_rad=math.radians(face_deg),
                                clamp_angle_weight_mm=FACE_SIGMA_MM / math.radians(FACE_STD_DEG))
    return diagnose_sag(m, spec, model="rod", min_floor=FACE_SIGMA_MM, systematic=FACE_SIGMA_MM)


def test_the_clamp_face_names_a_tilt_the_shape_cannot(soft_spec):
    """A 0.6 deg tilt of a steeply hanging strip bends it like a 2.5 % change of E: the
    shape alone does not name it; the block's face, turned with it, does."""
    blind = _soft(soft_spec, tilt_deg=0.6)
    assert not blind.effects and blind.before.params["E"] / 7.0e4 - 1 > 0.02
    d = _soft(soft_spec, tilt_deg=0.6, face_deg=0.7)       # face measured 0.1 deg off
    assert [e.name for e in d.effects] == ["gravity_tilt"], d.trials
    assert d.effects[0].value == pytest.approx(-0.6, abs=0.1)   # the camera's view, left clamp
    assert d.after.params["E"] == pytest.approx(7.0e4, rel=0.01)


@pytest.mark.parametrize("face_deg,seed", [(0.3, 1), (-0.3, 2), (0.0, 3)])
def test_a_level_face_keeps_a_clean_strip_clean(soft_spec, face_deg, seed):
    """Face angles up to 2 of its sigmas off the grid's vertical name nothing."""
    d = _soft(soft_spec, face_deg=face_deg, seed=seed)
    assert not d.effects and not d.ambiguous, d.trials
    assert d.after.params["E"] == pytest.approx(7.0e4, rel=0.01)


def test_a_level_face_tells_a_compliant_clamp_from_a_tilt(soft_spec):
    """A compliant clamp turns the root (0.55 deg) inside a level block: by its shape
    alone the look-alike of a tilt; the face, along the grid, says which it is."""
    alike = _soft(soft_spec, clamp_k=0.8, seed=2)
    assert [set(a["names"]) for a in alike.ambiguous] == [{"clamp_rotation", "gravity_tilt"}]
    d = _soft(soft_spec, clamp_k=0.8, face_deg=0.0, seed=2)
    assert [e.name for e in d.effects] == ["clamp_rotation"], d.trials
    assert d.after.params["E"] == pytest.approx(7.0e4, rel=0.01)
