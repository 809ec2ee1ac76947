"""Mesh motion: the Jacobian-stiffened extension under large imposed motion, and the guard."""
import numpy as np
import pytest
from skfem import Basis, ElementTriP2, ElementVector

from matcal.errors import ConvergenceError
from matcal.fsi.ale import MeshMotion, rigid_motion, vertex_area_ratio
from matcal.fsi.meshing import FinGeometry, fin_tank


@pytest.fixture(scope="module")
def fin_mesh():
    tm = fin_tank(FinGeometry(), h_fin=0.002, h_far=0.03)
    basis = Basis(tm.mesh, ElementVector(ElementTriP2()))
    solid = np.unique(Basis(tm.mesh, basis.elem, elements=tm.mesh.subdomains["solid"]).element_dofs)
    moving = np.unique(np.concatenate([solid, basis.get_dofs("connector").all()]))
    fixed = np.unique(np.concatenate([moving, basis.get_dofs().all()]))
    return tm, basis, moving, fixed


def _rotated(basis, moving, angle_deg, axis):
    u = np.zeros(basis.N)
    X = basis.doflocs[:, moving]
    disp, _ = rigid_motion(np.radians(angle_deg), 0.0, axis, X)
    u[moving] = disp[moving % 2, np.arange(len(moving))]
    return u


@pytest.mark.parametrize("angle", [10.0, 25.0, -25.0])
def test_large_rotation_keeps_elements_valid(fin_mesh, angle):
    tm, basis, moving, fixed = fin_mesh
    mm = MeshMotion(basis, tm.mesh.subdomains["fluid"], fixed, chi=1.0)
    um = mm.extend(_rotated(basis, moving, angle, FinGeometry().axis))
    assert mm.quality(um) > 0.2
    # the imposed dofs are untouched, and an interior vertex really moved
    np.testing.assert_array_equal(um[fixed], _rotated(basis, moving, angle, FinGeometry().axis)[fixed])
    assert np.abs(um[mm.interior]).max() > 0.01


def test_stiffening_beats_plain_elasticity(fin_mesh):
    """Jacobian-based stiffening keeps the worst element better than chi = 0."""
    tm, basis, moving, fixed = fin_mesh
    u = _rotated(basis, moving, 25.0, FinGeometry().axis)
    q = {chi: MeshMotion(basis, tm.mesh.subdomains["fluid"], fixed, chi=chi).quality(
        MeshMotion(basis, tm.mesh.subdomains["fluid"], fixed, chi=chi).extend(u)) for chi in (0.0, 1.0)}
    assert q[1.0] > q[0.0]


def test_rigid_translation_is_reproduced_exactly(fin_mesh):
    """Body and outer walls moved by the same vector: the extension is that uniform field."""
    tm, basis, moving, fixed = fin_mesh
    u = np.zeros(basis.N)
    u[fixed[fixed % 2 == 0]] = 0.013
    u[fixed[fixed % 2 == 1]] = -0.004
    um = MeshMotion(basis, tm.mesh.subdomains["fluid"], fixed).extend(u)
    np.testing.assert_allclose(um[0::2], 0.013, atol=1e-12)
    np.testing.assert_allclose(um[1::2], -0.004, atol=1e-12)


def test_guard_stops_before_inversion(fin_mesh):
    tm, basis, moving, fixed = fin_mesh
    mm = MeshMotion(basis, tm.mesh.subdomains["fluid"], fixed, guard=0.05)
    u = _rotated(basis, moving, 170.0, FinGeometry().axis)
    with pytest.raises(ConvergenceError, match=r"t = 1\.2500 s"):
        mm.update(u, 1.25)


def test_vertex_area_ratio_detects_flip():
    from skfem import MeshTri

    m = MeshTri()
    flip = np.zeros((2, m.nvertices))
    flip[0] = -2 * m.p[0]  # mirror x -> -x
    assert (vertex_area_ratio(m, flip) < 0).all()
    assert np.allclose(vertex_area_ratio(m, 0 * flip), 1.0)
