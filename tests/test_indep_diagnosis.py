"""A fast subset of the independent confusion-matrix benchmark (benchmarks/diagnose.py
--independent): the hard targets that must hold on every case.

No named effect outside its physical range, no effect named on a clean scene,
and on clean scenes E within 3 % and the damping ratio within 5 % after the
loop. Scenes from tests/indep (not matcal.synth), 1280x720, looks within the
filming guide.
"""
from __future__ import annotations

import pytest

from indep.confusion import case_list, run_case

_ALL = {c[0]: c for c in case_list(3, seed=11)}
SUBSET = ["clean-sag-000", "clean-sag-001", "clean-sag-002", "clean-decay-000",
          "parallax-sag-000", "clamp_rotation-sag-000", "gravity_tilt-sag-000",
          "initial_curvature-sag-000", "air_drag-decay-000", "coulomb_friction-decay-000"]


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    work = tmp_path_factory.mktemp("indep")
    return {cid: run_case(_ALL[cid], workdir=work, decay_s=4.0, size=(1280, 720))
            for cid in SUBSET}


#: cases whose strip measurement fails today, with matcal's error (the seeds are
#: fixed, so these fail every time -- strict: a fixed tracker must say so here)
MEASUREMENT_FAILS: dict = {}


def _cases(ids):
    return [pytest.param(c, marks=pytest.mark.xfail(strict=True, reason=MEASUREMENT_FAILS[c]))
            if c in MEASUREMENT_FAILS else c for c in ids]


@pytest.mark.parametrize("cid", _cases(SUBSET))
def test_measured_and_no_named_effect_out_of_range(rows, cid):
    r = rows[cid]
    assert r["outcome"] != "failed", r["error"]
    assert not r["out_of_range"], r["out_of_range"]


@pytest.mark.parametrize("cid", _cases([c for c in SUBSET if c.startswith("clean")]))
def test_clean_scene_no_false_alarm_and_parameters_recovered(rows, cid):
    r = rows[cid]
    assert r["outcome"] != "failed", r["error"]
    assert not r["named"], (r["named"], r["effects"])
    if r["test"] == "sag":
        assert abs(r["E_after_err"]) < 0.03, r
    else:
        assert abs(r["zeta_after_err"]) < 0.05, r
