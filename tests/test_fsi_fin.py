"""Fin case: record -> material, outputs written while running, clean stops, CLI errors."""
import csv
import json

import meshio
import numpy as np
import pytest

from matcal.cli import main
from matcal.errors import ConvergenceError, InputError
from matcal.fsi.cases import fin
from matcal.fsi.meshing import FinGeometry
from matcal.record import build_record
from matcal.specimen import load_specimen

from pathlib import Path

SPECIMENS = Path(__file__).resolve().parents[1] / "data" / "specimens"

SMALL = fin.FinSetup(geometry=FinGeometry(free_length=0.04, tank=(-0.04, 0.08, -0.04, 0.04)),
                     period_s=1.0, frames_per_cycle=20)
TINY = dict(h_fin=0.002, h_far=0.012, steps_per_cycle=40)


def _record(damping="rayleigh", E=1.0e6, **params):
    spec = load_specimen(SPECIMENS / "moldstar30_sag.toml")
    p = {"E": {"value": E, "unit": "Pa", "stderr": 1e4}}
    p.update(params or {"alpha": 0.2, "beta": 0.001})
    return build_record(spec, "sag", {"kinematics": "large-deformation", "material": "neo-hookean",
                                      "damping": damping}, p,
                        {"residual_rms_mm": 0.05, "n_points": 100}, {"scale_mm_per_px": 0.1})


def test_solid_from_record_reads_material_and_damping():
    s = fin.solid_from_record(_record())
    assert (s.E, s.nu, s.rho, s.material, s.plane) == (1.0e6, 0.49, 1120.0, "neo-hookean", "strain")
    assert (s.damping.alpha, s.damping.beta) == (0.2, 0.001)
    kv = fin.solid_from_record(_record("kelvin-voigt", tau=0.0064))
    assert kv.damping.tau == 0.0064


def test_servo_angle_smooth_start_and_amplitude():
    st = fin.FinSetup()
    t = np.linspace(0, 2.5, 2001)
    a = np.array([st.angle(x)[0] for x in t])
    w = np.array([st.angle(x)[1] for x in t])
    assert st.angle(0.0) == (0.0, 0.0)
    assert np.degrees(np.abs(a).max()) == pytest.approx(10.0, rel=1e-4)
    np.testing.assert_allclose(np.gradient(a, t)[5:-5], w[5:-5], atol=2e-3)  # omega is d(angle)/dt


def test_run_writes_outputs(tmp_path):
    res = fin.run(_record(E=5e6), cycles=0.1, resolution=TINY, out_dir=tmp_path, setup=SMALL)
    rows = list(csv.reader(open(tmp_path / "tip.csv")))
    assert rows[0] == ["t_s", "x_mm", "y_mm"] and len(rows) == 1 + res.n_steps == 5
    t, x, y = np.array(rows[1:], float).T
    np.testing.assert_allclose(t, np.arange(1, 5) * 0.025)
    assert np.all(np.abs(x - 40.0) < 5) and np.abs(y).max() > 1e-4  # the tip moved
    assert len(list(csv.reader(open(tmp_path / "forces.csv")))) == 5
    assert (tmp_path / "tip.png").stat().st_size > 0
    pvd = (tmp_path / "fin.pvd").read_text()
    for name in ("vtk/fin_0000.vtu", "vtk/fin_0001.vtu"):
        assert name in pvd
        m = meshio.read(tmp_path / name)
        assert {"velocity", "pressure", "displacement"} <= set(m.point_data)
    with pytest.raises(InputError, match="already exists"):
        fin.run(_record(), cycles=0.1, resolution=TINY, out_dir=tmp_path, setup=SMALL)


def test_stop_part_way_keeps_valid_outputs(tmp_path):
    strict = fin.FinSetup(**{**SMALL.__dict__, "guard": 0.99999})
    with pytest.raises(ConvergenceError, match=r"t = 0\.\d{4} s.*kept in"):
        fin.run(_record(), cycles=0.1, resolution=TINY, out_dir=tmp_path, setup=strict)
    rows = list(csv.reader(open(tmp_path / "tip.csv")))
    assert all(len(r) == 3 for r in rows)
    assert meshio.read(tmp_path / "vtk/fin_0000.vtu").points.shape[1] == 3


def test_cli_bad_record_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    rec = _record()
    del rec["parameters"]["E"]
    bad.write_text(json.dumps(rec))
    code = main(["fsi", "fin", "--calibration", str(bad), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and len(err) == 1 and "parameters.E" in err[0]
    assert not (tmp_path / "o" / "tip.csv").exists()


def test_cli_missing_record(tmp_path, capsys):
    code = main(["fsi", "fin", "--calibration", str(tmp_path / "none.json"), "--out", str(tmp_path)])
    assert code != 0 and "not found" in capsys.readouterr().err


def test_stopped_pipeline_run_keeps_partial_and_reruns(tmp_path):
    """Through matcal.pipeline (what the CLI runs): the outputs of a run that stops stay in
    DIR/.matcal-partial (valid CSV up to the stop), DIR gets none, and the same command runs
    again (it is not refused as 'already exists')."""
    from matcal.pipeline import run_fin
    strict = fin.FinSetup(**{**SMALL.__dict__, "guard": 0.99999})
    out = tmp_path / "fin"
    for _ in range(2):
        with pytest.raises(ConvergenceError, match=r"kept in .*\.matcal-partial"):
            run_fin(_record(), cycles=0.1, resolution=TINY, out_dir=out, setup=strict)
        rows = list(csv.reader(open(out / ".matcal-partial" / "tip.csv")))
        assert rows[0] == ["t_s", "x_mm", "y_mm"] and all(len(r) == 3 for r in rows)
        assert sorted(p.name for p in out.iterdir()) == [".matcal-partial"]
