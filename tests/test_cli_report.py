"""`matcal report CAL.json [--out DIR] [--force]`."""
from __future__ import annotations

import json

import pytest

from _records import decay_record, diagnosed_sag_record, sag_record, synthetic_frame
from matcal.cli import main
from matcal.record import record_to_json, write_record


@pytest.fixture
def sag_cal(tmp_path):
    import cv2
    d = tmp_path / "cal"
    d.mkdir()
    cv2.imwrite(str(d / "frame.png"), synthetic_frame())
    rec = diagnosed_sag_record()
    rec["frame_image"] = "frame.png"
    return write_record(rec, d / "calibration.json")


def test_report_default_dir(sag_cal, capsys):
    assert main(["report", str(sag_cal)]) == 0
    out = sag_cal.parent / "report"
    names = {p.name for p in out.iterdir()}
    assert {"report.html", "overlay.png", "diagnosis.png", "residual.png"} <= names
    assert not any(n.startswith(".") for n in names)  # no staging left over
    html = (out / "report.html").read_text()
    assert "1.000 ± 0.012 MPa" in html and "Found parallax" in html
    assert str(out / "report.html") in capsys.readouterr().out


def test_report_out_and_force(tmp_path, capsys):
    cal = write_record(decay_record(), tmp_path / "calibration.json")
    out = tmp_path / "r"
    assert main(["report", str(cal), "--out", str(out)]) == 0
    first = (out / "report.html").read_bytes()
    assert main(["report", str(cal), "--out", str(out)]) != 0
    err = capsys.readouterr().err
    assert "already exists" in err and err.count("\n") == 1
    assert (out / "report.html").read_bytes() == first
    assert main(["report", str(cal), "--out", str(out), "--force"]) == 0


def _bad(tmp_path, kind):
    p = tmp_path / "cal.json"
    if kind == "missing":
        return tmp_path / "nope.json", "calibration record not found"
    if kind == "not-json":
        p.write_text("{oops")
        return p, "not valid JSON"
    rec = json.loads(record_to_json(sag_record()))
    if kind == "schema":
        rec["schema"] = "something/9"
        msg = "schema must be 'matcal.calibration/1'"
    elif kind == "missing-key":
        del rec["parameters"]["E"]["stderr"]
        msg = "parameters.E.stderr is missing"
    else:
        rec["model"]["effects"] = ["gremlins"]
        msg = "model.effects[0] must be one of"
    p.write_text(json.dumps(rec))
    return p, msg


@pytest.mark.parametrize("kind", ["missing", "not-json", "schema", "missing-key", "bad-effect"])
def test_report_bad_record(tmp_path, capsys, kind):
    path, msg = _bad(tmp_path, kind)
    out = tmp_path / "out"
    assert main(["report", str(path), "--out", str(out)]) != 0
    err = capsys.readouterr().err
    assert err.startswith("matcal: error:") and msg in err and err.count("\n") == 1
    assert "Traceback" not in err
    assert not out.exists()


def test_report_out_is_a_file(tmp_path, capsys):
    cal = write_record(decay_record(), tmp_path / "calibration.json")
    (tmp_path / "file").write_text("x")
    assert main(["report", str(cal), "--out", str(tmp_path / "file")]) != 0
    assert "is not a directory" in capsys.readouterr().err
