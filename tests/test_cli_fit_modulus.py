"""matcal fit-modulus end to end on synthetic renders (solid model truth, known E)."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import SPECIMENS
from matcal.cli import main

SAG = SPECIMENS / "moldstar30_sag.toml"


def _render(path, E, *extra):
    assert main(["synth", "sag", str(SAG), "--E", str(E), "--size", "640x360",
                 "--out", str(path), *extra]) == 0
    return json.loads(path.with_name(path.name + ".truth.json").read_text())


@pytest.fixture(scope="module")
def clean_photo(tmp_path_factory):
    d = tmp_path_factory.mktemp("sag")
    p = d / "sag.png"
    _render(p, 0.8e6)
    return p


def test_clean_photo_within_1pct_and_record(clean_photo, tmp_path, capsys):
    out = tmp_path / "cal"
    assert main(["fit-modulus", str(clean_photo), "--specimen", str(SAG), "--out", str(out)]) == 0
    rec = json.loads((out / "calibration.json").read_text())
    E = rec["parameters"]["E"]
    assert E["value"] == pytest.approx(0.8e6, rel=0.01)
    assert E["ci95"][0] < 0.8e6 < E["ci95"][1]
    assert E["budget"]["thickness"]["share"] > 0.5          # thickness dominates
    assert rec["test"] == "sag" and rec["model"]["plane"] == "strain"
    assert rec["diagnosis"]["effects"] == []
    assert rec["diagnosis"]["unexplained_structure"] is False
    assert rec["fit"]["residual_rms_mm"] < 0.05
    assert rec["measurement"]["scale_mm_per_px"] > 0
    assert rec["provenance"]["inputs"][0]["sha256"]
    assert (out / "report.html").is_file() and (out / "overlay.png").is_file()
    # an existing record is not overwritten without --force
    assert main(["fit-modulus", str(clean_photo), "--specimen", str(SAG), "--out", str(out)]) != 0
    assert "already exists" in capsys.readouterr().err


def _one_line_failure(args):
    r = subprocess.run([sys.executable, "-m", "matcal", *args], capture_output=True, text=True)
    assert r.returncode != 0
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) >= 1
    return r.stderr.strip().splitlines()[-1]


def test_bad_inputs(tmp_path, clean_photo):
    out = tmp_path / "o"
    msg = _one_line_failure(["fit-modulus", str(tmp_path / "nope.png"), "--specimen", str(SAG),
                             "--out", str(out)])
    assert "not found" in msg
    msg = _one_line_failure(["fit-modulus", str(clean_photo), "--specimen",
                             str(SPECIMENS / "moldstar30_decay95.toml"), "--out", str(out)])
    assert "sag" in msg
    blank = tmp_path / "blank.png"
    import cv2
    cv2.imwrite(str(blank), np.full((360, 640, 3), 230, np.uint8))
    _one_line_failure(["fit-modulus", str(blank), "--specimen", str(SAG), "--out", str(out)])
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.slow
def test_parallax_render_is_diagnosed(tmp_path):
    p = tmp_path / "par.png"
    _render(p, 1.0e6, "--effect", "parallax=1.03")
    out = tmp_path / "cal"
    assert main(["fit-modulus", str(p), "--specimen", str(SAG), "--out", str(out)]) == 0
    rec = json.loads((out / "calibration.json").read_text())
    assert [e["name"] for e in rec["diagnosis"]["effects"]][:1] == ["parallax"]
    assert rec["diagnosis"]["effects"][0]["value"] == pytest.approx(1.03, abs=0.005)
    assert rec["parameters"]["E"]["value"] == pytest.approx(1.0e6, rel=0.02)


@pytest.mark.slow
@pytest.mark.parametrize("extra", [["--noise", "4"], ["--tilt-deg", "3"], ["--k1", "0.05"],
                                   ["--roll-deg", "1.5"]])
def test_nuisances_within_2pct(tmp_path, extra):
    p = tmp_path / "n.jpg"
    _render(p, 1.0e6, *extra)
    out = tmp_path / "cal"
    assert main(["fit-modulus", str(p), "--specimen", str(SAG), "--out", str(out)]) == 0
    rec = json.loads((out / "calibration.json").read_text())
    assert rec["parameters"]["E"]["value"] == pytest.approx(1.0e6, rel=0.02)


@pytest.mark.slow
def test_creep_video_frames_jointly(tmp_path):
    p = tmp_path / "creep.mp4"
    _render(p, 1.0e6, "--duration", "4", "--fps", "10", "--effect", "creep=0.01")
    out = tmp_path / "cal"
    assert main(["fit-modulus", str(p), "--specimen", str(SAG), "--out", str(out),
                 "--frames", "6"]) == 0
    rec = json.loads((out / "calibration.json").read_text())
    assert rec["fit"]["n_frames"] == 6
    assert [e["name"] for e in rec["diagnosis"]["effects"]][:1] == ["creep"]
    assert rec["parameters"]["E"]["value"] == pytest.approx(1.0e6, rel=0.02)
    # the naive joint fit averages the softening: E biased low, further off than the refit
    E_naive = rec["diagnosis"]["before"]["parameters"]["E"]
    assert E_naive < 0.99e6
    assert abs(rec["parameters"]["E"]["value"] / 1e6 - 1) < abs(E_naive / 1e6 - 1)


def test_no_diagnose(clean_photo, tmp_path):
    out = tmp_path / "nd"
    assert main(["fit-modulus", str(clean_photo), "--specimen", str(SAG), "--out", str(out),
                 "--no-diagnose"]) == 0
    rec = json.loads((out / "calibration.json").read_text())
    assert rec["diagnosis"] is None and rec["model"]["effects"] == []
    assert rec["parameters"]["E"]["value"] == pytest.approx(0.8e6, rel=0.01)
