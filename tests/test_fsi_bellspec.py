"""The bell specimen file: loading, one-line errors, homogenised solids; the bell's static pull with both laws."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from matcal.errors import InputError
from matcal.fsi.bellspec import default_bell_specimen, effective_density, load_bell_specimen
from matcal.fsi.meshing import BellGeometry

REPO = Path(__file__).resolve().parents[1]
BELL = REPO / "data" / "specimens" / "bell.toml"
CENTRE = REPO / "calibrations" / "moldstar30" / "damping" / "calibration.json"


def _write(tmp_path, text):
    p = tmp_path / "bell.toml"
    body = BELL.read_text().replace('"../../calibrations/', f'"{REPO}/calibrations/')
    p.write_text(text(body))
    return p


def test_bundled_file_loads():
    spec = default_bell_specimen()
    assert spec.fins == 6 and spec.thickness_mm == 3.0 and spec.membrane_record.is_file()
    phi = spec.fill_fraction(np.array([0.0, 0.02, 0.0354, 0.105]))
    assert phi[0] == 1.0 and phi[1] == 1.0 and 0.5 < phi[2] < 1.0 and 0.2 < phi[3] < 0.5


@pytest.mark.parametrize("edit, match", [
    (lambda t: t.replace("count = 6", "count = 6\ncolour = 1"), "unknown key 'fins.colour'"),
    (lambda t: t.replace("count = 6", "count = 0"), "fins.count must be >= 1"),
    (lambda t: t.replace("count = 6", "count = 6.5"), "fins.count must be an integer"),
    (lambda t: t.replace("thickness_mm = 0.5", "thickness_mm = 5.0"), "must not exceed fins.thickness_mm"),
    (lambda t: t.replace("width_mm = [25.0, 40.0]", "width_mm = [25.0]"), "same length"),
    (lambda t: t.replace("width_r_mm = [15.0, 105.0]", "width_r_mm = [105.0, 15.0]"), "increasing"),
    (lambda t: t.replace("width_mm = [25.0, 40.0]", "width_mm = [25.0, -1.0]"), "width_mm must be > 0"),
    (lambda t: t.replace("matrix_poisson = 0.0", "matrix_poisson = 0.5"), "model.matrix_poisson must be < 0.5"),
    (lambda t: t.replace("wrinkled_fraction = 0.001", "wrinkled_fraction = 0"), "wrinkled_fraction must be > 0"),
    (lambda t: t.replace("ecoflex30/damping/calibration.json", "nope.json"), "membrane.record: file not found"),
    (lambda t: t.replace("[membrane]", "[membran]"), "unknown key 'membran'"),
    (lambda t: t.replace("count = 6", "count = "), "not valid TOML"),
])
def test_bad_files_are_one_line_errors(tmp_path, edit, match):
    with pytest.raises(InputError, match=match) as exc:
        load_bell_specimen(_write(tmp_path, edit))
    assert "\n" not in str(exc.value) and str(tmp_path) in str(exc.value)


def test_missing_file_is_an_error(tmp_path):
    with pytest.raises(InputError, match="bell file not found"):
        load_bell_specimen(tmp_path / "none.toml")


def test_effective_density_keeps_the_net_weight():
    """rho_eff - rho_w = phi (rho_f - rho_w) + (1 - phi) t_m/h (rho_m - rho_w), pointwise and in the mean."""
    spec, geo = default_bell_specimen(), BellGeometry(height=0.0)
    r = 0.09
    rho = effective_density(spec, 1120.0, 1070.0, 1000.0, r, r + 1e-9, geo)
    phi, f = float(spec.fill_fraction(r)), spec.membrane_thickness_mm / spec.thickness_mm
    assert np.isclose(rho - 1000.0, phi * 120.0 + (1 - phi) * f * 70.0, rtol=1e-6)


def test_thickness_mismatch_is_refused():
    from matcal.fsi.cases.bell import BellSetup, solids_from_records

    setup = BellSetup(geometry=replace(BellGeometry(), thickness=0.004))
    with pytest.raises(InputError, match="fins.thickness_mm"):
        solids_from_records(CENTRE, None, setup)
    with pytest.raises(InputError, match="solid law"):
        solids_from_records(CENTRE, None, BellSetup(solid_law="orthotropic"))


def _pull(setup):
    from matcal.fsi.cases.bell import build, solids_from_records, static_pull
    from matcal.fsi.gait import string_motion

    fsi, tm = build(solids_from_records(CENTRE, None, setup), "coarse", setup)
    d, _ = string_motion(setup.gait, setup.gait.contraction_s)
    return static_pull(fsi, tm.points, d)["A"]


@pytest.mark.slow
def test_static_pull_isotropic_limit_and_homogenised_bell(monkeypatch):
    """Coarse bell, solid only, string at its end-of-contraction position.

    A FibreShell with zero fin/hoop terms over the records' own neo-Hookean
    matrix gives the isotropic shell's margin displacement to round-off; the
    homogenised six-fin law moves the margin inwards (the shell outwards) and
    several times further; with the string at one vertex (rotation free)
    instead of a rigidly moved 4 mm line it closes more than three times further.
    """
    from matcal.fsi.cases import bell
    from matcal.solid.bellmaterial import FibreShell, ShellFibres
    from matcal.solid.materials import NeoHookean, make_law

    iso = bell.BellSetup(solid_law="isotropic", attachment="line")
    a_iso = _pull(iso)
    original = bell.solids_from_records

    def limit(centre, margin=None, setup=iso):
        out = original(centre, margin, iso)
        zero = (0.0, 0.0)
        fib = ShellFibres(0.105, 0.04, (0.0, 0.2), zero, zero, zero)
        return {k: replace(s, law=FibreShell(NeoHookean(*(lambda m: (m.mu, m.lam))(
            make_law(s.material, s.nu, "axisymmetric"))), fib, s.nu)) for k, s in out.items()}

    monkeypatch.setattr(bell, "solids_from_records", limit)
    a_lim = _pull(iso)
    monkeypatch.undo()
    np.testing.assert_allclose(a_lim, a_iso, rtol=1e-9, atol=1e-9)
    assert np.isclose(a_iso[0], 0.46, atol=0.01)          # today's continuous shell (docs/bell.md)
    a_hom = _pull(bell.BellSetup(attachment="line"))
    assert np.hypot(*a_hom) > 3 * np.hypot(*a_iso) and a_hom[0] < 0 < a_iso[0]
    a_point = _pull(bell.BellSetup(attachment="point"))
    assert a_point[0] < 3 * a_hom[0]
    with pytest.raises(InputError, match="attachment"):
        bell.build(bell.solids_from_records(CENTRE), "coarse", bell.BellSetup(attachment="knot"))

