"""Static strip solve: sensitivities, warm starts, loads, bad input."""
from __future__ import annotations

import numpy as np
import pytest

from matcal.errors import ConvergenceError, InputError
from matcal.solid import StripModel, solve_static
from conftest import make_specimen


@pytest.fixture(scope="module")
def sag_model():
    return StripModel.from_specimen(make_specimen("sag"))


@pytest.fixture(scope="module")
def sag_1mpa(sag_model):
    return solve_static(sag_model, 1.0e6)


def test_dE_matches_central_difference(sag_model, sag_1mpa):
    E, dE = 1.0e6, 1.0e3
    hi = solve_static(sag_model, E + dE, warm=sag_1mpa)
    lo = solve_static(sag_model, E - dE, warm=sag_1mpa)
    fd_tip = (hi.tip_mm - lo.tip_mm) / (2 * dE)
    fd_cl = (hi.centerline_mm - lo.centerline_mm) / (2 * dE)
    assert np.linalg.norm(sag_1mpa.dtip_dE - fd_tip) < 1e-3 * np.linalg.norm(fd_tip)
    assert np.abs(sag_1mpa.dcenterline_dE - fd_cl).max() < 1e-3 * np.abs(fd_cl).max()


def test_warm_start_is_a_few_newton_steps(sag_model, sag_1mpa):
    st = solve_static(sag_model, 1.05e6, warm=sag_1mpa)
    assert st.n_newton <= 3 and st.n_steps == 1
    cold = solve_static(sag_model, 1.05e6)
    np.testing.assert_allclose(st.tip_mm, cold.tip_mm, atol=1e-6)


