"""Full strokes of the bell: the stretched gait, and what closes the bell (solid only, no water)."""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from matcal.errors import InputError
from matcal.fsi.cases import bell
from matcal.fsi.gait import Gait, string_motion

ROOT = Path(__file__).resolve().parents[1]
CENTRE = ROOT / "calibrations" / "moldstar30" / "damping" / "calibration.json"
BELL = ROOT / "data" / "specimens" / "bell.toml"
R_MM = 105.0


@pytest.mark.parametrize("T", [2.0, 8.0, 12.5])
def test_gait_with_period_keeps_the_proportions_and_the_stroke(T):
    g, g0 = Gait.with_period(T), Gait()
    assert g.cycle_s == pytest.approx(g0.cycle_s * T / 2.0)
    np.testing.assert_allclose(g.boundaries_s, g0.boundaries_s * T / 2.0)
    # the same string positions at the same phase of the cycle (velocities scale with 1/T)
    s = np.linspace(0.0, 1.0, 37)
    np.testing.assert_allclose(string_motion(g, s * g.cycle_s)[0], string_motion(g0, s * g0.cycle_s)[0], atol=1e-12)
    np.testing.assert_allclose(string_motion(g, s * g.cycle_s)[1] * T / 2.0, string_motion(g0, s * g0.cycle_s)[1],
                               atol=1e-9)


@pytest.mark.parametrize("T", [0.0, -1.0, float("nan")])
def test_gait_with_bad_period_is_an_error(T):
    with pytest.raises(InputError, match="period_s"):
        Gait.with_period(T)


def _bell_file(tmp_path, fw):
    text = BELL.read_text().replace('"../../calibrations/', f'"{ROOT}/calibrations/')
    text = text.replace("wrinkled_fraction = 0.001", f"wrinkled_fraction = {fw}")
    p = tmp_path / f"bell_{fw}.toml"
    p.write_text(text)
    return p


def _pull(setup):
    fsi, tm = bell.build(bell.solids_from_records(CENTRE, None, setup), "coarse", setup)
    d, _ = string_motion(setup.gait, setup.gait.contraction_s)
    return bell.static_pull(fsi, tm.points, d)["A"]


def test_point_string_closes_the_bundled_bell():
    """Bundled bell file, string at one vertex (default): the margin moves in by more than 20 % of R
    and down; the rigidly moved 4 mm line, which holds the underside's rotation, closes it under a third of that."""
    a = _pull(bell.BellSetup())
    assert a[0] < -0.2 * R_MM and a[1] < 0
    b = _pull(bell.BellSetup(attachment="line"))
    assert a[0] < 3 * b[0] < 0


@pytest.mark.slow
def test_closing_converges_as_the_wrinkled_stiffness_vanishes(tmp_path):
    """f_w is a regularisation: the closing changes by under 10 % from f_w = 1e-3 to 3e-4, and by more
    than 50 % from 1e-2 to 1e-3 (the hoop compression is what resists the closing)."""
    a = {fw: _pull(bell.BellSetup(bell_file=_bell_file(tmp_path, fw)))[0] for fw in (0.01, 0.001, 0.0003)}
    assert abs(a[0.0003] - a[0.001]) < 0.1 * abs(a[0.0003])
    assert a[0.001] < 1.5 * a[0.01] < 0


@pytest.mark.slow
def test_stretched_gait_cycle_closes_and_reopens_with_remeshing(tmp_path):
    """One cycle of the gait stretched to T = 8 s on the rough preset (docs/bell.md, Full strokes):
    no step below the mesh guard (remeshing instead), the margin inside its rest radius at the end of
    the contraction, closing by more than 10 % of R in the cycle and reopening by 80 % of that."""
    import csv

    setup = bell.BellSetup(gait=Gait.with_period(8.0))
    res = bell.run(CENTRE, cycles=1, resolution="rough", out_dir=tmp_path, setup=setup)
    g = setup.gait
    assert res.t_s[-1] == pytest.approx(g.cycle_s)
    jmin = np.array([float(r["mesh_jmin"]) for r in csv.DictReader(open(tmp_path / "forces.csv"))])
    assert jmin.min() > setup.guard
    r0 = res.rest_margin_mm[0]
    r = res.margin_mm[:, 0]
    end_contraction = int(np.argmin(np.abs(res.t_s - g.contraction_s)))
    assert r[end_contraction] < r0
    assert r.min() < r0 - 0.1 * R_MM
    assert r[-1] - r.min() > 0.8 * (r0 - r.min())
    for row in csv.DictReader(open(tmp_path / "remesh.csv")):
        assert float(row["mass_error"]) <= 1e-3
        assert row["force_jump"] == "" or float(row["force_jump"]) <= 0.02
