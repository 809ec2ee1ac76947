"""Homogenised six-fin bell law: stress = dW/dE, tangent = dS/dE, assembled tangent, limits, energy."""
from __future__ import annotations

import numpy as np
import pytest
from skfem import Basis, ElementTriP2, ElementVector, MeshTri

from matcal.errors import InputError
from matcal.solid.bellmaterial import (FibreShell, ShellFibres, fill_fraction, homogenised_bell_law,
                                       smooth_ramp, smooth_ramp_energy, smooth_ramp_slope)
from matcal.solid.forms import make_forms, mass_form, point_fields
from matcal.solid.kinematics import inv3
from matcal.solid.materials import NeoHookean, make_law

RNG = np.random.default_rng(11)
R, H = 0.105, 0.04                     # bell radius and height, m


def _law(phi_cap=True, e0=2e-3, E_mem=0.0718e6, E_fin=1.0e6):
    """Bell law of Mold Star fins and Ecoflex membranes (file-like constants)."""
    return homogenised_bell_law(fins=6, width_r=np.array([0.015, 0.105]), width=np.array([0.025, 0.040]),
                                thickness=0.003, membrane_thickness=0.0005, E_fin=E_fin, nu_fin=0.49,
                                E_membrane=E_mem, radius=R, height=H, nu_matrix=0.1, e0=e0)


def _fields(C, x):
    """(3, 3, 1, n) C and (2, 1, n) x from (n, 3, 3) and (n, 2) arrays."""
    return np.moveaxis(C, 0, -1)[:, :, None, :], np.moveaxis(x, 0, -1)[:, None, :]


def _random_C(n, hoop):
    """Axisymmetric right Cauchy-Green tensors: in-plane block random, hoop stretch ``hoop`` (n,)."""
    F = np.zeros((n, 3, 3))
    F[:, :2, :2] = np.eye(2) + 0.08 * RNG.standard_normal((n, 2, 2))
    F[:, 2, 2] = hoop
    return np.einsum("nki,nkj->nij", F, F)


def _stress(law, C, x):
    J = np.sqrt(np.linalg.det(np.moveaxis(C, (0, 1), (-2, -1))))
    p = law.lam * law.constraint(C, J)
    return law.stress(C, inv3(C), p) + law.fibre_fields(C, x)["fib_S"]


# radii in the cap (phi = 1), at the string, at mid radius and at the margin; hoop in compression / tension
POINTS = [(0.01, 0.97), (0.0354, 0.995), (0.06, 1.0005), (0.1, 1.04), (0.1, 0.93)]


@pytest.mark.parametrize("r, hoop", POINTS)
def test_stress_is_energy_derivative(r, hoop):
    law = _law()
    C, x = _fields(_random_C(1, np.array([hoop])), np.array([[r, -H * (r / R) ** 2]]))
    S = _stress(law, C, x)[:, :, 0, 0]
    S_fd, eps = np.zeros((3, 3)), 1e-7
    for i in range(3):
        for j in range(3):
            dC = np.zeros((3, 3, 1, 1))
            dC[i, j] += eps
            dC[j, i] += eps
            S_fd[i, j] = (law.energy(C + dC, x) - law.energy(C - dC, x))[0, 0] / (2 * eps)
    np.testing.assert_allclose(S, S_fd, rtol=1e-6, atol=1e-9 * np.abs(S).max())