def test_result_frame_and_shapes(sag_model, sag_1mpa):
    st = sag_1mpa
    n = st.s_mm.size
    assert st.centerline_mm.shape == (n, 2) and st.dcenterline_dE.shape == (n, 2)
    np.testing.assert_allclose(st.centerline_mm[0], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(st.s_mm[[0, -1]], [0.0, 88.3])
    assert st.tip_mm[1] < 0 and 0 < st.tip_mm[0] < 88.3     # sags down, away from the clamp
    assert st.dtip_dE[1] > 0                                  # stiffer -> higher tip
    assert st.load_fraction == 1.0


def test_centerline_at_requested_arc_lengths(sag_model, sag_1mpa):
    st = sag_1mpa
    # at the nodes the interpolation returns the nodal values
    np.testing.assert_allclose(sag_model.centerline_mm(st.state, st.s_mm), st.centerline_mm,
                               atol=1e-12)
    s = np.linspace(0.0, 88.3, 57)
    cl = sag_model.centerline_mm(st.state, s)
    # the deformed mid-line stretches little (< 0.5 % next to the clamp, where it is in tension)
    seg = np.linalg.norm(np.diff(cl, axis=0), axis=1)
    np.testing.assert_allclose(seg, np.diff(s), rtol=5e-3)
    # piecewise-quadratic interpolation reproduces a quadratic field exactly
    X = sag_model.ub.doflocs[0]
    vec = np.where(sag_model.dof_component == 1, X ** 2, 0.0)
    np.testing.assert_allclose(sag_model.midline_displacement_mm(vec, s)[:, 1],
                               1e3 * (s * 1e-3) ** 2, rtol=1e-12)
    other = solve_static(sag_model, 1.0e6, warm=st, s_mm=s)
    np.testing.assert_allclose(other.centerline_mm, cl, atol=1e-6)
    assert other.dcenterline_dE.shape == (57, 2)
    np.testing.assert_allclose(other.tip_mm, st.tip_mm, atol=1e-6)
    with pytest.raises(InputError, match="s_mm"):
        solve_static(sag_model, 1.0e6, s_mm=[-1.0, 10.0])


@pytest.mark.parametrize("E", [0.0, -1.0, float("nan"), "abc"])
def test_bad_modulus(sag_model, E):
    with pytest.raises(InputError, match="E must be"):
        solve_static(sag_model, E)


def test_bad_inputs(sag_model):
    with pytest.raises(InputError, match="gravity"):
        solve_static(sag_model, 1e6, gravity=-1.0)
    with pytest.raises(InputError, match="tip_load_N"):
        solve_static(sag_model, 1e6, tip_load_N=[1.0])
    with pytest.raises(InputError, match="effect 'creep'"):
        solve_static(sag_model, 1e6, effects={"creep": 1.0})
    other = StripModel.from_dimensions(0.05, 0.002, nu=0.3, density_kg_m3=1000.0, nx=3)
    with pytest.raises(InputError, match="different model"):
        solve_static(sag_model, 1e6, warm=solve_static(other, 1e6))
    with pytest.raises(InputError, match="warm must be"):
        solve_static(sag_model, 1e6, warm=[0.0])
    with pytest.raises(InputError, match="material"):
        StripModel.from_specimen(make_specimen("sag"), material="mooney")
    with pytest.raises(InputError, match="formulation"):
        StripModel.from_specimen(make_specimen("sag"), formulation="hybrid")
    with pytest.raises(InputError, match="plane"):
        StripModel.from_specimen(make_specimen("sag"), plane="shell")
    with pytest.raises(InputError, match="element size"):
        StripModel.from_specimen(make_specimen("sag"), element_size_mm=-1.0)


def test_nonconvergence_reports_load_fraction():
    # A very soft, very long strip under a huge tip load: the load stepping stalls.
    model = StripModel.from_dimensions(1.0, 0.001, nu=0.3, density_kg_m3=1000.0, nx=4)
    with pytest.raises(ConvergenceError, match=r"last converged load fraction \d\.\d{4}"):
        solve_static(model, 1.0, tip_load_N=[0.0, -1e6])


# ---------------------------------------------------------------- verification
from scipy.integrate import solve_bvp          # noqa: E402

from matcal.solid import newton                # noqa: E402

RHO, G = 1000.0, 9.81


def _modulus_for(kappa, L, h, nu, plane="strain"):
    """E giving the load number kappa = w L^3 / EI' (EI' with the plane-strain factor)."""
    factor = 1.0 / (1.0 - nu ** 2) if plane == "strain" else 1.0
    return RHO * G * h * L ** 3 / kappa * 12.0 / (h ** 3 * factor)


@pytest.mark.parametrize("plane, nu", [("strain", 0.3), ("strain", 0.49), ("stress", 0.49)])
def test_small_load_matches_euler_bernoulli(plane, nu):
    L, h = 0.1, 0.001                       # L/h = 100: shear and root effects < 0.2 %
    E = _modulus_for(1e-3, L, h, nu, plane)
    model = StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=RHO, plane=plane)
    st = solve_static(model, E)
    EI = E * h ** 3 / 12.0 / ((1 - nu ** 2) if plane == "strain" else 1.0)
    w_eb = RHO * G * h * L ** 4 / (8.0 * EI)
    assert abs(-st.tip_mm[1] * 1e-3 / w_eb - 1.0) < 5e-3


def _heavy_elastica_tip(kappa):
    """Inextensible heavy cantilever: psi'' = -kappa (1 - s) cos psi, psi(0) = 0, psi'(1) = 0.

    psi is the droop angle; returns the tip (x, y)/L with y up. Continuation in kappa.
    """
    s = np.linspace(0.0, 1.0, 201)
    y = np.vstack([np.zeros_like(s), np.zeros_like(s), s, np.zeros_like(s)])
    levels = [kappa]
    while levels[-1] > 5.0:
        levels.append(levels[-1] / 2)
    for k in reversed(levels):
        sol = solve_bvp(lambda s, y: np.vstack([y[1], -k * (1 - s) * np.cos(y[0]),
                                                np.cos(y[0]), -np.sin(y[0])]),
                        lambda a, b: np.array([a[0], b[1], a[2], a[3]]), s, y, tol=1e-8,
                        max_nodes=100000)
        assert sol.success
        y = sol.sol(s)
    return y[2:, -1]


