"""matcal.diagnose.consistency: one strip, one modulus -- an effect that leaves the root
and tip parts of the strip needing different moduli is not named."""
from __future__ import annotations

import pytest

from conftest import make_specimen
from matcal.diagnose import diagnose_sag
from matcal.diagnose.consistency import split_modulus
from matcal.fit.modulus import SagProblem
from test_fit_modulus import measure, truth_sag

E_TRUE = 1.0e6
NOISE = 0.05


@pytest.fixture(scope="module")
def spec():
    return make_specimen("sag")


def _problem(spec, seed, **kw):
    s, xy = truth_sag(spec, E_TRUE, **kw)
    return SagProblem(measure(s, xy, noise=NOISE, seed=seed, every=2), spec, model="rod")


@pytest.mark.parametrize("seed", [3, 4])
def test_the_right_model_gives_one_modulus_along_the_strip(spec, seed):
    """A stress-free curvature: the plain fit's root and tip parts disagree, the
    refit with the curvature makes them agree within noise (root, middle, tip)."""
    prob = _problem(spec, seed, kappa0_per_mm=0.002)
    plain, fixed = prob.fit(()), prob.fit(("initial_curvature",))
    assert split_modulus(prob, plain)["p"] < 1e-10
    c = split_modulus(prob, fixed)
    assert c["p"] > 0.0027 and c["dof"] == 2
    assert all(e == pytest.approx(E_TRUE, rel=0.02) for e in c["E_parts"])


@pytest.mark.parametrize("taper,seed", [(0.3, 3), (0.3, 4), (-0.3, 3),
                                        pytest.param(-0.3, 4, marks=pytest.mark.slow)])
def test_taper_is_not_named_a_curvature(spec, taper, seed):
    """A thickness taper (outside the vocabulary): the curvature that lowers its
    residual leaves structure and the root and tip parts need different moduli, so
    nothing is named with a value; the structure is unexplained and the record's E
    is not the curvature refit's."""
    prob = _problem(spec, seed, taper=taper)
    d = diagnose_sag(None, spec, problem=prob)
    assert d.unexplained_structure, d.summary()
    assert all(e.extra["confidence"] == "low" for e in d.effects)
    assert "initial_curvature" not in [e.name for e in d.effects], d.summary()
    rec = d.to_record()
    assert rec["unexplained_structure"] is True
    if rec["inconsistent"]:
        bad = rec["inconsistent"][0]
        assert bad["p"] < 0.0027 and len(bad["E_parts"]) == 3
        assert "not a consistent explanation" in d.summary()