@pytest.mark.parametrize("r, hoop", POINTS)
def test_material_tangent_is_stress_derivative(r, hoop):
    law = _law()
    C, x = _fields(_random_C(1, np.array([hoop])), np.array([[r, -H * (r / R) ** 2]]))
    dE = np.zeros((3, 3, 1, 1))
    dE[:2, :2, 0, 0] = 0.5 * (lambda A: A + A.T)(RNG.standard_normal((2, 2)))
    dE[2, 2] = RNG.standard_normal()
    Cinv = inv3(C)
    J = np.sqrt(np.linalg.det(np.moveaxis(C, (0, 1), (-2, -1))))
    p = law.lam * law.constraint(C, J)
    G = law.constraint_grad(C, Cinv)
    w = law.fibre_fields(C, x)
    dS = (law.dstress(Cinv, p, dE) + law.lam * np.einsum("ij...,ij...->...", G, dE) * G
          + law.fibre_dstress(w, dE))
    h = 1e-7
    dS_fd = (_stress(law, C + 2 * h * dE, x) - _stress(law, C - 2 * h * dE, x)) / (2 * h)
    np.testing.assert_allclose(dS, dS_fd, rtol=1e-5, atol=1e-7 * np.abs(dS).max())


def _patch(nr=5, nz=2, r0=0.02, r1=0.04):
    """A small meridional patch of the bell shell (r0..r1, 3 mm thick), P2 vector basis."""
    m = MeshTri.init_tensor(np.linspace(r0, r1, nr + 1), np.linspace(-0.0015, 0.0015, nz + 1))
    m = MeshTri(m.p + np.array([[0.0], [1.0]]) * (-H * (m.p[0] / R) ** 2), m.t)
    return Basis(m, ElementVector(ElementTriP2()))


def _assembled(law, basis, u):
    X = np.asarray(basis.global_coordinates())
    fl = point_fields(law, basis.interpolate(u), None, X, True, False)
    kw = {k: a for k, a in fl.items() if isinstance(a, np.ndarray) and a.ndim >= 2}
    f = make_forms(law, axisymmetric=True, mixed=False)
    return f.residual_u.assemble(basis, **kw), f.tangent_uu.assemble(basis, **kw).toarray(), \
        f.material_uu.assemble(basis, **kw).toarray()


@pytest.mark.parametrize("squeeze", [-1.0, 1.0], ids=["hoop-compression", "hoop-tension"])
def test_assembled_tangent_is_residual_derivative(squeeze):
    """The scikit-fem forms: tangent_uu = d residual_u / du by central differences."""
    law, basis = _law(), _patch()
    xy = basis.doflocs
    u = np.zeros(basis.N)
    u[0::2] = squeeze * 0.01 * xy[0, 0::2] + 1e-4 * np.sin(300 * xy[0, 0::2])   # hoop strain ~ +-1 %
    u[1::2] = 2e-4 * np.cos(200 * xy[0, 1::2])
    _, K, _ = _assembled(law, basis, u)
    h = 1e-8
    for j in RNG.choice(basis.N, 8, replace=False):
        e = np.zeros(basis.N)
        e[j] = h
        col = (_assembled(law, basis, u + e)[0] - _assembled(law, basis, u - e)[0]) / (2 * h)
        np.testing.assert_allclose(K[:, j], col, rtol=1e-5, atol=1e-6 * np.abs(K).max())


def test_isotropic_limit_reproduces_the_continuous_shell():
    """Zero fin and hoop terms over the fin material's own matrix: the neo-Hookean shell to round-off."""
    iso = make_law("neo-hookean", 0.49, "axisymmetric")
    r = tuple(np.linspace(0.0, R, 5))
    zero = (0.0,) * 5
    law = FibreShell(NeoHookean(iso.mu, iso.lam), ShellFibres(R, H, r, zero, zero, zero), 0.49)
    basis = _patch()
    u = 2e-5 * RNG.standard_normal(basis.N)
    a, b = _assembled(iso, basis, u), _assembled(law, basis, u)
    for x, y in zip(a, b):
        np.testing.assert_allclose(y, x, rtol=1e-13, atol=1e-13 * np.abs(x).max())