@pytest.mark.parametrize("kappa", [5.0, 20.0, 40.0])
def test_heavy_elastica(kappa):
    # L/h = 50: the FE strip also stretches (axial strain ~ kappa (h/L)^2 / 12 ~ 1e-3
    # at kappa = 40) and shears; the inextensible elastica neglects both.
    L, h, nu = 0.1, 0.002, 0.3
    model = StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=RHO)
    st = solve_static(model, _modulus_for(kappa, L, h, nu))
    ref = _heavy_elastica_tip(kappa)
    assert np.abs(st.tip_mm * 1e-3 / L - ref).max() < 3e-3
    assert st.tip_mm[1] < 0


def test_very_heavy_strip_tends_to_the_inextensible_elastica():
    # kappa = 400: the FE tip sits below the inextensible elastica by the
    # self-weight stretch, which scales with kappa (h/L)^2 -> x4 less per halving of h
    L, nu, kappa = 0.1, 0.3, 400.0
    ref = _heavy_elastica_tip(kappa)
    errs = []
    for h in (0.001, 0.0005):
        model = StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=RHO)
        st = solve_static(model, _modulus_for(kappa, L, h, nu))
        errs.append(np.abs(st.tip_mm * 1e-3 / L - ref).max())
    assert errs[0] < 3e-3 and errs[1] < 1e-3
    assert 3.0 < errs[0] / errs[1] < 5.5


def test_mixed_formulation_does_not_lock_displacement_formulation_does():
    L, h = 0.1, 0.002
    E = _modulus_for(0.1, L, h, 0.0)
    nus = np.array([0.49, 0.495, 0.499])

    def tip(nu, formulation):
        m = StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=RHO,
                                       formulation=formulation, nx=10, ny=2)
        return -solve_static(m, E).tip_mm[1]

    mixed = [tip(nu, "mixed") for nu in nus]
    trend = np.polyval(np.polyfit(nus, mixed, 2), 0.4999)
    assert abs(tip(0.4999, "mixed") / trend - 1) < 1e-2
    # same coarse mesh, displacement-only: far too stiff, and worse as nu -> 1/2
    ratio_49 = tip(0.49, "displacement") / mixed[0]
    ratio_4999 = tip(0.4999, "displacement") / tip(0.4999, "mixed")
    assert ratio_4999 < 0.9 and ratio_4999 < ratio_49


@pytest.mark.parametrize("mu, ux_ref, uy_ref", [(0.5e6, -7.187e-3, -66.10e-3),    # CSM1
                                                  (2.0e6, -0.469e-3, -16.97e-3)])   # CSM2
def test_turek_hron_csm(mu, ux_ref, uy_ref):
    # flag 0.35 x 0.02 m attached to the cylinder (r = 0.05): the root follows the arc
    r, nu = 0.05, 0.4
    model = StripModel.from_dimensions(
        0.35, 0.02, nu=nu, density_kg_m3=1000.0, material="svk", nx=35, ny=2,
        clamp_edge=lambda Y: np.sqrt(r ** 2 - Y ** 2) - r)
    st = solve_static(model, 2 * mu * (1 + nu), gravity=2.0)
    ux, uy = st.tip_mm * 1e-3 - [0.35, 0.0]
    assert abs(ux / ux_ref - 1) < 1e-2
    assert abs(uy / uy_ref - 1) < 1e-2


def test_moldstar_default_mesh_within_0p1_percent_of_fine_mesh():
    spec = make_specimen("sag")
    fine = solve_static(StripModel.from_specimen(spec, element_size_mm=0.525, ny=4), 1.0e6)
    default = solve_static(StripModel.from_specimen(spec), 1.0e6)
    assert np.linalg.norm(default.tip_mm - fine.tip_mm) < 1e-3 * 88.3
    # and the curve, not only the tip
    cl = StripModel.from_specimen(spec).centerline_mm(default.state, fine.s_mm)
    assert np.abs(cl - fine.centerline_mm).max() < 1e-3 * 88.3


