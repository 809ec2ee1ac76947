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
    if name == "gravity_tilt":
        s, xy = truth_sag(spec, E_TRUE)
        return s, rotate(xy, math.radians(2.0)), 2.0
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