def test_homogenised_moduli_follow_the_fin_and_membrane_rules():
    """Small-strain moduli: meridional phi E_f + (1 - phi) E_0, hoop series in tension, matrix only in compression."""
    E_f, E_m, tm, h = 1.0e6, 0.0718e6, 0.0005, 0.003
    law = homogenised_bell_law(fins=6, width_r=np.array([0.015, 0.105]), width=np.array([0.025, 0.040]),
                               thickness=h, membrane_thickness=tm, E_fin=E_f, nu_fin=0.49, E_membrane=E_m,
                               radius=R, height=0.0, nu_matrix=0.0, wrinkled_fraction=0.1, e0=1e-4)
    r = 0.08
    phi = float(fill_fraction(r, 6, np.array([0.015, 0.105]), np.array([0.025, 0.040])))
    assert np.isclose(phi, 6 * (0.025 + 0.015 * (r - 0.015) / 0.09) / (2 * np.pi * r))
    e0 = E_m * tm / h / E_f
    x = np.array([[[r]], [[0.0]]])

    def uniaxial(k, eps):
        """Stress S_kk of a strain eps in slot k (flat disc: a = e_r, n = e_z, b = e_theta), others free."""
        from scipy.optimize import fsolve

        def res(free):
            Eg = np.zeros(3)
            Eg[k] = eps
            Eg[[i for i in range(3) if i != k]] = free
            C = np.diag(1 + 2 * Eg).reshape(3, 3, 1, 1)
            S = _stress(law, C, x)[:, :, 0, 0]
            return [S[i, i] for i in range(3) if i != k], S[k, k]

        free = fsolve(lambda f: np.array(res(f)[0]) / eps, np.zeros(2))
        return res(free)[1] / eps

    # meridional: the rule of mixtures, to within the matrix's restraint of the fins' Poisson contraction
    assert np.isclose(uniaxial(0, 1e-5), phi + (1 - phi) * e0, rtol=1e-2)
    hoop_t = 1.0 / (phi + (1 - phi) / e0)

    def incremental(e):                                  # hoop modulus between e and 2 e (|e| >> e0)
        return (2 * e * uniaxial(2, 2 * e) - e * uniaxial(2, e)) / e

    assert np.isclose(incremental(2e-3), hoop_t, rtol=0.02)                            # hoop tension
    assert np.isclose(incremental(-2e-3), 0.1 * e0, rtol=0.02)                         # hoop compression
    assert hoop_t > 10 * (0.1 * e0) and hoop_t < 0.05                                  # soft and asymmetric


def test_smooth_ramp_is_tension_only_and_consistent():
    e = np.linspace(-0.05, 0.05, 201)
    e0 = 2e-3
    m = smooth_ramp(e, e0)
    assert smooth_ramp(0.0, e0) == 0.0 and np.all(np.diff(m) > 0)
    assert np.all(m[e < -0.02] > -e0 / 2) and np.allclose(m[e > 0.02], e[e > 0.02] - e0 / 2, atol=1e-4)
    h = 1e-7
    np.testing.assert_allclose((smooth_ramp_energy(e + h, e0) - smooth_ramp_energy(e - h, e0)) / (2 * h), m,
                               atol=1e-9)
    np.testing.assert_allclose((smooth_ramp(e + h, e0) - smooth_ramp(e - h, e0)) / (2 * h),
                               smooth_ramp_slope(e, e0), atol=1e-6)


@pytest.mark.parametrize("kw, match", [
    (dict(membrane_thickness=0.004), "membrane thickness"),
    (dict(E_membrane=2e7), "softer"),
    (dict(nu_matrix=0.5), "Poisson"),
    (dict(e0=0.0), "smoothing"),
    (dict(wrinkled_fraction=0.0), "wrinkled"),
])
def test_bad_constants_are_one_line_errors(kw, match):
    base = dict(fins=6, width_r=np.array([0.0, 0.1]), width=np.array([0.02, 0.03]), thickness=0.003,
                membrane_thickness=0.0005, E_fin=1e6, nu_fin=0.49, E_membrane=7e4, radius=R, height=H)
    with pytest.raises(InputError, match=match):
        homogenised_bell_law(**{**base, **kw})