def _timoshenko_cantilever(P, L, D, E, nu):
    """Exact plane-strain displacement of a cantilever with a parabolic end shear P (N/m).

    Timoshenko & Goodier's solution with plane-strain constants; clamp at x = 0,
    load at x = L, y across the depth D. Returns u(x, y) -> (2, ...) array.
    """
    Ep, nup = E / (1 - nu ** 2), nu / (1 - nu)
    I = D ** 3 / 12.0

    def u(x, y):
        ux = -P * y / (6 * Ep * I) * ((6 * L - 3 * x) * x + (2 + nup) * (y ** 2 - D ** 2 / 4))
        uy = P / (6 * Ep * I) * (3 * nup * y ** 2 * (L - x) + (4 + 5 * nup) * D ** 2 * x / 4
                                  + (3 * L - x) * x ** 2)
        return np.array([ux, uy])
    return u


def _stress_of(u, x, y, E, nu, d=1e-6):
    """Plane-strain linear stress (sxx, syy, sxy) of a displacement field by central differences."""
    gx = (u(x + d, y) - u(x - d, y)) / (2 * d)
    gy = (u(x, y + d) - u(x, y - d)) / (2 * d)
    mu, lam = E / (2 * (1 + nu)), E * nu / ((1 + nu) * (1 - 2 * nu))
    exx, eyy, exy = gx[0], gy[1], 0.5 * (gx[1] + gy[0])
    return lam * (exx + eyy) + 2 * mu * exx, lam * (exx + eyy) + 2 * mu * eyy, 2 * mu * exy


@pytest.mark.parametrize("formulation", ["displacement", "mixed"])
def test_mesh_convergence_rate(formulation):
    from skfem import FacetBasis, LinearForm, asm

    L, D, E, nu = 1.0, 0.1, 1.0e6, 0.3
    P = -1e-9 * E * D ** 3 / L ** 2          # tiny load: the large-strain model is linear here
    exact = _timoshenko_cantilever(P, L, D, E, nu)
    # the field really is an elasticity solution: balance in the interior, free long edges
    xs, ys = np.meshgrid(np.linspace(0.2, 0.8, 4), np.linspace(-D / 3, D / 3, 3))
    d = 1e-4
    s_xp, s_xm = _stress_of(exact, xs + d, ys, E, nu), _stress_of(exact, xs - d, ys, E, nu)
    s_yp, s_ym = _stress_of(exact, xs, ys + d, E, nu), _stress_of(exact, xs, ys - d, E, nu)
    div_x = (s_xp[0] - s_xm[0] + s_yp[2] - s_ym[2]) / (2 * d)
    div_y = (s_xp[2] - s_xm[2] + s_yp[1] - s_ym[1]) / (2 * d)
    scale = abs(P) / D ** 2
    assert np.abs(div_x).max() < 1e-3 * scale and np.abs(div_y).max() < 1e-3 * scale
    top = _stress_of(exact, xs, D / 2 + 0 * xs, E, nu)
    assert np.abs(top[1]).max() < 1e-3 * abs(P) / D and np.abs(top[2]).max() < 1e-3 * abs(P) / D

    @LinearForm
    def end_traction(v, w):
        sxx, _, sxy = _stress_of(exact, w.x[0], w.x[1], E, nu)
        v = np.asarray(v)
        return sxx * v[0] + sxy * v[1]

    errors, sizes = [], []
    for n in (1, 2, 4):
        model = StripModel.from_dimensions(L, D, nu=nu, density_kg_m3=1.0, material="svk",
                                           formulation=formulation, nx=10 * n, ny=2 * n)
        fb = FacetBasis(model.strip.mesh, model.ub.elem, facets="tip", intorder=6)
        load = np.concatenate([asm(end_traction, fb), np.zeros(model.n_p)])
        u0 = np.zeros(model.n_u)
        cd = model.clamped_dofs
        u0[cd] = exact(*model.ub.doflocs[:, cd])[model.dof_component[cd], np.arange(cd.size)]
        out = newton(model, model.state_from_x(np.concatenate([u0, np.zeros(model.n_p)])),
                     E, load, rtol=1e-12)
        assert out is not None
        tip = out[0].u[model.tip_dofs]
        errors.append(np.linalg.norm(tip - exact(L, 0.0)) / np.linalg.norm(exact(L, 0.0)))
        sizes.append(L / (10 * n))
    rate = np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    # Q2 displacement: O(h^3) in L2 (nodal values are at least as good; measured 3.7)
    assert rate > 3.0 - 0.3, (rate, errors)
    assert errors[-1] < 3e-6


