"""Material laws and forms: stress = dW/dE, tangents = d(residual)/du, linearity in E."""
from __future__ import annotations

import numpy as np
import pytest

from matcal.errors import InputError
from matcal.solid import StripModel, make_law, neo_hookean, saint_venant_kirchhoff, unit_constants
from matcal.solid.kinematics import det3, inv3

RNG = np.random.default_rng(7)
MU, LAM = 1.3, 4.1


def _energy(name, C):
    """Strain energy written out independently of the library."""
    J = np.sqrt(np.linalg.det(C))
    if name == "neo-hookean":
        return MU / 2 * (np.trace(C) - 3) - MU * np.log(J) + LAM / 2 * np.log(J) ** 2
    Eg = 0.5 * (C - np.eye(3))
    return MU * np.sum(Eg * Eg) + LAM / 2 * np.trace(Eg) ** 2


def _as_field(A):
    return A.reshape(3, 3, 1, 1)


@pytest.mark.parametrize("law", [neo_hookean(MU, LAM), saint_venant_kirchhoff(MU, LAM)],
                         ids=["neo-hookean", "svk"])
def test_stress_is_energy_derivative(law):
    F = np.eye(3) + 0.2 * RNG.standard_normal((3, 3))
    C = F.T @ F
    Cf = _as_field(C)
    Cinv = inv3(Cf)
    J = np.sqrt(det3(Cf))
    p = law.lam * law.constraint(Cf, J)            # displacement formulation: p = lam g
    S = law.stress(Cf, Cinv, p)[:, :, 0, 0]
    # S = dW/dE = 2 dW/dC, by central differences on each symmetric component
    S_fd = np.zeros((3, 3))
    eps = 1e-6
    for i in range(3):
        for j in range(3):
            dC = np.zeros((3, 3))
            dC[i, j] += eps
            dC[j, i] += eps
            # symmetric perturbation: dW/d(eps) = 2 dW/dC_ij = S_ij (both for i = j and i != j)
            S_fd[i, j] = (_energy(law.name, C + dC) - _energy(law.name, C - dC)) / (2 * eps)
    np.testing.assert_allclose(S, S_fd, rtol=1e-6, atol=1e-8)
    # dg/dE is the derivative of the volumetric measure
    G = law.constraint_grad(Cf, Cinv)[:, :, 0, 0]
    dE = 0.5 * (lambda A: A + A.T)(RNG.standard_normal((3, 3)))
    g = lambda CC: law.constraint(_as_field(CC), np.sqrt(det3(_as_field(CC))))[0, 0]
    dg = (g(C + 2e-6 * dE) - g(C - 2e-6 * dE)) / 2e-6
    assert np.isclose(dg, np.sum(G * dE), rtol=1e-6)


def test_unit_constants_and_plane_stress_equivalence():
    for nu in (0.0, 0.3, 0.49, 0.4999):
        mu, lam = unit_constants(nu, "strain")
        assert np.isclose(mu * (3 * lam + 2 * mu) / (lam + mu), 1.0)       # E = 1
        assert np.isclose(lam / (2 * (lam + mu)), nu)
        mus, lams = unit_constants(nu, "stress")
        plane_modulus = 4 * mus * (mus + lams) / (lams + 2 * mus)
        assert np.isclose(plane_modulus, 1.0)                            # bending E h^3/12
        assert np.isclose(4 * mu * (mu + lam) / (lam + 2 * mu), 1 / (1 - nu ** 2))
    with pytest.raises(InputError, match="poisson"):
        unit_constants(0.5, "strain")
    with pytest.raises(InputError, match="material"):
        make_law("rubber", 0.3, "strain")


CASES = [(m, f, p) for m in ("neo-hookean", "svk") for f in ("mixed", "displacement")
         for p in ("strain", "stress", "axisymmetric")]


