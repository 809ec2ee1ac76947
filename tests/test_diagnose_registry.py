"""The effect registry: one definition per effect, read by the fit, schema, report, synth."""
from __future__ import annotations

import math

import pytest

from matcal.diagnose import registry
from matcal.diagnose.registry import REGISTRY, SetUp, effect

#: the contract's vocabulary (shared/contracts.md, "Effect names")
CONTRACT = ("parallax", "clamp_rotation", "gravity_tilt", "initial_curvature", "creep",
            "air_drag", "coulomb_friction", "second_mode", "gravity_prestress")


def test_vocabulary_is_the_contracts():
    assert set(CONTRACT) <= set(registry.VOCABULARY)
    assert len(set(registry.VOCABULARY)) == len(registry.VOCABULARY)


def test_readers_take_the_registry():
    from matcal.fit.modulus import SAG_EFFECTS
    from matcal.record import EFFECT_NAMES
    from matcal.report.text import _EFFECT_TEXT
    from matcal.synth.effects import EFFECTS
    assert EFFECT_NAMES == registry.VOCABULARY
    assert set(_EFFECT_TEXT) == set(REGISTRY)
    assert set(EFFECTS) == {n for n, e in REGISTRY.items() if e.synth}
    for name in registry.SAG_CANDIDATES:
        assert SAG_EFFECTS[name][0] == tuple(p.name for p in REGISTRY[name].params)


@pytest.mark.parametrize("name", CONTRACT)
def test_every_effect_is_complete(name):
    e = effect(name)
    assert e.test in ("sag", "decay")
    assert e.params and all(p.bounds[0] <= p.null <= p.bounds[1] for p in e.params)
    assert e.signature and e.meaning and "{v}" in e.report and e.model
    lo, hi = e.range()
    assert lo <= hi


@pytest.mark.parametrize("name,inside,outside", [
    ("parallax", [1.0, 1.05], [0.99, 1.2]),
    ("clamp_rotation", [-5.0, 0.0], [0.5, -12.0]),        # deg: only with the moment (down)
    ("gravity_tilt", [-2.5, 2.5], [3.5, -5.0]),
    ("creep", [0.0, 0.05], [-0.01]),
    ("air_drag", [0.0, 0.02], [-1e-4]),
    ("coulomb_friction", [0.0, 10.0], [-1.0]),
    ("gravity_prestress", [1.0], [0.2, 2.0]),
])
def test_physical_sign_and_bounds(name, inside, outside):
    lo, hi = effect(name).range(SetUp(free_length_mm=90.0))
    assert all(lo <= v <= hi for v in inside)
    assert not any(lo <= v <= hi for v in outside)


def test_parallax_bound_from_the_camera_distance():
    """D / (D - h_max): a strip at most 20 mm in front of paper 400 mm from the camera."""
    assert effect("parallax").range(SetUp(camera_distance_mm=400.0, max_depth_mm=20.0)) == \
        pytest.approx((1.0, 400.0 / 380.0))
    assert effect("parallax").range()[1] == pytest.approx(1 / (1 - registry.MAX_DEPTH_RATIO))


def test_curvature_bound_scales_with_the_free_length():
    lo, hi = effect("initial_curvature").range(SetUp(free_length_mm=100.0))
    assert hi == pytest.approx(registry.MAX_CURVATURE_TURN_RAD / 100.0) and lo == -hi


def test_coulomb_bound_is_what_still_moves():
    f1, a0 = 2.0, 10.0
    assert effect("coulomb_friction").range(SetUp(f1_hz=f1, amplitude=a0))[1] == \
        pytest.approx((2 * math.pi * f1) ** 2 * a0)


@pytest.mark.parametrize("f,se,k", [(4.8, 0.0, 2), (4.83, 0.0, 2), (4.9, 0.0, None),
                                    (4.9, 0.05, 2), (9.4, 0.0, None), (7.2, 0.0, 3),
                                    (2.4, 0.0, None)])
def test_harmonics_of_f1(f, se, k):
    assert registry.harmonic_of(f, 2.4, se) == k


def test_mode2_frequency_window():
    lo, hi = registry.mode2_frequency_range(SetUp(f1_hz=2.4, mode2_hz=9.4))
    assert (lo, hi) == pytest.approx((9.4 * 0.95, 9.4 * 1.05))


def test_decay_hooks_compose():
    """The registry's decay hooks give the same signal as the closed forms."""
    import numpy as np
    from matcal.diagnose.decayterms import decay_envelope, decay_signal
    t = np.linspace(0, 5, 400)
    p = {"offset_mm": 0.1, "amplitude_mm": 10.0, "phase_rad": 0.2, "frequency_hz": 2.0,
         "damping_ratio": 0.01, "air_drag_per_mm": 0.003}
    w = 2 * math.pi * 2.0 / math.sqrt(1 - 1e-4)
    y = decay_signal(t, p, [registry.hook("air_drag")(p, w)])
    A = decay_envelope(t, 10.0, 0.01 * w, 4 * 0.003 * w / (3 * math.pi))
    assert np.allclose(y, 0.1 + A * np.cos(2 * math.pi * 2.0 * t + 0.2))
    # a generic rate term integrates to the same envelope
    y2 = decay_signal(t, p | {"air_drag_per_mm": 0.0},
                      [{"rate": lambda a: 4 * 0.003 * w / (3 * math.pi) * a * a}])
    assert np.allclose(y2, y, atol=1e-5)
