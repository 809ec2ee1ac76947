"""The matrix actions of matcal.solid.forms equal the assembled matrices times the field."""
import numpy as np
import pytest
from skfem import Basis, ElementTriP1, ElementTriP2, ElementVector, MeshTri

from matcal.solid.forms import make_forms, point_fields
from matcal.solid.materials import make_law


@pytest.mark.parametrize("material", ["neo-hookean", "svk"])
@pytest.mark.parametrize("mixed", [False, True])
@pytest.mark.parametrize("axisymmetric", [False, True])
def test_actions_equal_matrix_products(material, mixed, axisymmetric):
    mesh = MeshTri.init_tensor(np.linspace(0.01, 0.03, 6), np.linspace(0.0, 0.004, 4))
    bu = Basis(mesh, ElementVector(ElementTriP2()))
    bp = Basis(mesh, ElementTriP1(), quadrature=bu.quadrature)
    x, y = bu.doflocs
    comp = np.arange(bu.N) % 2
    u = np.where(comp == 0, 2e-3 * y * x / 0.03, 1.5e-3 * np.sin(60 * x))  # bent and stretched
    du = np.where(comp == 0, np.cos(90 * y), x * y * 1e3)
    law = make_law(material, 0.45, "axisymmetric" if axisymmetric else "strain")
    p_field = 0.02 * np.asarray(bp.interpolate(np.sin(50 * bp.doflocs[0]))) if mixed else None
    fl = point_fields(law, bu.interpolate(u), p_field, np.asarray(bu.global_coordinates()), axisymmetric, mixed)
    kw = {k: a for k, a in fl.items() if isinstance(a, np.ndarray) and a.ndim >= 2}
    f = make_forms(law, axisymmetric, mixed)

    Kmat = f.material_uu.assemble(bu, **kw)
    act = f.material_action.assemble(bu, du=bu.interpolate(du), **kw)
    ref = Kmat @ du
    assert np.abs(ref).max() > 0
    np.testing.assert_allclose(act, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    if not mixed:
        return
    q = np.cos(40 * bp.doflocs[0]) + bp.doflocs[1] * 100
    qf = np.asarray(bp.interpolate(q))
    Kup = f.coupling_up.assemble(bp, bu, **kw)  # (velocity test, pressure trial)
    Kpp = f.pressure_pp.assemble(bp, **kw)
    for got, want in ((f.coupling_action_u.assemble(bu, q=qf, **kw), Kup @ q),
                      (f.coupling_action_p.assemble(bp, du=bu.interpolate(du), **kw), Kup.T @ du),
                      (f.pressure_action.assemble(bp, q=qf, **kw), Kpp @ q)):
        assert np.abs(want).max() > 0
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
