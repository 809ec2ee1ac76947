"""matcal.diagnose.loop: the naming verdict of one round (_decide) on constructed refits."""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from matcal.diagnose.loop import _decide


def _refit(name, rss, *, decisive=True, evidence=True, in_range=True, matters=True, k=4):
    return {"name": name, "trial": SimpleNamespace(rss=rss, k=k), "decisive": decisive,
            "evidence": evidence, "ev": {"in_range": in_range},
            "matters": {"matters": matters}, "n_eff": 150.0, "dbic": -100.0}


@pytest.mark.parametrize("rss_unsep", [0.5, 0.9])
def test_a_better_fit_that_is_not_separable_makes_the_round_ambiguous(rss_unsep):
    """A decisive effect is not named when an admissible one with the same evidence but a
    parameter correlated with a nuisance explains the residual better: ambiguous, the
    better fit first (it is what the record carries)."""
    dec, unsep = _refit("parallax", 1.0), _refit("clamp_rotation", rss_unsep, decisive=False)
    verdict, best, rivals = _decide([dec, unsep])
    assert verdict == "ambiguous"
    assert best["name"] == "clamp_rotation" and [r["name"] for r in rivals] == ["parallax"]


@pytest.mark.parametrize("rss_unsep", [2.0, 5.0])
def test_a_clearly_worse_unseparable_fit_does_not_block_the_name(rss_unsep):
    dec, unsep = _refit("parallax", 1.0), _refit("clamp_rotation", rss_unsep, decisive=False)
    verdict, best, rivals = _decide([dec, unsep])
    assert verdict == "named" and best["name"] == "parallax" and not rivals


def test_an_unseparable_fit_without_evidence_or_out_of_range_does_not_count():
    dec = _refit("parallax", 1.0)
    weak = _refit("clamp_rotation", 0.5, decisive=False, evidence=False)
    wrong = _refit("gravity_tilt", 0.5, decisive=False, in_range=False)
    assert _decide([dec, weak, wrong])[0] == "named"


def test_the_best_explanation_immaterial_stops_the_round():
    """A decisive but immaterial best explanation: a clearly worse material one that
    passes (c) is not named in its place."""
    best = _refit("backbone", 1.0, matters=False)
    worse = _refit("second_mode", 3.0)
    verdict, winner, _ = _decide([best, worse])
    assert verdict == "below_floor" and winner["name"] == "backbone"
