"""Vortex measures on Hill's spherical vortex (exact circulation, centroid, impulse) and on a VTK series."""
import numpy as np
import pytest
from skfem import MeshTri

from matcal.fsi import vortex

A, U, RHO = 0.01, 0.02, 1000.0  # m, m/s (the vortex travels towards -z), kg/m^3


def hill_velocity(r, z):
    """Hill's spherical vortex of radius A moving at -U through fluid at rest at infinity (lab frame).

    Stokes stream function in the vortex frame: -(3/4) U r^2 (1 - R^2/A^2) inside, (1/2) U r^2
    (1 - A^3/R^3) outside (R^2 = r^2 + z^2); the lab frame subtracts the stream (1/2) U r^2.
    v_r = -(1/r) dpsi/dz, v_z = (1/r) dpsi/dr; omega_theta = -(15/2) U r / A^2 inside, 0 outside.
    """
    R2 = r ** 2 + z ** 2
    inside = R2 < A ** 2
    R = np.sqrt(R2)
    # inside: psi = -(3/4) U r^2 + (3/4) U r^2 R^2 / A^2
    vr_in = -(1.5 * U * r * z / A ** 2)
    vz_in = -1.5 * U + 0.75 * U * (4 * r ** 2 + 2 * z ** 2) / A ** 2
    # outside: psi = (1/2) U r^2 (1 - A^3 R^-3)
    Rs = np.maximum(R, 1e-30)
    vr_out = -(1.5 * U * A ** 3 * r * z / Rs ** 5)
    vz_out = U * (1 - A ** 3 / Rs ** 3) + 1.5 * U * A ** 3 * r ** 2 / Rs ** 5
    vr = np.where(inside, vr_in, vr_out)
    vz = np.where(inside, vz_in, vz_out) - U
    return np.vstack([vr, vz])


def _fields(n):
    m = MeshTri.init_tensor(np.linspace(0, 4 * A, 2 * n + 1), np.linspace(-4 * A, 4 * A, 4 * n + 1))
    return m.p, m.t, hill_velocity(*m.p)


def test_vorticity_of_hill_vortex_has_the_exact_profile():
    x, t, v = _fields(40)
    om = vortex.azimuthal_vorticity(x, t, v)
    c = x[:, t].mean(axis=1)
    deep = np.hypot(*c) < 0.8 * A
    np.testing.assert_allclose(om[deep], -7.5 * U * c[0, deep] / A ** 2, rtol=0, atol=0.02 * 7.5 * U / A)


@pytest.mark.parametrize("n", [20, 40])
def test_hill_vortex_circulation_centroid_impulse(n):
    x, t, v = _fields(n)
    om = vortex.azimuthal_vorticity(x, t, v)
    mo = vortex.cell_moments(x, t)
    every = np.ones(t.shape[1], bool)
    neg = vortex.lobe(om, mo, every, -1, floor=1e-3 * np.abs(om).max())
    tol = 0.05 if n == 20 else 0.02  # first-order in h at the sphere (the vorticity jumps there)
    assert neg.circulation == pytest.approx(-5 * U * A, rel=tol)
    assert neg.r == pytest.approx(3 * np.pi * A / 16, rel=tol)
    assert neg.z == pytest.approx(0.0, abs=tol * A)
    I = vortex.ring_impulse(om, mo, every, RHO)
    # inside the sphere only: -2 pi rho U A^3 (the outer potential flow has no vorticity)
    assert I == pytest.approx(-2 * np.pi * RHO * U * A ** 3, rel=2 * tol)


def test_cell_moments_are_exact_for_a_triangle():
    x = np.array([[0.0, 2.0, 0.0], [0.0, 0.0, 1.0]])
    t = np.array([[0], [1], [2]])
    mo = vortex.cell_moments(x, t)
    assert mo["area"][0] == pytest.approx(1.0)
    assert mo["r1"][0] == pytest.approx(2.0 / 3.0)  # int r dA = area * centroid r
    assert mo["r2"][0] == pytest.approx(2.0 / 3.0)  # int_0^2 r^2 (1 - r/2) dr = 8/3 - 2 = 2/3
    assert mo["z1"][0] == pytest.approx(1.0 / 3.0)