@pytest.mark.parametrize("load, w_ref, u_ref", [(1.0, 0.30172, 0.05643), (2.0, 0.49346, 0.16064)])
def test_tip_load_matches_bisshopp_drucker(load, w_ref, u_ref):
    # published inextensible elastica of a cantilever with a dead tip load P L^2 / EI
    L, h, nu, E = 0.1, 0.001, 0.3, 1.0e6
    EI = E * h ** 3 / (12 * (1 - nu ** 2))
    model = StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=RHO)
    st = solve_static(model, E, gravity=0.0, tip_load_N=[0.0, -load * EI / L ** 2])
    assert abs(-st.tip_mm[1] * 1e-3 / L - w_ref) < 1e-3
    assert abs(1 - st.tip_mm[0] * 1e-3 / L - u_ref) < 1e-3


def test_hanging_strip_stretches_like_a_bar():
    # decay orientation: gravity along the strip; linear bar under self-weight,
    # uniaxial plane-strain stress: delta = rho g L^2 / (2 E / (1 - nu^2))
    L, h, nu = 0.1, 0.001, 0.3
    E = RHO * G * L / 1e-4 / (1 - nu ** 2)          # root strain 1e-4
    model = StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=RHO, orientation="decay")
    st = solve_static(model, E)
    delta = RHO * G * L ** 2 * (1 - nu ** 2) / (2 * E)
    assert abs(st.tip_mm[0]) < 1e-9 * L * 1e3
    assert abs((-st.tip_mm[1] * 1e-3 - L) / delta - 1) < 1e-2
    assert st.dtip_dE[1] > 0                          # stiffer -> shorter


@pytest.mark.parametrize("kappa, curl, tilt", [(5.0, 0.5, 0.0), (5.0, 0.0, 0.3), (10.0, -0.3, -0.2)])
def test_initial_curvature_and_gravity_tilt_match_elastica(kappa, curl, tilt):
    # psi = droop angle; gravity g (sin a, -cos a); stress-free curvature kappa0 (curl = kappa0 L):
    # psi'' = -kappa (1 - s) cos(psi + a), psi(0) = 0, psi'(1) = -curl
    L, h, nu = 0.1, 0.002, 0.3
    s = np.linspace(0.0, 1.0, 201)
    y = np.vstack([np.zeros_like(s), np.zeros_like(s), s, np.zeros_like(s)])
    sol = solve_bvp(lambda s, y: np.vstack([y[1], -kappa * (1 - s) * np.cos(y[0] + tilt),
                                            np.cos(y[0]), -np.sin(y[0])]),
                    lambda a, b: np.array([a[0], b[1] + curl, a[2], a[3]]), s, y, tol=1e-8,
                    max_nodes=100000)
    assert sol.success
    model = StripModel.from_dimensions(L, h, nu=nu, density_kg_m3=RHO, kappa0=curl / L)
    st = solve_static(model, _modulus_for(kappa, L, h, nu), gravity_angle_rad=tilt)
    assert np.abs(st.tip_mm * 1e-3 / L - sol.sol(1.0)[2:]).max() < 3e-3
    tilted = solve_static(model, _modulus_for(kappa, L, h, nu), effects={"gravity_tilt": tilt})
    np.testing.assert_allclose(tilted.tip_mm, st.tip_mm, atol=1e-9)
