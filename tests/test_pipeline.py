"""matcal.pipeline: the calibrations as library calls (in-memory records, then one write)."""
import json

import numpy as np
import pytest

from matcal.errors import InputError
from matcal.pipeline import (calibrate_damping, calibrate_modulus, claim_calibration,
                             write_calibration)
from matcal.record import validate_record

from conftest import DATA, SPECIMENS


@pytest.fixture(scope="module")
def sag_result():
    return calibrate_modulus(DATA / "moldstar30_sag.jpg", SPECIMENS / "moldstar30_sag.toml",
                             diagnose=False)


def test_calibrate_modulus_returns_a_record_in_memory(sag_result, tmp_path):
    truth = json.loads((DATA / "manifest.json").read_text())["moldstar30_sag.jpg"]["E_Pa"]
    rec = sag_result.record
    validate_record(rec)
    E = rec["parameters"]["E"]
    assert E["value"] == pytest.approx(truth, rel=0.01)
    assert E["ci95"][0] < truth < E["ci95"][1]
    assert sag_result.frame_image.ndim == 3 and sag_result.frame_image.dtype == np.uint8
    assert rec["provenance"]["inputs"][0]["sha256"]
    assert not list(tmp_path.iterdir())           # nothing written by the pipeline itself


def test_write_calibration_all_or_nothing(sag_result, tmp_path):
    out = tmp_path / "cal"
    path = write_calibration(sag_result.record, out, frame_image=sag_result.frame_image)
    assert json.loads(path.read_text())["parameters"]["E"]["value"] == \
        sag_result.record["parameters"]["E"]["value"]
    assert (out / "report.html").is_file() and (out / "frame.png").is_file()
    with pytest.raises(InputError, match="already exists"):
        claim_calibration(out)
    bad = dict(sag_result.record, schema="nope")
    with pytest.raises(InputError):
        write_calibration(bad, tmp_path / "bad")
    assert not (tmp_path / "bad").exists()


@pytest.mark.parametrize("call, match", [
    (lambda: calibrate_modulus(DATA / "missing.jpg", SPECIMENS / "moldstar30_sag.toml"),
     "media not found"),
    (lambda: calibrate_modulus(DATA / "moldstar30_sag.jpg", SPECIMENS / "moldstar30_decay95.toml"),
     "sag specimen"),
    (lambda: calibrate_damping([]), "no decay media"),
    (lambda: calibrate_damping([DATA / "missing.mp4"], [SPECIMENS / "moldstar30_decay95.toml"]),
     "media not found"),
    (lambda: calibrate_damping([DATA / "moldstar30_decay95.mp4"],
                               [SPECIMENS / "moldstar30_decay95.toml"], E=-1.0), "must be > 0"),
])
def test_bad_input_is_one_input_error(call, match):
    with pytest.raises(InputError, match=match):
        call()


def test_calibrate_damping_on_a_trace(tmp_path):
    """A synthetic decay trace: measurement-only record with the period and damping ratio."""
    t = np.arange(0, 6.0, 1 / 500)
    f, zeta = 2.4, 0.012
    w = 2 * np.pi * f
    x = 10 * np.exp(-zeta * w * t) * np.cos(w * np.sqrt(1 - zeta ** 2) * t)
    x += np.random.default_rng(0).normal(0, 0.01, t.size)
    path = tmp_path / "decay.csv"
    path.write_text("t_s,x_mm\n" + "\n".join(f"{a:.6f},{b:.6f}" for a, b in zip(t, x)))
    res = calibrate_damping([path], diagnose=False)
    m = res.record["measurement"]
    assert m["period_s"] == pytest.approx(1 / (f * np.sqrt(1 - zeta ** 2)), rel=1e-3)
    assert m["damping_ratio"] == pytest.approx(zeta, rel=0.05)
    assert res.fit is None and res.record["parameters"] == {}
