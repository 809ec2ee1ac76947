"""The record carries the best estimate: after the diagnosis adds an effect, `parameters`
and `measurement` are the refit with it and `diagnosis.before` the plain fit -- end to end
through the CLI on synthetic renders with an injected effect (truth from the synth).
The decay (air drag) case is in test_cli_fit_damping_diagnosis.py."""
from __future__ import annotations

import json

import pytest

from conftest import SPECIMENS
from matcal.cli import main

SAG = SPECIMENS / "moldstar30_sag.toml"


def _record(out):
    return json.loads((out / "calibration.json").read_text())


@pytest.mark.parametrize("effect,name,truth,tol", [
    pytest.param("parallax=1.03", "parallax", 1.03, 0.005, marks=pytest.mark.slow),
    ("gravity_tilt=2", "gravity_tilt", 2.0, 0.5)])
def test_sag_record_holds_the_refit(tmp_path, effect, name, truth, tol):
    """fit-modulus on a sag render with a sag effect: E in `parameters` is the refit's
    (within 2 % of the synth truth), the plain fit's E is in diagnosis.before and equals
    what --no-diagnose reports."""
    E_true = 1.0e6
    p = tmp_path / "sag.png"
    assert main(["synth", "sag", str(SAG), "--E", str(E_true), "--size", "640x360",
                 "--effect", effect, "--out", str(p)]) == 0
    assert main(["fit-modulus", str(p), "--specimen", str(SAG), "--out", str(tmp_path / "d")]) == 0
    assert main(["fit-modulus", str(p), "--specimen", str(SAG), "--no-diagnose",
                 "--out", str(tmp_path / "n")]) == 0
    rec, naive = _record(tmp_path / "d"), _record(tmp_path / "n")
    d = rec["diagnosis"]
    assert [e["name"] for e in d["effects"]] == [name], d["summary"]
    e = d["effects"][0]
    assert e["value"] == pytest.approx(truth, abs=tol)
    lo, hi = e["range"]
    assert lo <= e["value"] <= hi
    E = rec["parameters"]["E"]["value"]
    assert E == pytest.approx(d["after"]["parameters"]["E"], rel=1e-9)
    assert E == pytest.approx(E_true, rel=0.02)
    assert d["before"]["parameters"]["E"] == pytest.approx(naive["parameters"]["E"]["value"],
                                                           rel=1e-6)
    assert rec["model"]["effects"] == [name]
    assert d["before"]["residual_rms_mm"] > d["after"]["residual_rms_mm"]
    assert rec["fit"]["residual_rms_mm"] == pytest.approx(d["after"]["residual_rms_mm"], rel=0.05)


def test_low_confidence_does_not_keep_the_worse_fit():
    """An effect rated "low confidence" (structure left after it) still moves the record to
    the refit: confidence is reported, not used to keep the plain fit."""
    import dataclasses

    import numpy as np

    from matcal.diagnose import diagnose_decay
    from matcal.diagnose.best import decay_analysis
    from matcal.fit.trace import analyse_trace
    from test_diagnose_decay import decay_trace
    t, x = decay_trace(cd=0.004, seed=4)
    an = analyse_trace(t, x)
    diag = diagnose_decay(an.t_s, an.signal, f0_hz=an.frequency_hz, zeta0=an.damping_ratio)
    low = dataclasses.replace(diag, effects=tuple(
        dataclasses.replace(e, extra=dict(e.extra, confidence="low")) for e in diag.effects))
    for dg in (diag, low):
        best = decay_analysis(an, dg)
        assert best.damping_ratio == pytest.approx(dg.after.summary["damping_ratio"])
        assert best.period_s == pytest.approx(dg.after.summary["period_s"])
        assert abs(best.damping_ratio / 0.0138 - 1) < 0.03 < abs(an.damping_ratio / 0.0138 - 1)
        assert np.sqrt(np.mean((best.fitted - best.signal) ** 2)) < \
            np.sqrt(np.mean((an.fitted - an.signal) ** 2))
    # no effect: the analysis is unchanged
    t0, x0 = decay_trace(seed=9)
    an0 = analyse_trace(t0, x0)
    d0 = diagnose_decay(an0.t_s, an0.signal, f0_hz=an0.frequency_hz, zeta0=an0.damping_ratio)
    assert decay_analysis(an0, d0) is an0
