"""matcal.record.finite: non-finite numbers are named and left out of a record."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from matcal.record.finite import drop_nonfinite


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, np.float64("nan")])
def test_nonfinite_values_become_null_and_are_named(bad):
    rec = {"measurement": {"damping_ratio": 0.003, "backbone": {"amplitude": [1.0, bad]}},
           "diagnosis": {"tried": [{"name": "second_mode", "max_correlation": bad}]},
           "n": 3, "flag": True, "name": "x", "none": None}
    clean, paths = drop_nonfinite(rec)
    assert paths == ["measurement.backbone.amplitude[1]", "diagnosis.tried[0].max_correlation"]
    assert clean["measurement"]["backbone"]["amplitude"] == [1.0, None]
    assert clean["n"] == 3 and clean["flag"] is True and clean["none"] is None
    json.dumps(clean, allow_nan=False)
    assert math.isnan(rec["diagnosis"]["tried"][0]["max_correlation"]) or \
        math.isinf(rec["diagnosis"]["tried"][0]["max_correlation"])   # input untouched


def test_finite_record_is_unchanged():
    rec = {"a": [1.0, 2.0], "b": {"c": np.float64(3.0), "d": (1, 2)}}
    clean, paths = drop_nonfinite(rec)
    assert paths == [] and clean == rec
