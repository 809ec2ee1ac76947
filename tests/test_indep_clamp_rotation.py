"""Large clamp rotations on independent scenes: a root turned 5-10 deg with the moment is
physical and is named (or ambiguous with a look-alike of identify.look_alikes), never
"out of range" because a look-alike that would need an impossible value fits first.

Cases drawn from tests/indep's own seeds (not the benchmark's), the first three whose
injected rotation is beyond -5 deg; slow (three rendered sag photos).
"""
from __future__ import annotations

import pytest

from indep.confusion import pick_cases, run_case
from indep.scoring import verdict


def _large_rotations(n=3, seed=7):
    return pick_cases("clamp_rotation", lambda c: c.effect.value < -5.0, n, seed)


@pytest.mark.slow
@pytest.mark.parametrize("case", _large_rotations(), ids=lambda c: c[0])
def test_large_clamp_rotation_is_named(case, tmp_path):
    row = run_case(case, workdir=tmp_path)
    assert row["outcome"] != "failed", row["error"]
    v = verdict(row)
    assert v in ("right", "ambiguous_lookalike"), (v, row["effects"], row["ambiguous"],
                                                     row["record_out_of_range"])
    assert not row["out_of_range"]
    assert abs(row["E_after_err"]) < 0.03, row["E_after_err"]
