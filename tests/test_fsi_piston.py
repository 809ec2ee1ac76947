"""Piston-cylinder starting jet: mesh, piston program, mass balance, ring split, formation number."""
import numpy as np
import pytest

from matcal.fsi.cases import piston as pc
from matcal.fsi.vortex import azimuthal_vorticity, cell_moments

SETUP = pc.PistonSetup()


def test_piston_program_integrates_to_the_stroke():
    ts = np.linspace(0.0, SETUP.stroke_s, 40001)
    L = np.trapezoid([SETUP.velocity(t) for t in ts], ts)
    assert L == pytest.approx(SETUP.stroke_ratio * SETUP.diameter, rel=1e-6)
    assert SETUP.stroke(SETUP.stroke_s) == pytest.approx(L, rel=1e-6)
    assert SETUP.stroke(0.3 * SETUP.stroke_s) == pytest.approx(
        np.trapezoid([SETUP.velocity(t) for t in ts[ts <= 0.3 * SETUP.stroke_s]], ts[ts <= 0.3 * SETUP.stroke_s]),
        rel=1e-4)


def test_mesh_has_the_tube_wall_as_a_hole():
    tm = pc.piston_tank(SETUP, 0.002)
    m = tm.mesh
    c = m.p[:, m.t].mean(axis=1)
    R = 0.5 * SETUP.diameter
    assert not np.any((c[0] > R) & (c[0] < R + SETUP.wall) & (c[1] < 0))
    for name in ("axis", "piston", "nozzle", "bottom", "side", "top"):
        assert len(m.boundaries[name]) > 0, name


@pytest.fixture(scope="module")
def started_jet():
    fsi, tm = pc.build(SETUP, dict(h=0.004, steps_per_stroke=40))
    for _ in range(4):
        fsi.step()
    return fsi


def test_outflow_matches_the_piston_flux(started_jet):
    """Incompressible: the flow rate out of the top equals the piston's, 2 pi int v_z r dr."""
    from skfem import FacetBasis, Functional

    fsi = started_jet
    U = SETUP.velocity(fsi.t)
    assert U > 0.01  # the piston is moving: the balance is not 0 = 0
    q = Functional(lambda w: w["u"][1] * w.x[0])
    flux = {}
    for name in ("piston", "top"):
        fb = FacetBasis(fsi.bv.mesh, fsi.bv.elem, facets=fsi.bv.mesh.boundaries[name])
        flux[name] = 2 * np.pi * q.assemble(fb, u=fb.interpolate(fsi.v))
    slug = np.pi * (0.5 * SETUP.diameter) ** 2 * U
    assert 0.75 * slug < flux["piston"] < slug  # the piston's rim is held by the no-slip tube wall
    assert flux["top"] == pytest.approx(flux["piston"], rel=0.02)


def test_jet_vorticity_has_the_ring_sign(started_jet):
    om, mo, c = pc._jet_vorticity(started_jet)
    total, ring, _ = pc.ring_split(om, mo, c, 0.004)
    assert total > 0 and 0 < ring <= total


def test_ring_split_cuts_at_the_trough_and_formation_interpolates():
    # two blobs of positive vorticity on a strip of cells: a ring at z = 60 mm, a jet near the exit
    z = np.linspace(0.0005, 0.0995, 100)
    om = np.exp(-((z - 0.06) / 0.005) ** 2) + 0.6 * np.exp(-((z - 0.015) / 0.008) ** 2)
    mo = {"area": np.full(100, 1e-6)}
    c = np.vstack([np.full(100, 0.01), z])
    total, ring, z_cut = pc.ring_split(om, mo, c, 0.001)
    assert 0.03 < z_cut < 0.05
    assert ring == pytest.approx(1e-6 * om[z > z_cut].sum())
    assert total == pytest.approx(1e-6 * om.sum())
    F = pc.formation_number(np.array([1.0, 2.0, 3.0, 4.0]), np.array([0.0, 1.0, 2.0, 3.0]), 2.5)
    assert F == pytest.approx(3.5)
    # a trailing jet stronger than the ring (after the piston stops) does not hide the ring
    om2 = np.exp(-((z - 0.06) / 0.005) ** 2) + 1.6 * np.exp(-((z - 0.015) / 0.008) ** 2)
    _, ring2, z_cut2 = pc.ring_split(om2, mo, c, 0.001)
    assert 0.03 < z_cut2 < 0.05 and ring2 == pytest.approx(1e-6 * om2[z > z_cut2].sum())
