"""fit-damping runs the decay diagnosis: an undeclared effect in a video is named,
and the record's damping ratio is the amplitude-independent part (contract)."""
import json

import pytest

from matcal.cli import main

from conftest import SPECIMENS

SPEC = SPECIMENS / "moldstar30_decay95.toml"


def _synth(path, *effect):
    argv = ["synth", "decay", str(SPEC), "--E", "1e6", "--rayleigh", "0.2", "0.001",
            "--release-mm", "11.5", "--duration", "4", "--size", "800x450", "--seed", "11",
            "--noise", "2", "--out", str(path)]
    for e in effect:
        argv += ["--effect", e]
    assert main(argv) == 0
    truth = json.loads(path.with_name(path.name + ".truth.json").read_text())
    return truth["motion"]["zeta"][0], 1.0 / truth["motion"]["frequencies_hz"][0]


def _fit(media, out, *extra):
    assert main(["fit-damping", str(media), "--specimen", str(SPEC), "--E", "1e6",
                 "--verify-cycles", "0", "--out", str(out), *extra]) == 0
    return json.loads((out / "calibration.json").read_text())


@pytest.fixture(scope="module")
def drag_video(tmp_path_factory):
    p = tmp_path_factory.mktemp("drag") / "drag.mp4"
    return (p, *_synth(p, "air_drag=0.02"))


def test_undeclared_air_drag_is_named_and_removed(drag_video, tmp_path):
    """The record carries the best estimate: measurement.damping_ratio / period_s are the
    refit with the drag (the amplitude-independent part; within 15 % / 0.5 % of the synth
    truth), the drag-inflated plain values are in diagnosis.before, and the material
    damping is mapped from the corrected ratio."""
    media, zeta_true, T_true = drag_video
    naive = _fit(media, tmp_path / "naive", "--no-diagnose")
    rec = _fit(media, tmp_path / "diag")
    names = [e["name"] for e in rec["diagnosis"]["effects"]]
    assert names == ["air_drag"]
    assert rec["model"]["effects"] == ["air_drag"]
    assert naive["diagnosis"] is None
    err_naive = abs(naive["measurement"]["damping_ratio"] / zeta_true - 1)
    err_diag = abs(rec["measurement"]["damping_ratio"] / zeta_true - 1)
    assert err_naive > 1.0            # drag more than doubles the apparent damping
    assert err_diag < 0.15            # the linear part is recovered (approximate: 4 s clip)
    before = rec["diagnosis"]["before"]["residual_rms_mm"]
    after = rec["diagnosis"]["after"]["residual_rms_mm"]
    assert after < 0.5 * before
    d, m = rec["diagnosis"], rec["measurement"]
    assert m["damping_ratio"] == pytest.approx(d["after"]["parameters"]["damping_ratio"], rel=1e-9)
    assert m["period_s"] == pytest.approx(d["after"]["parameters"]["period_s"], rel=1e-9)
    assert m["period_s"] == pytest.approx(T_true, rel=0.005)
    zb = d["before"]["parameters"]["damping_ratio"]
    assert zb / zeta_true - 1 > 1.0                  # the plain (drag-inflated) ratio is kept there
    assert zb == pytest.approx(naive["measurement"]["damping_ratio"], rel=0.05)
    e = d["effects"][0]
    assert e["range"][0] == 0.0 and e["passed"]["in_range"] is True
    # material damping from the corrected ratio: the modal point uses it, and the
    # Rayleigh parameters are smaller than the naive record's
    assert m["modal"][0]["damping_ratio"] == pytest.approx(m["damping_ratio"])
    assert naive["measurement"]["modal"][0]["damping_ratio"] > 1.8 * m["damping_ratio"]
    ps = {k: rec["parameters"][k]["value"] for k in ("alpha", "beta") if k in rec["parameters"]}
    assert ps and all(v < naive["parameters"][k]["value"] for k, v in ps.items()
                      if naive["parameters"][k]["value"] > 0)
    # the fitted curve in the series is the refit's, the plain one is kept beside it
    assert "before_trace_fit" in rec["series"]
    # the record carries the modulus it used, marked as an input
    assert rec["parameters"]["E"]["fixed"] is True
    assert rec["parameters"]["E"]["value"] == pytest.approx(1e6)


def test_clean_decay_claims_nothing(tmp_path):
    media = tmp_path / "clean.mp4"
    zeta_true, _ = _synth(media)
    rec = _fit(media, tmp_path / "out")
    assert rec["diagnosis"]["effects"] == []
    assert rec["diagnosis"]["unexplained_structure"] is False
    assert rec["measurement"]["damping_ratio"] == pytest.approx(zeta_true, rel=0.03)


@pytest.mark.parametrize("extra", ["harmonic", "mode2"])
def test_second_mode_is_the_strips_own_next_mode(tmp_path, extra):
    """With a specimen and E, the diagnosis tests the prestressed model's next mode: a 5th
    harmonic of the swing (what a large swing's kinematics add) is not called second_mode,
    a real mode 2 at the model's frequency is."""
    import math

    import numpy as np
    import pandas as pd

    from matcal.solid import StripModel, modal_analysis
    from matcal.specimen import load_specimen
    spec = SPECIMENS / "ecoflex30_decay63.toml"
    mr = modal_analysis(StripModel.from_specimen(load_specimen(spec)), 72e3, n_modes=2)
    w1, w2 = 2 * math.pi * mr.frequencies_hz
    t = np.arange(0.0, 5.0, 1 / 60)
    x = 8.0 * np.exp(-0.0015 * w1 * t) * np.cos(w1 * t)
    if extra == "harmonic":
        x += 0.12 * np.exp(-0.0045 * w1 * t) * np.cos(5 * w1 * t)
    else:
        x += 0.4 * np.exp(-0.017 * w2 * t) * np.cos(w2 * t + 0.3)
    x += 0.05 * np.random.default_rng(3).standard_normal(t.size)
    trace = tmp_path / "tip.csv"
    pd.DataFrame({"t_s": t, "x_mm": x}).to_csv(trace, index=False)
    assert main(["fit-damping", str(trace), "--specimen", str(spec), "--E", "72e3",
                 "--verify-cycles", "0", "--out", str(tmp_path / "out")]) == 0
    rec = json.loads((tmp_path / "out" / "calibration.json").read_text())
    found = {e["name"]: e for e in rec["diagnosis"]["effects"]}
    if extra == "harmonic":
        assert "second_mode" not in found
    else:
        assert found["second_mode"]["frequency_hz"] == pytest.approx(mr.frequencies_hz[1],
                                                                       rel=0.02)
