"""matcal's pipeline on clean scenes of the independent generator (tests/indep).

E from sag photos within 3 % and the damping ratio of decay videos within
5 % of the generator's truth, over randomised looks. Looks on which matcal's
measurement fails today are kept as strict xfails that name the failure, so
that a fix shows up as an XPASS.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from indep import as_specimen, random_look, random_modulus, random_specimen, render_decay, \
    render_sag
from indep.pipeline import fit_decay, fit_sag

DATA = Path(__file__).resolve().parent / "data"


def _fails(reason):
    from matcal.errors import MeasurementError
    return pytest.mark.xfail(strict=True, raises=MeasurementError, reason=reason)


SAG_LOOKS = [
    pytest.param("blue", "anodised", (1280, 720), id="blue-anodised-720"),
    pytest.param("red", "anodised", (1920, 1080), id="red-anodised-1080", marks=pytest.mark.slow),
    pytest.param("white_translucent", "anodised", (1920, 1080), id="translucent-anodised-1080"),
    pytest.param("red", "aluminium", (1280, 720), id="red-aluminium-720"),
    pytest.param("blue", "printed_white", (1920, 1080), id="blue-printedwhite-1080"),
    pytest.param("black", "anodised", (1280, 720), id="black-anodised-720"),
]


@pytest.mark.parametrize("strip,clamp,size", SAG_LOOKS)
def test_clean_sag_recovers_E(tmp_path, strip, clamp, size):
    rng = np.random.default_rng(_seed(strip, clamp, "sag"))
    look = random_look(rng, strip=strip, clamp=clamp, size=size)
    material = "Ecoflex 30" if strip == "white_translucent" else "Mold Star 30"
    E = random_modulus(rng, material)
    spec = random_specimen(rng, "sag", material, E)
    _, truth = render_sag(spec, E, look, seed=7, path=tmp_path / "sag")
    r = fit_sag(truth["media"], as_specimen(spec))
    assert r["E_after"] == pytest.approx(E, rel=0.03), (r, look)
    assert r["E_before"] == pytest.approx(E, rel=0.03), (r, look)


def _seed(*words) -> int:
    """A stable seed from the case's words (Python's hash() is salted per process)."""
    return sum((i + 1) * ord(c) for i, c in enumerate("-".join(words)))


DECAY_LOOKS = [
    pytest.param("blue", "anodised", (1280, 720), id="blue-anodised-720"),
    pytest.param("red", "anodised", (1920, 1080), id="red-anodised-1080", marks=pytest.mark.slow),
    pytest.param("white_translucent", "anodised", (1280, 720), id="translucent-anodised-720",
                 marks=[pytest.mark.slow,
                        _fails("matcal.video.strip on the first frame: 'strip not found: only "
                               "4.5 mm of the 58.45 mm free length could be followed' for a "
                               "translucent Ecoflex strip in a 1280x720 decay video")]),
]


@pytest.mark.parametrize("strip,clamp,size", DECAY_LOOKS)
def test_clean_decay_recovers_damping_ratio(tmp_path, strip, clamp, size):
    rng = np.random.default_rng(_seed(strip, clamp, "decay"))
    look = random_look(rng, video=True, strip=strip, clamp=clamp, size=size)
    material = "Ecoflex 30" if strip == "white_translucent" else "Mold Star 30"
    E = random_modulus(rng, material)
    spec = random_specimen(rng, "decay", material, E)
    L = spec["geometry"]["length_mm"] - spec["geometry"]["clamp_mm"]
    truth = render_decay(spec, E, look, tmp_path / "decay", zeta=0.012, release_mm=0.08 * L,
                         duration_s=4.0, seed=3)
    r = fit_decay(truth["media"], as_specimen(spec), E)
    zeta, f1 = truth["zeta"][0], truth["f_hz"][0]
    assert r["frames_lost"] <= 0.05 * r["frames"], r
    assert r["zeta_after"] == pytest.approx(zeta, rel=0.05), r
    assert 1 / r["period_s"] == pytest.approx(f1 * np.sqrt(1 - zeta ** 2), rel=5e-3), r


def test_gappy_tracked_trace_gives_a_clear_error():
    """The tracked tip of an independent decay video whose large swings were lost
    (147 samples left of 4 s): one line saying it is not a decay, no IndexError."""
    from matcal.errors import InputError
    from matcal.fit.trace import analyse_trace
    d = np.loadtxt(DATA / "indep_gappy_decay_trace.csv", delimiter=",", skiprows=1)
    with pytest.raises(InputError, match="not a decay"):
        analyse_trace(d[:, 0], d[:, 1], kind="displacement", unit="mm")
