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
        assert pair["separation"] < 10
