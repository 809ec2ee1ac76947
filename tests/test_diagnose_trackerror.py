"""The tracker's systematic error shapes in the decay diagnosis (matcal.diagnose.trackerror).

Rule (c) holds a decay effect against the tracker's systematic error scale
only for the part of its residual signature the tracker's error shapes
(offset, scale, speed and position forms: matcal.video.accuracy) can mimic.
Truth: the modal equation integrated by scipy (tests/test_diagnose_decay.py),
60 fps, 5 s, Gaussian noise; a 0.1 px edge error at 0.2 mm/px.
"""
from __future__ import annotations

import numpy as np
import pytest
from test_diagnose_decay import F1, ZETA, decay_trace

from matcal.diagnose import diagnose_decay
from matcal.diagnose.trackerror import mimicked_rms, resolved_against
from matcal.video.accuracy import RESOLUTION_PX, SHAPES, tip_error_shapes

#: a video's tip edge at 0.1 px systematic error and 0.2 mm/px
SYSTEMATIC_MM = RESOLUTION_PX * 0.2


def test_resolution_px_is_the_trackers_and_still_importable_where_it_was():
    from matcal.cli.fit_modulus import RESOLUTION_PX as cli_px
    from matcal.pipeline.modulus import END_PX, RESOLUTION_PX as mod_px
    from matcal.video import RESOLUTION_PX as video_px
    from matcal.video.accuracy import END_PX as end_px
    assert mod_px == video_px == cli_px == RESOLUTION_PX == 0.1 and END_PX == end_px == 1.0


def _clean(dur=5.0):
    t = np.arange(0.0, dur, 1 / 60)
    w = 2 * np.pi * F1
    return t, 10.0 * np.exp(-ZETA * w * t) * np.cos(w * t)


def test_error_shapes_are_unit_rms_columns():
    t, x = _clean()
    B = tip_error_shapes(t, x)
    assert B.shape == (t.size, len(SHAPES))
    assert np.sqrt(np.mean(B * B, axis=0)) == pytest.approx(np.ones(len(SHAPES)))


@pytest.mark.parametrize("shape", ["speed|speed|", "|speed|", "position^3", "sign(speed)"])
def test_a_tracker_shape_is_mimicked_in_full_and_an_unrelated_signal_not(shape):
    """A signature that is one of the tracker's shapes is mimicked entirely; a decaying
    sinusoid at an unrelated frequency (e.g. a mode at 3.7 f1) hardly at all."""
    t, x = _clean()
    s = 0.01 * tip_error_shapes(t, x)[:, SHAPES.index(shape)]
    assert mimicked_rms(t, x, None, s) == pytest.approx(0.01, rel=1e-6)
    other = 0.01 * np.exp(-3 * t) * np.cos(2 * np.pi * 3.7 * F1 * t + 0.3)
    assert mimicked_rms(t, x, None, other) < 0.25 * np.sqrt(np.mean(other ** 2))


def test_resolved_against_reduces_to_the_any_shape_rule():
    e = 0.02
    assert not resolved_against(0.015, 0.015, e)      # all mimicable: explained must exceed e
    assert resolved_against(0.025, 0.025, e)
    assert resolved_against(0.015, 0.003, e)          # little mimicable: own evidence counts
    assert not resolved_against(0.0, 0.0, e)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_small_air_drag_below_the_systematic_scale_is_named(seed):
    """c_d = 3e-4 /mm explains ~0.013 mm RMS of the trace, less than the tracker's 0.02 mm,
    yet biases the plain zeta by +7 % (many ci95): its signature (damping growing with
    amplitude) is little of what a tracker's error can look like, so it is named and
    the damping ratio after the loop is its linear part."""
    t, x = decay_trace(cd=3e-4, noise=0.02, dur=5.0, seed=seed)
    d = diagnose_decay(t, x, systematic=SYSTEMATIC_MM)
    assert [e.name for e in d.effects] == ["air_drag"], d.trials
    p = d.to_record()["effects"][0]["passed"]
    assert p["explained_rms"] < SYSTEMATIC_MM                # the old any-shape rule's miss
    assert d.before.summary["damping_ratio"] / ZETA - 1 > 0.05
    assert d.after.summary["damping_ratio"] == pytest.approx(ZETA, rel=0.02)


def _speed_biased(form, rms, seed):
    t, x = decay_trace(noise=0.02, dur=5.0, seed=seed)
    tc, xc = decay_trace(noise=0.0, dur=5.0, seed=seed)
    v = np.gradient(xc, tc)
    g = {"v": v, "|v|": np.abs(v) - np.abs(v).mean(), "v|v|": v * np.abs(v),
         "sign(v)": np.tanh(v / (0.05 * np.sqrt(np.mean(v * v))))}[form]
    return t, x + rms * g / np.sqrt(np.mean(g * g))


@pytest.mark.parametrize("mode2_hz", [None, 4 * F1])
@pytest.mark.parametrize("form", ["v", "|v|", "v|v|", "sign(v)"])
@pytest.mark.parametrize("rms", [SYSTEMATIC_MM, 2.5 * SYSTEMATIC_MM])
def test_a_speed_bias_of_the_tracker_is_not_air_drag(form, rms, mode2_hz):
    """A clean decay whose tracked tip carries only a bias tied to the tip speed (motion
    blur, edge smear: v, |v|, v|v|, sign v), up to 2.5x the systematic scale: no
    effect of the vocabulary is named -- not air drag, and not a second mode at a
    model f2 that sits at 4 f1, where |v| and sign v put harmonics."""
    t, x = _speed_biased(form, rms, seed=1)
    d = diagnose_decay(t, x, systematic=SYSTEMATIC_MM, mode2_hz=mode2_hz)
    assert [e.name for e in d.effects] == [], d.trials


def test_fast_decaying_second_mode_at_4f1_is_named():
    """A hanging strip whose FE f2 lies at 4.02 f1 and whose Rayleigh damping makes mode 2
    decay at ~10x zeta1 (zeta2 = 0.14: gone within 2 of its cycles), the video starting
    0.15 s after release: the fitted frequency cannot tell it from 4 f1, its decay can
    (a harmonic of the swing follows A1^j, j <= 4). What it explains over the whole
    5 s is below the noise floor; where it acts it is far above: named, in at least 7
    of 8 noise draws (a transient of ~1.5 cycles sometimes leaves its frequency too
    loose to sit within 5 % of the model's f2), and nothing else is ever named."""
    f2 = 4.02 * F1
    named = 0
    for seed in range(51, 59):
        t, x = decay_trace(r2=0.08, f2=f2, z2=0.14, noise=0.03, dur=5.15, seed=seed)
        keep = t >= 0.15
        t, x = t[keep] - 0.15, x[keep]
        d = diagnose_decay(t, x, mode2_hz=f2, systematic=SYSTEMATIC_MM)
        names = [e.name for e in d.effects]
        assert names in ([], ["second_mode"]), d.trials
        if names:
            named += 1
            e = d.to_record()["effects"][0]
            assert e["harmonic"] is None and e["not_a_harmonic"]["mode2_decay_rate_1_s"] > \
                3 * e["not_a_harmonic"]["harmonic_decay_rate_1_s"]
            assert e["passed"]["explained_rms"] < d.structure_after.noise_floor
            assert e["passed"]["local_explained_rms"] > d.structure_after.noise_floor
    assert named >= 7
