"""`matcal demo` — the README's main job — on the bundled data."""
import json

import pytest

from matcal.cli import main

from conftest import DATA


def test_demo_recovers_the_bundled_truth(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    truth = json.loads((DATA / "manifest.json").read_text())
    mod = json.loads((out / "moldstar30-modulus" / "calibration.json").read_text())
    dam = json.loads((out / "moldstar30-damping" / "calibration.json").read_text())
    E = mod["parameters"]["E"]
    assert E["value"] == pytest.approx(truth["moldstar30_sag.jpg"]["E_Pa"], rel=0.01)
    assert E["ci95"][0] < truth["moldstar30_sag.jpg"]["E_Pa"] < E["ci95"][1]
    t95 = truth["moldstar30_decay95.mp4"]
    assert dam["parameters"]["alpha"]["value"] == pytest.approx(t95["alpha_1_s"], rel=0.10)
    assert dam["parameters"]["beta"]["value"] == pytest.approx(t95["beta_s"], rel=0.10)
    assert (out / "moldstar30-modulus" / "report.html").stat().st_size > 10_000
    # the damping report shows both decays: title, summary and the decay figure
    html = (out / "moldstar30-damping" / "report.html").read_text()
    title = html.split("<h1>")[1].split("</h1>")[0]
    assert "moldstar30-decay-95" in title and "moldstar30-decay-85" in title
    assert "95 mm and 85 mm free of the clamp" in html
    assert "Each decay: 95 mm free: T = " in html and "; 85 mm free: T = " in html
    assert "<b>Free decays.</b>" in html
    labels = [d["label"] for d in dam["series"]["decays"]]
    assert labels == ["95 mm free (moldstar30_decay95.mp4)", "85 mm free (moldstar30_decay85.mp4)"]
    assert "demo finished" in capsys.readouterr().out
    # a second run refuses to overwrite without --force, and leaves the records intact
    before = (out / "moldstar30-modulus" / "calibration.json").read_bytes()
    assert main(["demo", "--out", str(out)]) != 0
    assert (out / "moldstar30-modulus" / "calibration.json").read_bytes() == before


def test_demo_missing_data_is_one_clear_error(tmp_path, capsys):
    assert main(["demo", "--data", str(tmp_path), "--out", str(tmp_path / "o")]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bundled data not found" in err[0]
