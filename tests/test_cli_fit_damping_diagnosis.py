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
    return truth["motion"]["zeta"][0]


def _fit(media, out, *extra):
    assert main(["fit-damping", str(media), "--specimen", str(SPEC), "--E", "1e6",
                 "--verify-cycles", "0", "--out", str(out), *extra]) == 0
    return json.loads((out / "calibration.json").read_text())


@pytest.fixture(scope="module")
def drag_video(tmp_path_factory):
    p = tmp_path_factory.mktemp("drag") / "drag.mp4"
    return p, _synth(p, "air_drag=0.02")


def test_undeclared_air_drag_is_named_and_removed(drag_video, tmp_path):
    media, zeta_true = drag_video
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
    # the record carries the modulus it used, marked as an input
    assert rec["parameters"]["E"]["fixed"] is True
    assert rec["parameters"]["E"]["value"] == pytest.approx(1e6)


def test_clean_decay_claims_nothing(tmp_path):
    media = tmp_path / "clean.mp4"
    zeta_true = _synth(media)
    rec = _fit(media, tmp_path / "out")
    assert rec["diagnosis"]["effects"] == []
    assert rec["diagnosis"]["unexplained_structure"] is False
    assert rec["measurement"]["damping_ratio"] == pytest.approx(zeta_true, rel=0.03)
