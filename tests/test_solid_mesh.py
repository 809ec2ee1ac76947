"""Strip mesh: geometry, boundaries, mid-line nodes, initial curvature, curved clamp."""
from __future__ import annotations

import numpy as np
import pytest
from skfem import Basis, ElementQuad2, Functional

from matcal.errors import InputError
from matcal.solid import StripModel, strip_mesh
from matcal.solid.mesh import default_divisions


@Functional
def _one(w):
    return 1.0 + 0.0 * w.x[0]


def _area(strip):
    return _one.assemble(Basis(strip.mesh, ElementQuad2(), intorder=6))


@pytest.mark.parametrize("nx, ny", [(3, 2), (10, 4)])
def test_straight_mesh(nx, ny):
    strip = strip_mesh(0.08, 0.002, nx, ny)
    p = strip.mesh.doflocs
    assert np.isclose(p[0].min(), 0) and np.isclose(p[0].max(), 0.08)
    assert np.isclose(p[1].min(), -0.001) and np.isclose(p[1].max(), 0.001)
    assert np.isclose(_area(strip), 0.08 * 0.002, rtol=1e-12)
    assert strip.s_m.size == 2 * nx + 1
    assert set(strip.mesh.boundaries) >= {"clamp", "tip"}
    assert strip.mesh.boundaries["clamp"].size == ny


def test_midline_dofs_sit_on_the_midline():
    model = StripModel.from_dimensions(0.05, 0.002, nu=0.3, density_kg_m3=1000.0, nx=7, ny=4)
    locs = model.ub.doflocs
    xd, yd = model.midline_dofs.T
    np.testing.assert_allclose(locs[0, xd], model.strip.s_m, atol=1e-15)
    np.testing.assert_allclose(locs[1, xd], 0.0, atol=1e-15)
    np.testing.assert_array_equal(locs[:, xd], locs[:, yd])
    assert np.all(model.dof_component[xd] == 0) and np.all(model.dof_component[yd] == 1)
    np.testing.assert_array_equal(model.tip_dofs, model.midline_dofs[-1])


@pytest.mark.parametrize("kappa0", [5.0, -12.0])
def test_initial_curvature_maps_onto_arcs(kappa0):
    L, h = 0.1, 0.002
    strip = strip_mesh(L, h, 20, 2, kappa0=kappa0)
    mid = strip.reference_midline()
    R = 1.0 / kappa0
    np.testing.assert_allclose(np.hypot(mid[:, 0], mid[:, 1] - R), abs(R), rtol=1e-12)
    # an annular sector of length L (mid-line) and width h has area L h;
    # the isoparametric Q2 geometry reproduces it to interpolation accuracy
    assert abs(_area(strip) / (L * h) - 1) < 1e-6
    # the clamp face stays at x = 0
    clamp_nodes = strip.mesh.doflocs[:, strip.mesh.doflocs[0] < 1e-12]
    assert clamp_nodes.shape[1] >= 3


def test_curved_clamp_edge():
    r, L = 0.05, 0.35
    edge = lambda Y: np.sqrt(r ** 2 - Y ** 2) - r
    strip = strip_mesh(L, 0.02, 10, 2, clamp_edge=edge)
    p = strip.mesh.doflocs
    face = strip.mesh.facets[:, strip.mesh.boundaries["clamp"]]
    np.testing.assert_allclose(p[0, face], edge(p[1, face]), atol=1e-15)
    np.testing.assert_allclose(p[0, p[0] > L - 1e-12], L)        # tip face untouched
    np.testing.assert_allclose(strip.reference_midline()[:, 0], strip.s_m)


@pytest.mark.parametrize("kw, match", [
    (dict(length_m=0.0, thickness_m=0.002, nx=4), "length and thickness"),
    (dict(length_m=0.1, thickness_m=0.002, nx=4, ny=3), "even ny"),
    (dict(length_m=0.1, thickness_m=0.002, nx=0), "nx >= 1"),
    (dict(length_m=0.1, thickness_m=0.002, nx=4, kappa0=40.0), "curvature"),
    (dict(length_m=0.1, thickness_m=0.002, nx=4, clamp_edge=lambda Y: 0.01 + 0 * Y), "clamp_edge"),
])
def test_bad_mesh_input(kw, match):
    with pytest.raises(InputError, match=match):
        strip_mesh(**kw)


def test_default_divisions_are_graded_toward_the_clamp():
    X, ny = default_divisions(0.0883, 0.0021)
    d = np.diff(X)
    assert ny == 2 and np.isclose(X[0], 0) and np.isclose(X[-1], 0.0883)
    assert d[0] < 0.3 * 0.0021 and d.max() <= 2 * 0.0021 * (1 + 1e-9)
    assert np.all(d[1:] / d[:-1] < 1.3 + 1e-9)
    X, ny = default_divisions(0.1, 0.002, element_size_m=0.001, ny=4)
    assert ny == 4 and np.diff(X).max() <= 0.001 * (1 + 1e-9)
    with pytest.raises(InputError, match="element size"):
        default_divisions(0.1, 0.002, element_size_m=0.0)
    strip = strip_mesh(0.0883, 0.0021, default_divisions(0.0883, 0.0021)[0])
    np.testing.assert_allclose(strip.s_m[::2], default_divisions(0.0883, 0.0021)[0])