@pytest.mark.parametrize("material, formulation, plane", CASES)
def test_tangent_is_residual_derivative(material, formulation, plane):
    model = StripModel.from_dimensions(0.02, 0.002, nu=0.45, density_kg_m3=1000.0,
                                       material=material, formulation=formulation,
                                       plane=plane, nx=4, ny=2)
    x = 2e-5 * RNG.standard_normal(model.n_dofs)      # strains of a few per cent
    x[model.clamped_dofs] = 0.0
    st = model.state_from_x(x)
    K_mat, K_geo = model.tangent(st, 1.0)
    K = model.tangent_total(st, 1.0)
    d = RNG.standard_normal(model.n_dofs)
    d[model.clamped_dofs] = 0.0
    eps = 1e-8
    fd = (model.internal_force(model.state_from_x(x + eps * d), 1.0)
          - model.internal_force(model.state_from_x(x - eps * d), 1.0)) / (2 * eps)
    assert np.linalg.norm(K @ d - fd) < 1e-6 * np.linalg.norm(fd)  # central FD: ~1e-9 achieved
    assert abs(K - K_mat - K_geo).max() < 1e-12 * abs(K).max()
    for A in (K_mat, K_geo):
        assert abs(A - A.T).max() < 1e-12 * abs(A).max()
    assert abs(K_geo[model.n_u:]).sum() == 0.0


def test_everything_scales_linearly_with_E():
    model = StripModel.from_dimensions(0.02, 0.002, nu=0.49, density_kg_m3=1000.0, nx=4)
    x = 1e-4 * RNG.standard_normal(model.n_dofs)
    x[model.clamped_dofs] = 0.0
    st = model.state_from_x(x)
    f1, f2 = model.internal_force(st, 1.0), model.internal_force(st, 3.7e5)
    np.testing.assert_allclose(f2, 3.7e5 * f1, rtol=1e-13, atol=1e-13 * abs(f2).max())
    (a1, b1), (a2, b2) = model.tangent(st, 1.0), model.tangent(st, 3.7e5)
    assert abs(a2 - 3.7e5 * a1).max() < 1e-12 * abs(a2).max()
    assert abs(b2 - 3.7e5 * b1).max() < 1e-12 * abs(b2).max()


def test_zero_state_is_stress_free_and_mass_is_exact():
    model = StripModel.from_dimensions(0.03, 0.002, nu=0.4, density_kg_m3=1200.0, nx=5,
                                       kappa0=10.0)
    assert np.abs(model.internal_force(model.zero_state(), 1e6)).max() < 1e-9
    M = model.mass_matrix()
    ones_x = (model.dof_component == 0).astype(float)
    # total mass per unit width of a rigid x-translation: rho L h
    assert np.isclose(ones_x @ M @ ones_x, 1200.0 * 0.03 * 0.002, rtol=1e-6)
    load = model.load_vector(gravity=9.81)
    assert np.isclose(load[:model.n_u].sum(), -1200.0 * 9.81 * 0.03 * 0.002, rtol=1e-6)
    tip = model.load_vector(gravity=0.0, tip_load_N=[0.0, 2.0])
    assert np.isclose(tip.sum(), 2.0 / model.width_m)


@pytest.mark.parametrize("formulation, nu", [("displacement", 0.3), ("mixed", 0.49)])
def test_axisymmetric_lame_cylinder(formulation, nu):
    """Thick cylinder a < r < b in plane strain (u_z = 0), u_r(a) = 0, radial traction at b.

    Exact (linear): u_r = C1 (r - a^2 / r), C1 = s_b / (2 (lam + mu) + 2 mu a^2 / b^2).
    """
    import dataclasses

    from matcal.solid import newton

    a, b, H, E = 0.01, 0.03, 0.004, 1.0e6
    model = StripModel.from_dimensions(b - a, H, nu=nu, density_kg_m3=1.0, formulation=formulation,
                                       plane="axisymmetric", nx=8, ny=2, x0_m=a)
    # rollers on every node (u_z = 0: plane strain along the axis), u_r(a) = 0 from the clamp
    fixed = np.union1d(model.clamped_dofs, np.flatnonzero(model.dof_component == 1))
    model = dataclasses.replace(model, clamped_dofs=fixed,
                                free_dofs=np.setdiff1d(np.arange(model.n_dofs), fixed))
    s_b = 1e-6 * E
    load = model.load_vector(gravity=0.0, tip_load_N=[s_b * b * H, 0.0])   # per radian
    st, _, _ = newton(model, model.zero_state(), E, load, rtol=1e-11)
    mu, lam = E / (2 * (1 + nu)), E * nu / ((1 + nu) * (1 - 2 * nu))
    C1 = s_b / (2 * (lam + mu) + 2 * mu * a ** 2 / b ** 2)
    r = model.strip.s_m + a
    u_r = st.u[model.midline_dofs[:, 0]]
    np.testing.assert_allclose(u_r, C1 * (r - a ** 2 / r), rtol=1e-4, atol=1e-4 * C1 * b)