def test_series_from_pvd_and_csv(tmp_path):
    import meshio

    from matcal.fsi.output import read_pvd

    x, t, v = _fields(16)
    names = []
    for k, scale in enumerate((1.0, 2.0)):
        pts = np.vstack([x, np.zeros((1, x.shape[1]))]).T
        m = meshio.Mesh(pts, [("triangle", t.T)], point_data={"velocity": np.vstack([scale * v, 0 * v[:1]]).T},
                        cell_data={"solid": [np.zeros(t.shape[1], np.int32)]})
        meshio.write(tmp_path / f"f{k}.vtu", m)
        names.append(f'<DataSet timestep="{0.1 * k}" part="0" file="f{k}.vtu"/>')
    (tmp_path / "run.pvd").write_text("<VTKFile><Collection>" + "".join(names) + "</Collection></VTKFile>")
    assert len(read_pvd(tmp_path / "run.pvd")) == 2
    rows = vortex.series_from_pvd(tmp_path / "run.pvd", lambda t: (0.5 * A, 0.0), 2 * A, RHO, jet=-1)
    assert rows[1]["start_circulation_m2_s"] == pytest.approx(2 * rows[0]["start_circulation_m2_s"], rel=1e-9)
    assert rows[0]["start_circulation_m2_s"] < 0 and rows[0]["impulse_z_N_s"] < 0
    vortex.write_vortex_csv(tmp_path / "vortex.csv", rows)
    head, *body = (tmp_path / "vortex.csv").read_text().splitlines()
    assert head.split(",") == list(vortex.VORTEX_COLUMNS) and len(body) == 2
    with pytest.raises(Exception, match="exist"):
        vortex.write_vortex_csv(tmp_path / "vortex.csv", rows)
    from matcal.report.vortexplots import vortex_png

    png = vortex_png(tmp_path / "vortex.png", rows, np.array([0.0, 0.1]), np.array([0.0, -1e-3]))
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_impulse_rate_is_exact_for_a_quadratic():
    t = np.array([0.0, 0.1, 0.25, 0.3, 0.5])
    np.testing.assert_allclose(vortex.impulse_rate(t, 3 * t ** 2 + t), 6 * t + 1, rtol=1e-12)


def test_measures_converge_at_first_order():
    errs = []
    for n in (20, 40):
        x, t, v = _fields(n)
        om = vortex.azimuthal_vorticity(x, t, v)
        errs.append(abs(vortex.lobe(om, vortex.cell_moments(x, t), np.ones(t.shape[1], bool), -1).circulation
                        / (-5 * U * A) - 1))
    assert errs[1] < 0.6 * errs[0]  # measured: 2.4 % -> 1.2 %


