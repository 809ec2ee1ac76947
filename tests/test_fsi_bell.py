"""Bell case: mesh tags and areas, rest-shape equilibrium, outputs while running, clean stops, CLI."""
import csv
import json
from dataclasses import replace
from pathlib import Path

import meshio
import numpy as np
import pytest

from matcal.cli import main
from matcal.errors import ConvergenceError, InputError
from matcal.fsi.cases import bell
from matcal.fsi.gait import Gait, string_motion
from matcal.fsi.meshing import BellGeometry, bell_tank
from matcal.fsi.output import read_pvd, vorticity_panel_png
from matcal.record import build_record
from matcal.specimen import load_specimen

ROOT = Path(__file__).resolve().parents[1]
SPECIMENS = ROOT / "data" / "specimens"

SMALL = bell.BellSetup(geometry=BellGeometry(tank=(0.15, -0.13, 0.05)), frames_per_cycle=30)
TINY = dict(h_bell=0.003, h_far=0.03, steps_per_cycle=60)


def _record(name="moldstar30_sag.toml", damping="rayleigh", E=1.0e6, **params):
    spec = load_specimen(SPECIMENS / name)
    p = {"E": {"value": E, "unit": "Pa", "stderr": 1e4}}
    p.update(params or ({"alpha": 0.2, "beta": 0.001} if damping == "rayleigh" else {}))
    return build_record(spec, "sag", {"kinematics": "large-deformation", "material": "neo-hookean",
                                      "damping": damping}, p,
                        {"residual_rms_mm": 0.05, "n_points": 100}, {"scale_mm_per_px": 0.1})


def _margin():
    return _record("ecoflex30_sag.toml", damping=None, E=72e3)


def _areas(m):
    p, t = m.p, m.t  # signed (gmsh orients each surface on its own)
    return 0.5 * ((p[0, t[1]] - p[0, t[0]]) * (p[1, t[2]] - p[1, t[0]])
                  - (p[0, t[2]] - p[0, t[0]]) * (p[1, t[1]] - p[1, t[0]]))


def _arc(g, r1, n=20001):
    x, _ = g.mid(np.linspace(0.0, r1, n))
    return float(np.hypot(*np.diff(x, axis=1)).sum())


@pytest.mark.parametrize("g, h", [(BellGeometry(), 0.003), (BellGeometry(height=0.02, thickness=0.004), 0.002)])
def test_bell_mesh_tags_and_areas(g, h):
    tm = bell_tank(g, h_bell=h, h_far=0.04)
    m = tm.mesh
    a = np.abs(_areas(m))
    assert a.min() > 0
    rt, z0, z1 = g.tank
    assert a.sum() == pytest.approx(rt * (z1 - z0), rel=1e-9)
    # the shell between offset curves: area = thickness x mid-surface arc length (flat end faces)
    assert a[m.subdomains["solid"]].sum() == pytest.approx(g.thickness * _arc(g, g.radius), rel=2e-3)
    assert a[m.subdomains["centre"]].sum() == pytest.approx(g.thickness * _arc(g, g.centre_radius), rel=2e-3)
    assert len(m.subdomains["solid"]) == len(m.subdomains["centre"]) + len(m.subdomains["margin"])
    for name in ("axis", "apex", "walls", "open", "bell", "string"):
        assert len(m.boundaries[name]) > 0, name
    mid = lambda name: m.p[:, m.facets[:, m.boundaries[name]]].mean(axis=1)  # noqa: E731  (facet midpoints)
    assert np.abs(mid("axis")[0]).max() < 1e-12 and np.abs(mid("apex")[0]).max() < 1e-12
    assert np.abs(mid("apex")[1]).max() <= 0.5 * g.thickness
    s = mid("string")
    assert np.abs(s[0] - g.string_r).max() <= g.string_half + 1e-9
    lower = g.surface(np.array([g.lower_param(g.string_r)]), -1)[:, 0]
    assert np.abs(s[1] - lower[1]).max() < 1e-3  # on the underside
    np.testing.assert_allclose(m.p[:, tm.points["A"]], g.mid(np.array([g.radius]))[0][:, 0], atol=1e-9)


def test_bad_geometry():
    with pytest.raises(InputError, match="bell geometry"):
        bell_tank(BellGeometry(centre_radius=0.03))


