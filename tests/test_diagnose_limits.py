"""matcal.diagnose.limits: the computed detection limits hold for the loop itself.

Half the predicted "named from" size must not be named, twice it must be;
the E bias the limits predict for an unnamed effect is the one the plain fit
shows. Truth shapes from the independent collocation elastica (tests/
test_fit_modulus.truth_sag), fitted with the rod model at the same noise and
end weight the limits were computed for.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import make_specimen
from matcal.diagnose import diagnose_decay, diagnose_sag
from matcal.diagnose.limits import decay_limits, sag_limits
from matcal.fit.geometry import rotate
from matcal.fit.modulus import SagProblem
from test_fit_modulus import measure, truth_sag

E_TRUE, NOISE, END_WEIGHT = 1.0e6, 0.05, 1.0


@pytest.fixture(scope="module")
def spec():
    return make_specimen("sag")


@pytest.fixture(scope="module")
def limits(spec):
    return {lim.name: lim for lim in sag_limits(spec, E_TRUE, sigma_mm=NOISE,
                                                end_weight=END_WEIGHT)}


def _shape(spec, name, size):
    if name == "gravity_tilt":                  # grid turned by +size deg (left clamp)
        s, xy = truth_sag(spec, E_TRUE)
        return s, rotate(xy, math.radians(-size))
    if name == "parallax":
        s, xy = truth_sag(spec, E_TRUE)
        return s, xy * (1.0 + size)
    return truth_sag(spec, E_TRUE, kappa0_per_mm=size)


def _diagnose(spec, name, size, seed):
    s, xy = _shape(spec, name, size)
    prob = SagProblem(measure(s, xy, noise=NOISE, seed=seed, every=2), spec, model="rod",
                      end_weight=END_WEIGHT)
    return diagnose_sag(None, spec, problem=prob)


@pytest.mark.parametrize("name", ["gravity_tilt", "parallax", "initial_curvature"])
@pytest.mark.parametrize("seed", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_below_half_the_limit_nothing_is_named_above_twice_it_is(spec, limits, name, seed):
    lim = limits[name]
    small = _diagnose(spec, name, 0.5 * lim.named, seed)
    assert name not in [e.name for e in small.effects], small.summary()
    large = _diagnose(spec, name, 2.0 * lim.named, seed)
    assert [e.name for e in large.effects][:1] == [name], large.summary()


@pytest.mark.parametrize("seed", [1, 2])
def test_an_unresolvable_tilt_biases_E_as_predicted(spec, limits, seed):
    """Gravity tilt is the one blind spot of a Mold Star photo: below the named limit yet
    biasing E beyond 3 %. The plain fit's E error matches the predicted bias."""
    lim = limits["gravity_tilt"]
    assert lim.blind and lim.size_at_target < lim.named
    size = 0.5 * lim.named
    d = _diagnose(spec, "gravity_tilt", size, seed)
    predicted = lim.bias_at_named * 0.5
    assert abs(d.before.params["E"] / E_TRUE - 1) == pytest.approx(predicted, rel=0.35, abs=0.004)


def test_limits_scale_with_the_noise(spec):
    a = {x.name: x for x in sag_limits(spec, E_TRUE, sigma_mm=0.05)}
    b = {x.name: x for x in sag_limits(spec, E_TRUE, sigma_mm=0.01)}
    for n in a:
        assert b[n].decisive == pytest.approx(a[n].decisive / 5, rel=1e-6)
        assert b[n].size_at_target == pytest.approx(a[n].size_at_target, rel=1e-6)


@pytest.mark.parametrize("factor,seed,named", [(0.4, 1, False), (2.5, 1, True),
                                               pytest.param(0.4, 2, False, marks=pytest.mark.slow),
                                               pytest.param(2.5, 2, True, marks=pytest.mark.slow)])
def test_decay_air_drag_limit(factor, seed, named):
    """Air drag on the reference decay (2.4 Hz, zeta 0.0138, 11.5 mm, 60 fps, 8 s)."""
    from matcal.diagnose.effects import DecayDiagnosis
    lim = {x.name: x for x in decay_limits(2.4, 0.0138, 11.5)}["air_drag"]
    t = np.arange(0.0, 8.0, 1 / 60.0)
    p = {"offset_mm": 0.0, "amplitude_mm": 11.5, "phase_rad": 0.0, "frequency_hz": 2.4,
         "damping_ratio": 0.0138, "air_drag_per_mm": factor * lim.named}
    x = DecayDiagnosis(t, np.cos(t), f0_hz=2.4, zeta0=0.0138).model(p)
    x = x + np.random.default_rng(seed).normal(0.0, 0.05, t.size)
    d = diagnose_decay(t, x, f0_hz=2.4, zeta0=0.0138, candidates=("air_drag",))
    assert ("air_drag" in [e.name for e in d.effects]) is named, d.summary()