@pytest.mark.parametrize("swim", [False, True])
def test_bell_run_writes_vortex_series(tmp_path, swim):
    """vortex.csv holds every step of a bell run (tethered or swimming); at the frame times it equals
    the measures recomputed from the VTK series, i.e. the same fields by an independent path."""
    import sys
    from dataclasses import replace
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from test_fsi_bell import SMALL, TINY, _margin, _record

    from matcal.fsi.cases import bell

    setup = replace(SMALL, swim=swim)
    bell.run(_record(), cycles=1, resolution=TINY, out_dir=tmp_path, margin_calibration=_margin(),
             setup=setup, max_steps=4)
    head, *body = (tmp_path / "vortex.csv").read_text().splitlines()
    assert head.split(",") == list(vortex.VORTEX_COLUMNS)
    a = np.array([r.split(",") for r in body], float)
    assert a.shape == (5, len(vortex.VORTEX_COLUMNS)) and np.isfinite(a).all()
    np.testing.assert_allclose(a[:, 0], np.arange(5) * setup.gait.cycle_s / 60, atol=1e-9)
    assert np.all(a[0, 1:] == 0)  # at rest: no vorticity
    assert np.all(a[1:, 1] < 0) and np.all(a[1:, 4] > 0)  # both lobes seen near the margin, with their signs
    mc = vortex._csv_columns(tmp_path / "margin.csv")
    rows = vortex.series_from_pvd(
        tmp_path / "bell.pvd",
        lambda t: 1e-3 * np.array([np.interp(t, mc["t_s"], mc["margin_r_mm"]), np.interp(t, mc["t_s"], mc["margin_z_mm"])]),
        bell.VORTEX_WINDOW_R * setup.geometry.radius, setup.fluid.rho, jet=-1)
    for r in rows[1:]:
        k = int(np.argmin(np.abs(a[:, 0] - r["t_s"])))
        for j, key in enumerate(vortex.VORTEX_COLUMNS[1:], start=1):
            assert a[k, j] == pytest.approx(r[key], rel=1e-4, abs=1e-9 * np.abs(a[:, j]).max()), key
    assert (tmp_path / "vortex.png").read_bytes()[:4] == b"\x89PNG"
    from matcal.report.vortexplots import vorticity_rows_png

    png = vorticity_rows_png(tmp_path / "rows.png", {"a": tmp_path / "bell.pvd", "b": tmp_path / "bell.pvd"},
                             [0.0, 0.05], (20.0, 150.0, -110.0, -10.0), follow={"a": lambda t: 1.0, "b": lambda t: 0.0})
    assert png.read_bytes()[:4] == b"\x89PNG"
    # the movie: one frame per vorticity PNG, all on one colour scale, the bell outline and (swimming) the body
    import cv2

    frames = sorted((tmp_path / "frames").glob("vorticity_*.png"))
    cap = cv2.VideoCapture(str(tmp_path / "vorticity.mp4"))
    assert cap.isOpened() and int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == len(frames) == 3
    cap.release()


def test_run_vortex_writes_beside_the_runs_own_series(tmp_path):
    """The per-frame measures go to ``name``; the run's per-step vortex.csv stays as it was."""
    import meshio

    x, t, v = _fields(16)
    names = []
    for k in range(2):
        pts = np.vstack([x, np.zeros((1, x.shape[1]))]).T
        m = meshio.Mesh(pts, [("triangle", t.T)], point_data={"velocity": np.vstack([v, 0 * v[:1]]).T},
                        cell_data={"solid": [np.zeros(t.shape[1], np.int32)]})
        meshio.write(tmp_path / f"f{k}.vtu", m)
        names.append(f'<DataSet timestep="{0.1 * k}" part="0" file="f{k}.vtu"/>')
    (tmp_path / "bell.pvd").write_text("<VTKFile><Collection>" + "".join(names) + "</Collection></VTKFile>")
    (tmp_path / "margin.csv").write_text(f"t_s,margin_r_mm,margin_z_mm\n0,{500 * A},0\n0.1,{500 * A},0\n")
    own = "t_s\n0.0\n0.05\n0.1\n"
    (tmp_path / "vortex.csv").write_text(own)
    rows = vortex.run_vortex(tmp_path, 2 * A, RHO, jet=-1, name="vortex_frames.csv")
    assert len(rows) == 2 and rows[0]["start_circulation_m2_s"] < 0
    assert (tmp_path / "vortex.csv").read_text() == own
    head, *body = (tmp_path / "vortex_frames.csv").read_text().splitlines()
    assert head.split(",") == list(vortex.VORTEX_COLUMNS) and len(body) == 2
    with pytest.raises(Exception, match="exist"):
        vortex.run_vortex(tmp_path, 2 * A, RHO, jet=-1, name="vortex_frames.csv")