def test_solids_from_records_net_weight():
    s = bell.solids_from_records(_record(), _margin(), bell.BellSetup(solid_law="isotropic"))
    assert set(s) == {"centre", "margin"} and s["centre"].law is None
    assert s["centre"].E == 1.0e6 and s["margin"].E == 72e3 and s["margin"].damping is None
    assert s["centre"].gravity[1] == pytest.approx(-9.81 * (1 - 1000 / 1120))
    assert s["margin"].gravity[1] == pytest.approx(-9.81 * (1 - 1000 / 1070))
    light = _record(E=1e6)
    light["specimen"]["material"]["density_kg_m3"] = 950.0
    iso = bell.BellSetup(solid_law="isotropic")
    assert bell.solids_from_records(light, _margin(), iso)["centre"].gravity[1] == pytest.approx(9.81 * (1000 / 950 - 1))
    # the homogenised bell (default): the fin law, and a smeared density between water and the fin rubber
    h = bell.solids_from_records(_record(), _margin())
    assert type(h["centre"].law).__name__ == "FibreShell" and h["centre"].E == 1.0e6
    assert 1000.0 < h["margin"].rho < h["centre"].rho < 1120.0
    assert h["centre"].gravity[1] == pytest.approx(-9.81 * (1 - 1000 / h["centre"].rho))


def test_default_margin_record_is_bundled():
    p = bell.default_margin_calibration()
    assert p.is_file() and "ecoflex30" in str(p)


def test_rest_shape_is_an_equilibrium_of_the_fsi():
    """After the rest-shape solve, FSI steps with the string held leave everything at rest;
    from the CAD shape the same steps start the bell sinking under its net weight."""
    still = replace(SMALL, gait=Gait(stroke_mm=0.0, theta_f_deg=Gait().theta_i_deg))
    solids = bell.solids_from_records(_record(), _margin(), still)
    moved, info = [], None
    for pre in (True, False):
        fsi, tm = bell.build(solids, TINY, still)
        if pre:
            info = bell.preload(fsi, 2)
        for _ in range(2):
            fsi.step()
        moved.append(np.abs(fsi.v).max())
    assert info["max_displacement_mm"] > 0.05  # the net weight bends the bell
    assert moved[1] > 1e-4                     # not in equilibrium without it
    assert moved[0] < 1e-3 * moved[1], moved   # in equilibrium with it


def test_run_writes_outputs_and_thrust_sign(tmp_path):
    """Early in the contraction the string pulls the bell's underside down (-z) with growing speed;
    the water it pushes (pressure under the bell, added mass) pushes back: fz > 0, towards the apex."""
    res = bell.run(_record(), cycles=1, resolution=TINY, out_dir=tmp_path, margin_calibration=_margin(),
                   setup=SMALL, max_steps=4)
    rows = list(csv.reader(open(tmp_path / "forces.csv")))
    assert rows[0][:2] == ["t_s", "fz_N"] and len(rows) == 1 + res.n_steps == 5
    assert all(len(r) == len(rows[0]) for r in rows)
    t, fz = np.array([r[:2] for r in rows[1:]], float).T
    np.testing.assert_allclose(t, np.arange(1, 5) * SMALL.gait.cycle_s / 60, rtol=1e-9)
    assert np.all(np.isfinite(fz)) and np.all(fz > 0)
    assert {r[rows[0].index("phase")] for r in rows[1:]} == {"contraction"}
    assert all(1.0 >= float(r[-1]) > SMALL.guard for r in rows[1:])  # mesh_jmin: the mesh stays valid
    m = np.array(list(csv.reader(open(tmp_path / "margin.csv")))[1:], float)
    assert m.shape == (4, 5) and np.all(np.abs(m[:, 1] - 105.0) < 15)  # rest sag of the hoop-soft bell ~ 10 mm
    # the string point follows the gait (rest position + prescribed displacement)
    assert np.all(np.diff(m[:, 4]) < 0)
    assert (tmp_path / "margin.png").stat().st_size > 0
    pvd = (tmp_path / "bell.pvd").read_text()
    assert "vtk/bell_0000.vtu" in pvd and "vtk/bell_0002.vtu" in pvd
    mesh = meshio.read(tmp_path / "vtk/bell_0002.vtu")
    assert {"velocity", "pressure", "displacement"} <= set(mesh.point_data)
    assert np.isfinite(mesh.point_data["velocity"]).all()
    shape = np.array(list(csv.reader(open(tmp_path / "shape.csv")))[1:], float)
    assert shape.shape == (3 * 41, 4)
    series = read_pvd(tmp_path / "bell.pvd")
    assert [round(t, 6) for t, _ in series] == [0.0, 0.05, 0.1] and all(p.is_file() for _, p in series)
    png = vorticity_panel_png(tmp_path / "panel.png", tmp_path / "bell.pvd", [0, 2], (0, 150, -90, 10))
    assert png.stat().st_size > 0
    with pytest.raises(InputError, match="already exists"):
        bell.run(_record(), cycles=1, resolution=TINY, out_dir=tmp_path, margin_calibration=_margin(),
                 setup=SMALL, max_steps=1)


