"""The cached fluid assembly (matcal.fsi.fluidasm) against scikit-fem's assembly of the forms."""
import numpy as np
import pytest
from skfem import Basis, ElementTriP1, ElementTriP2, ElementVector

from matcal.fsi.fluid import FluidProperties, Interpolator, jacobian_forms, point_fields, residual_forms
from matcal.fsi.fluidasm import FluidAssembler

from conftest import box_mesh


def _state(axisymmetric: bool):
    """A moved fluid mesh (plate in a box) with smooth non-zero velocity, mesh and pressure fields."""
    r = np.linspace(0.0 if axisymmetric else -0.05, 0.05, 13)
    tm = box_mesh(r, np.linspace(0.0, 0.06, 11), {"solid": (0.02, 0.035, 0.025, 0.035)})
    mesh = tm.mesh
    bv = Basis(mesh, ElementVector(ElementTriP2()), elements=mesh.subdomains["fluid"])
    bp = Basis(mesh, ElementTriP1(), elements=mesh.subdomains["fluid"], quadrature=bv.quadrature)
    x, y = bv.doflocs
    comp = np.arange(bv.N) % 2
    um = np.where(comp == 0, 1e-3 * x * np.sin(40 * y), 8e-4 * np.cos(30 * x) * y / 0.06)
    v = np.where(comp == 0, 0.02 * x * np.cos(50 * y), 0.03 * np.sin(40 * x + 10 * y))
    vo = 0.7 * v + 0.01 * np.where(comp == 0, x, y)
    p = 40.0 * np.sin(30 * bp.doflocs[0]) * bp.doflocs[1]
    return bv, bp, um, v, vo, p


@pytest.mark.parametrize("axisymmetric", [False, True])
@pytest.mark.parametrize("grad_div", [0.0, 0.3])
@pytest.mark.parametrize("dt", [0.01, None])
def test_cached_assembly_equals_the_forms(axisymmetric, grad_div, dt):
    """Momentum and continuity residuals and both Newton blocks equal scikit-fem's to round-off."""
    bv, bp, um, v, vo, p = _state(axisymmetric)
    props, theta = FluidProperties(1000.0, 1e-3, grad_div), 0.55
    th = 1.0 if dt is None else theta
    vth = th * v + (1 - th) * vo
    ip = Interpolator(bv)
    fw = point_fields(bv, um, um / 0.01, v, vo, vth, ip, axisymmetric)
    fa = FluidAssembler(bv, bp, ip)

    r_v, r_p = residual_forms(props, dt, theta, axisymmetric)
    rv0 = r_v.assemble(bv, p=np.asarray(bp.interpolate(p)), **fw)
    rp0 = r_p.assemble(bp, **fw)
    rv1, rp1 = fa.residual(props, dt, fw, fa.pressure(p), axisymmetric)
    assert np.abs(rv0).max() > 0 and np.abs(rp0).max() > 0
    np.testing.assert_allclose(rv1, rv0, rtol=0, atol=1e-12 * np.abs(rv0).max())
    np.testing.assert_allclose(rp1, rp0, rtol=0, atol=1e-12 * np.abs(rp0).max())

    a_vv, b_pv = jacobian_forms(props, dt, theta, axisymmetric)
    A0, B0 = a_vv.assemble(bv, **fw), b_pv.assemble(bp, bv, **fw)
    A1, B1 = fa.jacobian(props, dt, theta, fw, axisymmetric)
    assert A1.shape == A0.shape and B1.shape == B0.shape
    assert abs(A1 - A0).max() <= 1e-12 * abs(A0).max()
    assert abs(B1 - B0).max() <= 1e-12 * abs(B0).max()


def test_fsi_steps_agree_between_assemblies():
    """Three steps of a plate released in a closed axisymmetric tank: the same state with the cached
    assembly as with scikit-fem's, to the Newton tolerance."""
    from matcal.fsi.coupling import MonolithicFSI, SolidProperties

    tm = box_mesh(np.linspace(0.0, 0.05, 21), np.linspace(0.0, 0.06, 25), {"solid": (0.02, 0.05, 0.0275, 0.0325)})
    still = lambda t, X: (np.zeros_like(X), np.zeros_like(X))  # noqa: E731
    out = {}
    for assembly in ("forms", "cached"):
        fsi = MonolithicFSI(tm, FluidProperties(1000.0, 1e-3), SolidProperties(2e5, 0.4, 1000.0),
                            {n: still for n in ("wall", "bottom", "top")}, dt=0.008, theta=0.5, pin_pressure=True,
                            axisymmetric=True, symmetry=("axis",), solver="superlu", assembly=assembly)
        sd = fsi.solid_dofs
        ax = sd[sd % 2 == 1]
        fsi.v[ax] = 0.05 * ((0.05 - fsi.bv.doflocs[0, ax]) / 0.03) ** 2
        fsi.vo[:] = fsi.v
        its = [fsi.step().iterations for _ in range(3)]
        out[assembly] = (fsi, its)
    a, b = out["forms"][0], out["cached"][0]
    assert out["forms"][1] == out["cached"][1]
    assert np.abs(a.v).max() > 0.01
    np.testing.assert_allclose(b.v, a.v, rtol=0, atol=1e-6 * np.abs(a.v).max())
    np.testing.assert_allclose(b.u, a.u, rtol=0, atol=1e-6 * np.abs(a.u).max())
    np.testing.assert_allclose(b.p, a.p, rtol=0, atol=1e-5 * np.abs(a.p).max())


def test_unknown_assembly_is_refused():
    from matcal.errors import InputError
    from matcal.fsi.coupling import MonolithicFSI

    tm = box_mesh(np.linspace(0.0, 0.05, 5), np.linspace(0.0, 0.05, 5), {})
    with pytest.raises(InputError, match="assembly"):
        MonolithicFSI(tm, FluidProperties(), None, {}, dt=0.01, assembly="fast")
