"""Creep videos on independent scenes: a creep refit that leaves a white residual is
named, not set aside by the one-modulus check (the frames of one video repeat the
tracker's error along the strip, so the root, middle and tip moduli of its parts are
not independent across frames; the check is asked of a white refit of one photo only).

The two cases of the benchmark's --cases 30 run that the check turned "unexplained" on
main f40151a (E -1.3 % / -3.3 % before the loop); slow (two rendered 8-frame videos).
"""
from __future__ import annotations

import pytest

from indep.confusion import case_list, run_case
from indep.scoring import verdict


@pytest.mark.slow
@pytest.mark.parametrize("cid", ["creep-sag-006", "creep-sag-011"])
def test_white_creep_refit_of_a_video_is_named(cid, tmp_path):
    row = run_case({c[0]: c for c in case_list(30, 0)}[cid], workdir=tmp_path)
    assert row["outcome"] != "failed", row["error"]
    assert verdict(row) == "right", (row["effects"], row["unexplained"])
    assert abs(row["E_after_err"]) < 0.01