def test_mixed_formulation_refuses_a_matrix_without_bulk():
    law = homogenised_bell_law(fins=6, width_r=np.array([0.0, 0.1]), width=np.array([0.02, 0.03]),
                               thickness=0.003, membrane_thickness=0.0005, E_fin=1e6, nu_fin=0.49,
                               E_membrane=7e4, radius=R, height=H, nu_matrix=0.0)
    with pytest.raises(InputError, match="mixed"):
        make_forms(law, axisymmetric=True, mixed=True)


def test_energy_balance_of_a_damped_free_oscillation():
    """Annular bell patch clamped at its inner edge, released from a bent shape, Kelvin-Voigt damped.

    Implicit midpoint rule (the FSI's theta = 1/2 solid rows without water):
    kinetic + strain energy + dissipated work stays equal to the initial energy
    within 0.1 % over 0.2 s, while the damping removes a visible share (tip bend 15 mm: large rotations).
    """
    E, rho, tau = 1.0e6, 1120.0, 2e-4
    law = _law()
    basis = _patch(nr=6, nz=2, r0=0.02, r1=0.06)
    X = np.asarray(basis.global_coordinates())
    forms = make_forms(law, axisymmetric=True, mixed=False)
    M = mass_form(rho, True).assemble(basis).tocsr()
    held = basis.get_dofs(lambda x: np.isclose(x[0], 0.02)).all()
    free = np.setdiff1d(np.arange(basis.N), held)
    wq = basis.dx                                        # quadrature weights (2D), times r below

    def state(u):
        fl = point_fields(law, basis.interpolate(u), None, X, True, False)
        kw = {k: a for k, a in fl.items() if isinstance(a, np.ndarray) and a.ndim >= 2}
        return fl, kw

    def strain_energy(u):
        fl, _ = state(u)
        F = fl["F"]
        C = np.einsum("ki...,kj...->ij...", F, F)
        return E * float(np.sum(law.energy(C, X) * X[0] * wq))

    # initial shape: the static bend under a downward body load of 20 m/s^2, then released from rest
    from scipy.sparse.linalg import spsolve
    g = np.zeros(basis.N)
    g[1::2] = -20.0
    load = M @ g
    u = np.zeros(basis.N)
    for _ in range(20):
        _, kw = state(u)
        r = E * forms.residual_u.assemble(basis, **kw) - load
        du = spsolve((E * forms.tangent_uu.assemble(basis, **kw)).tocsr()[free][:, free].tocsc(), -r[free])
        u[free] += du
        if np.abs(du).max() < 1e-12:
            break
    assert np.abs(u[1::2]).max() > 1e-3                 # a bend of more than 1 mm
    v = np.zeros(basis.N)
    dt, n_steps = 1e-3, 200
    W0 = strain_energy(u)
    dissipated = 0.0
    for _ in range(n_steps):
        v_new = v.copy()
        for it in range(30):
            vm = 0.5 * (v + v_new)
            um = u + 0.5 * dt * vm
            _, kw = state(um)
            Km = forms.material_uu.assemble(basis, **kw)
            r = M @ (v_new - v) / dt + E * forms.residual_u.assemble(basis, **kw) + tau * E * (Km @ vm)
            K = M / dt + (0.25 * dt * E) * forms.tangent_uu.assemble(basis, **kw) + 0.5 * tau * E * Km
            dv = spsolve(K.tocsr()[free][:, free].tocsc(), -r[free])
            v_new[free] += dv
            if np.abs(dv).max() <= 1e-10 * max(np.abs(v_new).max(), 1e-9):
                break
        dissipated += dt * tau * E * float(vm @ (Km @ vm))   # at the converged midpoint (|dv| ~ 1e-10 |v|)
        vm = 0.5 * (v + v_new)
        u = u + dt * vm
        v = v_new
    total = 0.5 * float(v @ (M @ v)) + strain_energy(u) + dissipated
    assert dissipated > 0.05 * W0                        # the damping does something
    assert abs(total - W0) <= 1e-3 * W0, (total, W0, dissipated)