def test_stop_part_way_keeps_valid_outputs(tmp_path):
    # rest shape: smallest mesh Jacobian 0.989; it falls below 0.97 in the third step (0.963; sub-stepped)
    strict = replace(SMALL, guard=0.97, solid_law="isotropic", attachment="line", remesh_below=0.0)  # no remesh
    with pytest.raises(ConvergenceError, match=r"guard.*t = 0\.0\d{3} s.*kept in"):
        bell.run(_record(), cycles=1, resolution=TINY, out_dir=tmp_path, margin_calibration=_margin(),
                 setup=strict, max_steps=4)
    rows = list(csv.reader(open(tmp_path / "forces.csv")))
    assert rows[0][:2] == ["t_s", "fz_N"] and all(len(r) == len(rows[0]) for r in rows)
    assert len(rows) == 1 + 2  # two complete steps before the stop
    assert meshio.read(tmp_path / "vtk/bell_0000.vtu").points.shape[1] == 3


def _no_E():
    rec = _record()
    del rec["parameters"]["E"]
    return rec


def _no_material():
    return build_record(None, "decay", {"kinematics": "large-deformation", "material": "neo-hookean",
                                        "damping": None}, {}, {"residual_rms_mm": 0.05, "n_points": 10},
                        {"period_s": 0.4, "damping_ratio": 0.01})


def _maxwell():
    return _record(damping="maxwell", G_1=1e5, tau_1=0.01)


@pytest.mark.parametrize("make, which, word", [
    (_no_E, "--calibration", "parameters.E"), (_no_material, "--calibration", "no specimen"),
    (_no_material, "--margin-calibration", "no specimen"), (_maxwell, "--margin-calibration", "maxwell"),
])
def test_cli_bad_record_one_line(tmp_path, capsys, make, which, word):
    bad, good = tmp_path / "bad.json", tmp_path / "good.json"
    bad.write_text(json.dumps(make()))
    good.write_text(json.dumps(_record()))
    args = {"--calibration": str(good), "--margin-calibration": str(good)}
    args[which] = str(bad)
    code = main(["fsi", "bell", *[x for kv in args.items() for x in kv], "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and len(err) == 1 and word in err[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("which", ["--calibration", "--margin-calibration"])
def test_cli_missing_record(tmp_path, capsys, which):
    good = tmp_path / "good.json"
    good.write_text(json.dumps(_record()))
    args = {"--calibration": str(good), "--margin-calibration": str(good)}
    args[which] = str(tmp_path / "none.json")
    code = main(["fsi", "bell", *[x for kv in args.items() for x in kv], "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and len(err) == 1 and "not found" in err[0]
    assert not (tmp_path / "o").exists()


def test_cli_bad_cycles(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["fsi", "bell", "--calibration", "x.json", "--cycles", "0", "--out", str(tmp_path)])
    assert e.value.code != 0


@pytest.mark.slow
def test_one_coarse_cycle(tmp_path):
    """One gait cycle at the coarse preset: completes, mean fz over the contraction > 0, string back home."""
    res = bell.run(ROOT / "calibrations/moldstar30/damping/calibration.json", cycles=1,
                   resolution="coarse", out_dir=tmp_path)
    g = bell.BellSetup().gait
    assert res.n_steps == 150 and res.t_s[-1] == pytest.approx(g.cycle_s)
    contraction = res.t_s <= g.contraction_s
    assert res.fz_N[contraction].mean() > 0
    np.testing.assert_allclose(res.string_mm[-1], 0.0, atol=1e-9)
    assert (tmp_path / "vorticity.mp4").exists()


def test_cli_bad_bell_file_one_line(tmp_path, capsys):
    good, bad = tmp_path / "good.json", tmp_path / "bell.toml"
    good.write_text(json.dumps(_record()))
    bad.write_text((SPECIMENS / "bell.toml").read_text().replace("count = 6", "count = 6\nshape = 2"))
    code = main(["fsi", "bell", "--calibration", str(good), "--bell-file", str(bad), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and len(err) == 1 and "unknown key 'fins.shape'" in err[0]
    assert not (tmp_path / "o").exists()


def test_point_attachment_moves_only_the_string_vertex(tmp_path):
    """attachment="point": the string's centre vertex follows the gait, the rest of the line is free."""
    setup = replace(SMALL, attachment="point")
    solids = bell.solids_from_records(_record(), _margin(), setup)
    fsi, tm = bell.build(solids, TINY, setup)
    bell.preload(fsi, 2)
    for _ in range(3):
        fsi.step()
    d, _ = string_motion(setup.gait, fsi.t)
    s = tm.points["string"]
    np.testing.assert_allclose(fsi.displacement_at(s), 1e-3 * np.asarray(d), atol=1e-12)
    line = np.unique(tm.mesh.facets[:, tm.mesh.boundaries["string"]])
    others = [v for v in line if v != s]
    assert others and all(np.abs(fsi.displacement_at(v) - 1e-3 * np.asarray(d)).max() > 1e-7 for v in others)
