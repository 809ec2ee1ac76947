"""Soft translucent strips on independent scenes: a gravity tilt of the grid behind a
steeply hanging Ecoflex strip bends it like a few per cent of E, below what the shape
resolves at the 0.1 px floor; the clamp block's face, level with gravity, shows it.

Cases drawn from tests/indep's own seeds (not the benchmark's): the first two white
translucent sag scenes with a tilt of 1-3 deg; slow (two rendered sag photos).
"""
from __future__ import annotations

import pytest

from indep.confusion import case_list, pick_cases, run_case
from indep.scoring import verdict


def _soft_tilts(n=2, seed=7):
    return pick_cases("gravity_tilt", lambda c: c.look.strip == "white_translucent"
                      and 1.0 <= abs(c.effect.value) <= 3.0, n, seed)


@pytest.mark.slow
@pytest.mark.parametrize("case", _soft_tilts(), ids=lambda c: c[0])
def test_soft_strip_tilt_is_named_by_the_clamp_face(case, tmp_path):
    row = run_case(case, workdir=tmp_path)
    assert row["outcome"] != "failed", row["error"]
    assert verdict(row) == "right", (row["effects"], row["ambiguous"], row["E_before_err"])
    assert abs(row["E_after_err"]) < 0.03


@pytest.mark.slow
def test_taper_flattened_by_a_curvature_is_not_named(tmp_path):
    """The matrix' 21 % taper of a 23 mm Ecoflex overhang (thickness_taper-sag-009): a
    stress-free curvature leaves a white residual 1.2x the noise floor, yet the root, middle
    and tip thirds still need E 1.36 / 1.29 / 1.33 x the truth (chi^2 52): not the
    explanation, so nothing is named and the record says unexplained (it used to name the
    curvature with high confidence and move E from +22 % to +31 %)."""
    case = {c[0]: c for c in case_list(30, 0)}["thickness_taper-sag-009"]
    row = run_case(case, workdir=tmp_path)
    assert row["outcome"] != "failed", row["error"]
    assert verdict(row) == "oov_honest", (row["effects"], row["ambiguous"])
    assert row["E_after_err"] == pytest.approx(row["E_before_err"])