# --- the record: an effect below its detection limit is covered by E's uncertainty -------
@pytest.mark.parametrize("tilt_deg,seed,noise", [(0.4, 1, 0.05), (-0.5, 3, 0.05),
                                                  (0.25, 5, 0.03)])
def test_an_undetected_tilt_is_covered_by_the_E_uncertainty(tilt_deg, seed, noise):
    """A gravity tilt below what one photo resolves is not named, yet biases E; the
    record's limits (at the measured noise and effective point count) state the largest
    such bias and E's ci95 covers it (an ``undetected_effect`` budget term when the
    other terms do not)."""
    import dataclasses
    import math

    from matcal.diagnose import diagnose_sag
    from matcal.diagnose.best import sag_result
    from matcal.diagnose.limits import record_sag_limits
    from matcal.fit.geometry import rotate
    from test_fit_modulus import measure, truth_sag
    spec = make_specimen("sag", geometry={"thickness_tol_mm": 0.0})
    s, xy = truth_sag(spec, E_TRUE)
    m = measure(s, rotate(xy, math.radians(tilt_deg)), noise=noise, seed=seed, every=2)
    d = diagnose_sag(m, spec, model="rod")
    assert "gravity_tilt" not in [e.name for e in d.effects]
    lim = record_sag_limits(spec, d.after.params["E"], d, points_per_view=len(m.s_mm),
                            end_weight=0.1)
    d = dataclasses.replace(d, limits=lim)
    tilt = lim["limits"]["gravity_tilt"]
    assert abs(tilt_deg) < tilt["named"]                 # honestly below the limit
    u = lim["undetected"]
    assert u["E_bias"] >= tilt["bias_at_named"] > 0
    res = sag_result(d, d.before.state)
    E, (lo, hi) = res.value("E"), res.params["E"].ci95
    assert hi - E >= 0.999 * u["E_bias"] * E and E - lo >= 0.999 * u["E_bias"] * E
    assert lo <= E_TRUE <= hi
    rec = d.to_record()
    assert rec["detection_limits"]["undetected"]["name"] == u["name"]
    assert "detection limit" in rec["summary"]


@pytest.mark.parametrize("seed", [1, 2])
def test_decay_record_uncertainty_covers_an_undetected_drag(tmp_path, seed):
    """A decay trace (mm) with an air drag below its detection limit (c_d = 1e-4 /mm,
    0.05 mm noise): nothing is named, the plain damping ratio is ~2 % high -- several
    times its statistical ci95 -- and the record's ci95 covers the truth through an
    ``undetected_effect`` term sized by the detection limits."""
    import pandas as pd
    from test_diagnose_decay import ZETA, decay_trace

    from matcal.pipeline import calibrate_damping
    t, x = decay_trace(cd=1e-4, noise=0.05, dur=8.0, seed=seed)
    p = tmp_path / "decay.csv"
    pd.DataFrame({"t_s": t, "x_mm": x}).to_csv(p, index=False)
    res = calibrate_damping([p], verify_cycles=0)
    m, d = res.record["measurement"], res.record["diagnosis"]
    assert d["effects"] == []
    und = d["detection_limits"]["undetected"]
    assert und["name"] == "air_drag" and und["size"] > 1e-4
    z, se = m["damping_ratio"], m["damping_ratio_stderr"]
    stat = res.analyses[0].fit.budget["zeta"]["statistical"].stderr
    assert abs(z - ZETA) > 1.96 * stat                      # the statistical ci95 misses it
    assert abs(z - ZETA) < 1.96 * se                        # the record's covers it
    assert 1.96 * se == pytest.approx(und["zeta_bias"] * z, rel=0.05)
    assert "undetected_effect" in res.analyses[0].fit.budget["zeta"]


def test_a_measured_clamp_face_lowers_the_tilt_limit():
    """With the block's face angle measured (0.15 deg at 0.012 mm points), a tilt of a
    35 mm soft strip is named from about a third of the size the shape alone needs,
    and what it can leave unnamed in E falls with it; the other effects are unchanged."""
    spec = make_specimen("sag", material={"name": "Ecoflex 30", "density_kg_m3": 1070.0},
                         geometry={"length_mm": 16.7 + 35.0})
    kw = dict(sigma_mm=0.012, end_weight=0.1)
    plain = {lim.name: lim for lim in sag_limits(spec, 7.0e4, **kw)}
    face = {lim.name: lim for lim in sag_limits(spec, 7.0e4, face_weight_mm=0.012 / math.radians(0.15),
                                                **kw)}
    assert face["gravity_tilt"].named < 0.5 * plain["gravity_tilt"].named
    assert face["gravity_tilt"].bias_at_named < 0.5 * plain["gravity_tilt"].bias_at_named
    for name in ("parallax", "clamp_rotation", "initial_curvature"):
        assert face[name].named == pytest.approx(plain[name].named, rel=0.02)
