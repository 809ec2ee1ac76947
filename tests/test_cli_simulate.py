"""``matcal simulate static|modal|decay``: contract keys, CSV, one-line errors, no partial output."""
from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import SPECIMENS
from matcal.cli import main

DECAY = str(SPECIMENS / "moldstar30_decay95.toml")
SAG = str(SPECIMENS / "moldstar30_sag.toml")


def test_static_json_contract(tmp_path, capsys):
    out = tmp_path / "static.json"
    assert main(["simulate", "static", SAG, "--E", "1e6", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert {"tip_mm", "centerline_mm"} <= set(d)
    cl = np.array(d["centerline_mm"])
    assert cl.shape[1] == 2 and np.allclose(cl[0], 0.0)
    assert np.allclose(cl[-1], d["tip_mm"])
    assert d["tip_mm"][0] > 0 and d["tip_mm"][1] < 0       # x from the clamp, y up
    assert out.stat().st_size > 0 and "wrote" in capsys.readouterr().out


def test_modal_json_contract_and_text(tmp_path, capsys):
    out = tmp_path / "modal.json"
    assert main(["simulate", "modal", DECAY, "--E", "1e6", "--modes", "2",
                 "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert len(d["frequencies_hz"]) == len(d["material_share"]) == 2
    assert all(0 < s < 1 for s in d["material_share"])
    assert d["frequencies_hz"][0] > d["bending_only_frequencies_hz"][0]
    capsys.readouterr()
    assert main(["simulate", "modal", DECAY, "--E", "1e6", "--modes", "1"]) == 0
    text = capsys.readouterr().out
    assert f"{d['frequencies_hz'][0]:.4f}" in text


def test_decay_csv(tmp_path):
    out = tmp_path / "tip.csv"
    assert main(["simulate", "decay", DECAY, "--E", "1e6", "--damping", "rayleigh",
                 "--alpha", "0.2", "--beta", "0.001", "--release-mm", "5", "--duration", "0.05",
                 "--csv", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert lines[0] == "t_s,x_mm,y_mm"
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    assert rows[0, 0] == 0.0 and rows[0, 1] == pytest.approx(5.0, abs=1e-3)
    assert np.all(np.diff(rows[:, 0]) > 0) and rows[-1, 0] >= 0.05 - 1e-9
    assert rows[-1, 1] < rows[0, 1]                       # swinging back after release


def _bad_toml(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(open(DECAY).read().replace("poisson = 0.49", "poisson = 0.6"))
    return str(p)


BAD = [
    (["simulate", "static", "{DECAY}", "--E", "0"], "--E must be > 0"),
    (["simulate", "modal", "{DECAY}", "--E", "-5"], "--E must be > 0"),
    (["simulate", "static", "{BAD}", "--E", "1e6"], "poisson"),
    (["simulate", "modal", "{tmp}/missing.toml", "--E", "1e6"], "not found"),
    (["simulate", "static", "{DECAY}", "--E", "abc"], "invalid float"),
    (["simulate", "decay", "{DECAY}", "--E", "1e6", "--tau", "-1"], "tau"),
    (["simulate", "decay", "{DECAY}", "--E", "1e6", "--damping", "maxwell"], "--maxwell"),
    (["simulate", "decay", "{DECAY}", "--E", "1e6", "--maxwell", "0.5"], "G:TAU"),
    (["simulate", "decay", "{DECAY}", "--E", "1e6", "--tau", "0.01", "--beta", "0.1"],
     "several models"),
    (["simulate", "decay", "{DECAY}", "--E", "1e6", "--duration", "0"], "--duration"),
]


@pytest.mark.parametrize("argv, needle", BAD, ids=[b[1] for b in BAD])
def test_bad_input_one_line_nonzero_no_file(tmp_path, capsys, argv, needle):
    argv = [a.format(DECAY=DECAY, BAD=_bad_toml(tmp_path), tmp=tmp_path) for a in argv]
    out = tmp_path / "out.file"
    argv += ["--csv", str(out)] if argv[1] == "decay" else ["--json", str(out)]
    try:
        rc = main(argv)
    except SystemExit as exc:          # argparse errors exit directly
        rc = exc.code
    err = capsys.readouterr().err
    assert rc != 0
    assert len(err.strip().splitlines()) == 1 and needle in err
    assert "Traceback" not in err
    assert not out.exists()


def test_never_overwrites_without_force(tmp_path, capsys):
    out = tmp_path / "modal.json"
    out.write_text("keep")
    assert main(["simulate", "modal", DECAY, "--E", "1e6", "--json", str(out)]) != 0
    assert out.read_text() == "keep"
    assert "already exists" in capsys.readouterr().err
    assert main(["simulate", "modal", DECAY, "--E", "1e6", "--modes", "1", "--json", str(out),
                 "--force"]) == 0
    assert "frequencies_hz" in json.loads(out.read_text())


def test_nonconvergence_is_one_line(tmp_path, capsys):
    """A strip too soft to hold itself up straight (standing) -> ConvergenceError line."""
    out = tmp_path / "s.json"
    rc = main(["simulate", "static", SAG, "--E", "1e6", "--gravity", "1e7", "--json", str(out)])
    err = capsys.readouterr().err
    assert rc != 0 and len(err.strip().splitlines()) == 1 and "converge" in err
    assert not out.exists()


@pytest.mark.parametrize("extra", [["--damping", "none"], ["--tau", "0.0064"],
                                   ["--maxwell", "0.5:0.01", "0.2:0.1"],
                                   ["--damping", "rayleigh", "--beta", "0.001", "--rho-inf", "1"]],
                         ids=["none", "kelvin-voigt", "maxwell", "rayleigh-rho1"])
def test_decay_damping_models(tmp_path, extra):
    out = tmp_path / "tip.csv"
    assert main(["simulate", "decay", DECAY, "--E", "1e6", "--duration", "0.03", "--dt", "0.01",
                 "--material", "svk", *extra, "--csv", str(out)]) == 0
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    assert rows.shape == (4, 3) and rows[0, 1] == pytest.approx(10.0, abs=1e-3)
