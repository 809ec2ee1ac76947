"""The look-alike matrix of the sag effects, measured from the fit's own Jacobian."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import SPECIMENS
from matcal.fit.identify import SAME_SIGNATURE, look_alikes
from matcal.specimen import load_specimen


@pytest.fixture(scope="module")
def spec():
    return load_specimen(SPECIMENS / "moldstar30_sag.toml")


def _ij(la, a, b):
    return la.names.index(a), la.names.index(b)


@pytest.mark.parametrize("L", [40.0, 50.0])
def test_clamp_rotation_and_tilt_share_a_signature_at_small_deflection(spec, L):
    """Nearly linear bending: a compliant clamp turns the whole strip rigidly, like a tilted
    grid -- one photo cannot tell them apart at any size of effect."""
    la = look_alikes(spec, 1e6, (L,))
    i, j = _ij(la, "clamp_rotation", "gravity_tilt")
    assert la.correlation[i, j] > SAME_SIGNATURE
    assert la.separation[i, j] < 0.1
    assert ("clamp_rotation", "gravity_tilt") in [(a, b) for a, b, _, _ in la.pairs()]


def test_a_second_overhang_separates_clamp_rotation_from_tilt(spec):
    """Fitted jointly, the root angle follows each view's root moment, a tilt does not."""
    L = spec.geometry.free_length_mm
    one = look_alikes(spec, 1e6, (0.6 * L,))
    two = look_alikes(spec, 1e6, (L, 0.6 * L))
    i, j = _ij(one, "clamp_rotation", "gravity_tilt")
    assert abs(two.correlation[i, j]) < 0.9 < one.correlation[i, j]
    assert two.separation[i, j] > 100 * one.separation[i, j]


def test_the_ends_carry_the_parallax_signature(spec):
    """Parallax changes the apparent arc length: weighting the tip/root terms more
    separates it from the shape effects."""
    weak = look_alikes(spec, 1e6, end_weight=0.1)
    strong = look_alikes(spec, 1e6, end_weight=1.0)
    for other in ("clamp_rotation", "gravity_tilt", "initial_curvature"):
        i, j = _ij(weak, "parallax", other)
        assert strong.separation[i, j] > 4 * weak.separation[i, j]


@pytest.mark.parametrize("sigma", [0.05, 0.01])
def test_separation_scales_with_the_noise(spec, sigma):
    a = look_alikes(spec, 1e6, sigma_mm=0.05)
    b = look_alikes(spec, 1e6, sigma_mm=sigma)
    off = ~np.eye(len(a.names), dtype=bool)
    assert np.allclose(b.separation[off], a.separation[off] * (0.05 / sigma) ** 2)
    assert np.allclose(a.correlation, a.correlation.T)


def test_plan_says_which_pairs_one_photo_cannot_tell_apart(spec):
    from matcal.fit.plan import plan_tests
    p = plan_tests(spec, 1e6, decay=False)
    text = p.table()
    assert "look-alike effects in one sag photo" in text
    assert "two overhangs fitted jointly" in text
    d = p.to_dict()["look_alikes"]
    assert len(d) == 2 and len(d[1]["overhangs_mm"]) == 2
    for pair in d[0]["look_alikes"]:
        assert pair["remedy"] and len(pair["names"]) == 2
        assert pair["separation"] < 6


def _loop_on_clamp_spring(L, clamp_k, seed):
    """A compliant clamp on an ``L`` mm overhang; (specimen, root angle deg, Diagnosis)."""
    import math
    from conftest import make_specimen
    from matcal.diagnose import diagnose_sag
    from test_fit_modulus import measure, truth_sag
    spec = make_specimen("sag", geometry={"clamp_mm": 105.0 - L})
    s, xy = truth_sag(spec, 1e6, clamp_k=clamp_k)
    root = math.degrees(math.atan2(xy[1, 1] - xy[0, 1], xy[1, 0] - xy[0, 0]))
    return spec, root, diagnose_sag(measure(s, xy, noise=0.05, seed=seed, every=2), spec,
                                    model="rod")


def _separation_at(la, a, b, size_deg):
    """The look-alike matrix's separation of a / b at ``size_deg`` (it goes as size^2)."""
    i, j = _ij(la, a, b)
    return la.separation[i, j] * size_deg ** 2


@pytest.mark.parametrize("L,clamp_k,seed", [(50.0, 1.0, 3), (50.0, 2.0, 4),
                                            pytest.param(50.0, 1.0, 4, marks=pytest.mark.slow)])
def test_the_loop_calls_ambiguous_what_the_plan_calls_look_alike(L, clamp_k, seed):
    """A 50 mm overhang, root turned by 0.9-1.7 deg (a tilt of that size is admissible):
    the plan's matrix puts clamp_rotation ~ gravity_tilt below the ambiguity margin and
    the loop reports exactly that pair as ambiguous, E over both covering the truth."""
    from matcal.diagnose.loop import AMBIGUITY_DBIC
    spec, root, d = _loop_on_clamp_spring(L, clamp_k, seed)
    la = look_alikes(spec, 1e6, (L,), sigma_mm=0.05)
    assert _separation_at(la, "clamp_rotation", "gravity_tilt", root) < AMBIGUITY_DBIC
    assert ("clamp_rotation", "gravity_tilt") in [(a, b) for a, b, _, _ in la.pairs()]
    assert not d.effects, d.summary()
    assert [set(a["names"]) for a in d.ambiguous] == [{"clamp_rotation", "gravity_tilt"}]
    lo, hi = d.ambiguous[0]["parameters"]["E"]
    assert lo < 1.01e6 and hi > 0.99e6


@pytest.mark.slow
def test_the_loop_names_what_the_plan_separates():
    """The specimen's own 88 mm overhang, root turned by ~6 deg: the matrix' separation at
    that size is far above the margin and the loop names clamp_rotation, no ambiguity."""
    from matcal.diagnose.loop import AMBIGUITY_DBIC
    spec, root, d = _loop_on_clamp_spring(105.0 - 16.7, 0.5, 11)
    la = look_alikes(spec, 1e6, sigma_mm=0.05)
    assert _separation_at(la, "clamp_rotation", "gravity_tilt", root) > 3 * AMBIGUITY_DBIC
    assert [e.name for e in d.effects] == ["clamp_rotation"] and not d.ambiguous
