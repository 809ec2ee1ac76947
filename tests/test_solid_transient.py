"""Transient dynamics and damping: generalized-alpha on mechanical systems and the strip.

Truths computed here, independently of matcal.solid.modal/damping:
the trapezoidal rule's discrete frequency, dense eigen-solves of the
pressure-condensed stiffness, and characteristic polynomials of one mode
with each damping model (numpy roots).
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl
import scipy.sparse as sp
import skfem as fem
from scipy.optimize import least_squares
from skfem.helpers import ddot, div, dot, sym_grad

from matcal.errors import ConvergenceError, InputError
from matcal.solid.damping import KelvinVoigt, Maxwell, Rayleigh
from matcal.solid.transient import GeneralizedAlpha, MechanicalSystem, integrate


# ---------------------------------------------------------------- a linear mixed system
def linear_mixed_strip(L=0.1, h=0.004, E=1e6, nu=0.45, rho=1000.0, nx=16, ny=2, geo=0.0,
                       g=0.0):
    """Linear plane-strain cantilever, P2 displacement / P1 pressure (p = lam div u).

    ``geo`` adds an artificial geometric stiffness ``geo * M`` (a uniform
    spring foundation) so that the material share of the modes is < 1.
    Returns (system, K_mat, K_geo) on the free dofs.
    """
    m = fem.MeshTri.init_tensor(np.linspace(0, L, nx + 1), np.linspace(-h / 2, h / 2, ny + 1))
    bu = fem.Basis(m, fem.ElementVector(fem.ElementTriP2()))
    bp = bu.with_element(fem.ElementTriP1())
    mu, lam = E / (2 * (1 + nu)), E * nu / ((1 + nu) * (1 - 2 * nu))

    @fem.BilinearForm
    def a(u, v, w):
        return 2 * mu * ddot(sym_grad(u), sym_grad(v))

    @fem.BilinearForm
    def b(p, v, w):
        return p * div(v)

    @fem.BilinearForm
    def c(p, q, w):
        return -p * q / lam

    @fem.BilinearForm
    def mass(u, v, w):
        return rho * dot(u, v)

    @fem.LinearForm
    def grav(v, w):
        return -rho * g * v[1]

    B = b.assemble(bp, bu)
    K = sp.bmat([[a.assemble(bu), B], [B.T, c.assemble(bp)]]).tocsr()
    M = sp.block_diag([mass.assemble(bu), sp.csr_matrix((bp.N, bp.N))]).tocsr()
    f = np.concatenate([grav.assemble(bu), np.zeros(bp.N)])
    clamp = bu.get_dofs(lambda x: np.isclose(x[0], 0.0)).all()
    free = np.setdiff1d(np.arange(bu.N + bp.N), clamp)
    K, M, f = K[free][:, free], M[free][:, free], f[free]
    Kg = geo * M
    Kt = K + Kg
    system = MechanicalSystem(mass=M, dynamic=free < bu.N, residual=lambda x: Kt @ x - f,
                              tangent=lambda x: (K, Kg), force_scale=1.0)
    return system, K, Kg


def dense_modes(system, Kmat, Kgeo, k=2):
    """Dense eigenpairs of the pressure-condensed problem (independent truth)."""
    d = system.dynamic
    a = ~d
    K = (Kmat + Kgeo).toarray()
    Km = Kmat.toarray()

    def schur(A):
        return A[np.ix_(d, d)] - A[np.ix_(d, a)] @ np.linalg.solve(A[np.ix_(a, a)], A[np.ix_(a, d)])

    Mdd = system.mass.toarray()[np.ix_(d, d)]
    lam, V = sl.eigh(schur(K), Mdd, subset_by_index=[0, k - 1])
    Ks = schur(Km)
    share = np.array([V[:, i] @ Ks @ V[:, i] / lam[i] for i in range(k)])  # V M-normalised
    return np.sqrt(lam), share, V


def start_in_mode(system, Kmat, Kgeo, V, i=0, amp=1e-3):
    """Full initial vector of mode i (pressure from the constraint rows)."""
    d = system.dynamic
    a = ~d
    x = np.zeros(system.n)
    x[d] = amp * V[:, i] / np.abs(V[:, i]).max()
    K = (Kmat + Kgeo).tocsr()
    x[a] = -sp.linalg.spsolve(K[a][:, a].tocsc(), K[a][:, d] @ x[d])
    return x


def fit_damped_modes(t, y, omegas):
    """Damped modes + offset, ``c + sum_k exp(-s_k t)(a_k cos wd_k t + b_k sin wd_k t)``.

    Variable projection: for given (s_k, wd_k) the amplitudes and offset are
    the unique linear least-squares solution, so only the decay rates and
    frequencies are iterated, each bounded to its model mode's main lobe
    (wd_k within +-20 % of the model's omega_k, which is also the start;
    |s_k| <= 0.3 omega_k -- growth allowed, so an undamped decay is not pinned
    to a bound -- started undamped). Returns (sigma (k,), wd (k,),
    amplitude (k,)) in the units of t and y.
    """
    w = np.atleast_1d(np.asarray(omegas, dtype=float))

    def basis(p):
        s, wd = p[0::2], p[1::2]
        cols = [np.ones_like(t)]
        for sk, wk in zip(s, wd):
            e = np.exp(-sk * t)
            cols += [e * np.cos(wk * t), e * np.sin(wk * t)]
        return np.column_stack(cols)

    def resid(p):
        B = basis(p)
        return B @ np.linalg.lstsq(B, y, rcond=None)[0] - y

    p0 = np.ravel(np.column_stack([0.0 * w, w]))
    lo = np.ravel(np.column_stack([-0.3 * w, 0.8 * w]))
    hi = np.ravel(np.column_stack([0.3 * w, 1.2 * w]))
    p = least_squares(resid, p0, bounds=(lo, hi), x_scale=np.repeat(w, 2), xtol=1e-12,
                      ftol=1e-12).x
    c = np.linalg.lstsq(basis(p), y, rcond=None)[0]
    return p[0::2], p[1::2], np.hypot(c[1::2], c[2::2])


def fit_damped(t, y, w0):
    """One damped mode + offset (see :func:`fit_damped_modes`); returns (sigma, wd)."""
    s, wd, _ = fit_damped_modes(t, y, [w0])
    return s[0], wd[0]


@pytest.fixture(scope="module")
def mixed():
    system, Km, Kg = linear_mixed_strip(geo=200.0, nx=10)
    w, s, V = dense_modes(system, Km, Kg)
    return system, Km, Kg, w, s, V


# ---------------------------------------------------------------- integrator
def test_undamped_frequency_is_trapezoidal_rule(mixed):
    """rho_inf = 1 is the trapezoidal rule: discrete frequency 2/dt atan(w dt / 2), no decay."""
    system, Km, Kg, w, s, V = mixed
    x0 = start_in_mode(system, Km, Kg, V)
    tip = int(np.argmax(np.abs(x0) * system.dynamic))   # a displacement dof
    T = 2 * np.pi / w[0]
    dt = T / 20
    res = integrate(system, x0, dt_s=dt, n_steps=200, observe=lambda x: x[tip])
    sigma, wd = fit_damped(res.t_s, res.observed, w[0])
    assert wd == pytest.approx(2 / dt * np.arctan(w[0] * dt / 2), rel=2e-4)
    assert abs(sigma) < 1e-4 * w[0]                # zeta < 1e-4 (fit resolution)
    assert res.newton_iterations.max() <= 2          # linear: exact Jacobian


def test_numerical_dissipation_only_when_asked(mixed):
    system, Km, Kg, w, s, V = mixed
    x0 = start_in_mode(system, Km, Kg, V, i=1)
    tip = int(np.argmax(np.abs(x0) * system.dynamic))   # a displacement dof
    dt = 2 * np.pi / w[1] / 4                     # coarse for mode 2: rho_inf acts
    amp = {}
    for rho in (1.0, 0.5):
        res = integrate(system, x0, dt_s=dt, n_steps=120, observe=lambda x: x[tip],
                        scheme=GeneralizedAlpha(rho))
        amp[rho] = np.abs(res.observed[-40:]).max() / abs(x0[tip])
    assert amp[1.0] == pytest.approx(1.0, abs=0.02)
    assert amp[0.5] < 0.5


def _predicted_zeta(damping, w, s):
    """Independent single-mode truth: roots of each model's characteristic polynomial.

    x ~ exp(i lam t); zeta = Im(lam) / |lam| of the oscillatory root.
    """
    w2 = w * w
    if isinstance(damping, Rayleigh):
        c = damping.alpha + damping.beta * s * w2          # -lam^2 + i c lam + w2 = 0
        roots = np.roots([-1, 1j * c, w2])
    elif isinstance(damping, KelvinVoigt):
        roots = np.roots([-1, 1j * damping.tau * s * w2, w2])
    else:
        (g, tau), = damping.branches
        # (-lam^2 + w2)(1 + i lam tau) + s w2 g i lam tau = 0
        roots = np.roots([-1j * tau, -1, 1j * tau * w2 * (1 + s * g), w2])
    osc = roots[np.abs(roots.real) > 0.5 * w]
    lam = osc[np.argmax(osc.real)]
    return lam.imag / abs(lam)


@pytest.mark.parametrize("damping", [Rayleigh(0.5, 0.0), Rayleigh(0.0, 0.004),
                                     Rayleigh(0.5, 0.002), KelvinVoigt(0.004),
                                     Maxwell(((0.3, 0.01),)), Maxwell(((0.5, 0.02),))],
                         ids=["alpha", "beta", "alpha+beta", "kelvin-voigt", "maxwell",
                              "maxwell-slow"])
def test_decay_matches_modal_damping(mixed, damping):
    """Measured zeta of a mode-1 decay vs its single-mode prediction (share < 1)."""
    system, Km, Kg, w, s, V = mixed
    assert 0.3 < s[0] < 0.8                             # geometric stiffness matters
    x0 = start_in_mode(system, Km, Kg, V)
    tip = int(np.argmax(np.abs(x0) * system.dynamic))   # a displacement dof
    dt = 2 * np.pi / w[0] / 60
    res = integrate(system, x0, dt_s=dt, n_steps=300, damping=damping,
                    observe=lambda x: x[tip])
    sigma, wd = fit_damped(res.t_s, res.observed, w[0])
    zeta = sigma / np.hypot(sigma, wd)
    tol = 0.02 if isinstance(damping, Rayleigh) else 0.03
    assert zeta == pytest.approx(_predicted_zeta(damping, w[0], s[0]), rel=tol)
    assert res.newton_iterations.max() <= 2


def test_bad_input():
    system, _, _ = linear_mixed_strip(nx=4)
    with pytest.raises(InputError):
        integrate(system, np.zeros(system.n), dt_s=-1.0, n_steps=3)
    with pytest.raises(InputError):
        GeneralizedAlpha(1.5)


def test_nonconvergence_is_one_line():
    """A residual that cannot be satisfied -> ConvergenceError, one line."""
    M = sp.identity(1, format="csr")
    system = MechanicalSystem(M, np.array([True]), residual=lambda x: np.array([1.0 + x[0] ** 2]),
                              tangent=lambda x: (sp.csr_matrix([[2 * x[0] + 1e-3]]),
                                                 sp.csr_matrix((1, 1))))
    with pytest.raises(ConvergenceError) as exc:
        integrate(system, np.zeros(1), dt_s=1e3, n_steps=2, max_iter=5)
    assert "\n" not in str(exc.value)


# ---------------------------------------------------------------- modal damping predictions
@pytest.mark.parametrize("damping", [Rayleigh(0.3, 0.002), KelvinVoigt(0.0064),
                                     Maxwell(((0.5, 0.01),)), Maxwell(((1.0, 0.004),))])
def test_modal_damping_ratio_matches_characteristic_roots(damping):
    """Vectorised predictions vs numpy roots of each single-mode polynomial."""
    from matcal.solid.damping import modal_damping_ratio
    w = np.array([5.0, 15.0, 60.0, 150.0])
    s = np.array([0.3, 0.7, 0.9, 1.0])
    got = modal_damping_ratio(damping, w, s)
    want = [_predicted_zeta(damping, wi, si) for wi, si in zip(w, s)]
    np.testing.assert_allclose(got, want, rtol=1e-9)
    assert modal_damping_ratio(None, w, s).tolist() == [0.0] * 4


def test_damping_parameters_validated():
    from matcal.solid.damping import parse_maxwell
    for bad in (lambda: Rayleigh(-1.0, 0.0), lambda: KelvinVoigt(float("nan")),
                lambda: Maxwell(()), lambda: Maxwell(((0.5, 0.0),)),
                lambda: parse_maxwell(["0.5"])):
        with pytest.raises(InputError):
            bad()
    assert parse_maxwell(["0.5:0.01", "2:0.1"]) == Maxwell(((0.5, 0.01), (2.0, 0.1)))


# ---------------------------------------------------------------- the nonlinear strip
def fit_two_modes(t, y, w1, w2):
    """Two damped modes + offset (see :func:`fit_damped_modes`); returns (zeta_1, wd_1)."""
    s, wd, _ = fit_damped_modes(t, y, [w1, w2])
    return s[0] / np.hypot(s[0], wd[0]), wd[0]


@pytest.fixture(scope="module")
def strip95():
    from matcal.solid import StripModel
    from matcal.solid.modal import modal_analysis
    from matcal.specimen import load_specimen
    from conftest import SPECIMENS
    model = StripModel.from_specimen(load_specimen(SPECIMENS / "moldstar30_decay95.toml"))
    return model, modal_analysis(model, 1.0e6, 3)


def _strip_decay_zeta(strip95, damping, duration_s):
    from matcal.solid.transient import simulate_decay
    model, modes = strip95
    dec = simulate_decay(model, 1.0e6, damping, release_mm=10.0, duration_s=duration_s)
    # lab frame: released at +10 mm lateral from the (0, -L) rest position
    assert dec.tip_mm[0, 0] == pytest.approx(dec.static.tip_mm[0] + 10.0, abs=1e-3)
    assert dec.tip_mm[0, 1] < -0.98 * model.strip.length_m * 1e3
    zeta, wd = fit_two_modes(dec.t_s, dec.tip_mm[:, 0], modes.omega[0], modes.omega[1])
    return zeta, wd, modes


def test_strip_decay_rayleigh(strip95):
    """Large-deformation hanging strip: zeta = alpha/(2w) + beta w_mat^2/(2w) within 2 %."""
    alpha, beta = 0.5, 0.01
    zeta, wd, modes = _strip_decay_zeta(strip95, Rayleigh(alpha, beta), 1.0)
    w, s = modes.omega[0], modes.material_share[0]
    assert zeta == pytest.approx(alpha / (2 * w) + beta * s * w ** 2 / (2 * w), rel=0.02)
    assert wd / w == pytest.approx(np.sqrt(1 - zeta ** 2), rel=0.005)  # T/60 steps


@pytest.mark.slow
@pytest.mark.parametrize("damping", [KelvinVoigt(0.0064), Maxwell(((0.5, 0.01),))],
                         ids=["kelvin-voigt", "maxwell"])
def test_strip_decay_viscoelastic(strip95, damping):
    """KV / Maxwell strip decays vs their complex-modulus single-mode root within 3 %."""
    zeta, wd, modes = _strip_decay_zeta(strip95, damping, 1.3)
    pred = _predicted_zeta(damping, modes.omega[0], modes.material_share[0])
    assert zeta == pytest.approx(pred, rel=0.03)


@pytest.mark.slow
def test_turek_hron_csm3():
    """CSM3: SVK flag 0.35 x 0.02 m, rho 1000, nu 0.4, mu 0.5 MPa, g = 2, from rest.

    Reference (Turek & Hron 2006): ux = -14.305e-3 +- 14.305e-3 m,
    uy = -63.607e-3 +- 65.160e-3 m, f = 1.0995 Hz; mean, amplitude and
    frequency within 2 %.
    """
    from matcal.solid import StripModel
    from matcal.solid.transient import integrate, strip_system

    nu, mu = 0.4, 0.5e6
    E = 2 * mu * (1 + nu)
    model = StripModel.from_dimensions(0.35, 0.02, nu=nu, density_kg_m3=1000.0,
                                       material="svk", formulation="mixed", nx=40, ny=4)
    system = strip_system(model, E, gravity=2.0)
    T = 1 / 1.0995
    dt = T / 100
    res = integrate(system, np.zeros(system.n), dt_s=dt, n_steps=int(np.ceil(5.0 / dt)),
                    observe=lambda x: x[np.searchsorted(model.free_dofs, model.tip_dofs)],
                    scheme=GeneralizedAlpha(1.0))
    t, ux, uy = res.t_s, res.observed[:, 0], res.observed[:, 1]
    late = t > 2.0 * T                      # after the first periods
    for u, mean, amp in ((ux, -14.305e-3, 14.305e-3), (uy, -63.607e-3, 65.160e-3)):
        lo, hi = u[late].min(), u[late].max()
        assert (hi + lo) / 2 == pytest.approx(mean, rel=0.02)
        assert (hi - lo) / 2 == pytest.approx(amp, rel=0.02)
    # frequency from the uy zero crossings of (uy - mean)
    z = uy[late] - (uy[late].max() + uy[late].min()) / 2
    tl = t[late]
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    tc = tl[up] - z[up] * (tl[up + 1] - tl[up]) / (z[up + 1] - z[up])
    assert 1 / np.mean(np.diff(tc)) == pytest.approx(1.0995, rel=0.02)


def test_decay_records_centerlines(strip95):
    from matcal.solid.transient import simulate_decay
    model, modes = strip95
    dec = simulate_decay(model, 1.0e6, Rayleigh(0.2, 0.001), release_mm=-4.0,
                         duration_s=0.02, dt_s=0.005, centerline_every=2)
    assert dec.t_s.shape == (5,) and dec.tip_mm.shape == (5, 2)
    assert dec.centerlines_mm.shape == (3, len(model.s_mm), 2)
    np.testing.assert_allclose(dec.centerline_t_s, [0.0, 0.01, 0.02])
    np.testing.assert_allclose(dec.centerlines_mm[:, -1], dec.tip_mm[::2], atol=1e-9)
    assert dec.tip_mm[0, 0] == pytest.approx(dec.static.tip_mm[0] - 4.0, abs=1e-3)
    assert dec.pull_N < 0


def test_sag_strip_is_pulled_vertically(sag_specimen):
    """A sag cantilever is released from a vertical tip offset (lab y)."""
    from matcal.solid import StripModel
    from matcal.solid.transient import simulate_decay
    model = StripModel.from_specimen(sag_specimen)
    dec = simulate_decay(model, 1.0e6, Rayleigh(0.5, 0.002), release_mm=3.0,
                         duration_s=0.02, dt_s=0.005)
    assert dec.tip_mm[0, 1] == pytest.approx(dec.static.tip_mm[1] + 3.0, abs=1e-3)
    assert dec.pull_N > 0
    assert dec.tip_mm[-1, 1] < dec.tip_mm[0, 1]          # falls back after release


def test_kelvin_voigt_operator_is_the_stress_rate_form(strip95):
    """tau S v == int tau dS_e/dt : delta E dV on the strip (S_e rate by central differences)."""
    import scipy.sparse.linalg as spla
    from matcal.solid import solve_static
    from matcal.solid.damping import MaterialRate
    from matcal.solid.transient import strip_system
    model, modes = strip95
    E, tau = 1.0e6, 0.0064
    st = solve_static(model, E, tip_load_N=(0.004, 0.0))
    system = strip_system(model, E)
    f = model.free_dofs
    x = st.state.x[f]
    d = system.dynamic
    Km, _ = system.tangent(x)
    v = modes.vectors[0][f][d] * 1e-2 + modes.vectors[1][f][d] * 3e-3     # a velocity, m/s
    Km = Km.tocsr()
    pdot = -spla.spsolve(Km[~d][:, ~d].tocsc(), Km[~d][:, d] @ v)        # constraint rate
    rate = np.zeros(system.n)
    rate[d], rate[~d] = v, pdot
    eps = 1e-6
    Sdot = (system.elastic_stress(x + eps * rate) - system.elastic_stress(x - eps * rate)) / (2 * eps)
    stress_level = system.stress_force(x, tau * Sdot)[d]
    operator = tau * (MaterialRate(Km, d) @ v)
    assert np.linalg.norm(stress_level - operator) < 1e-6 * np.linalg.norm(operator)


# ---------------------------------------------------------------- modal release
@pytest.fixture(scope="module")
def ecoflex63():
    """The soft, prestress-dominated Ecoflex strip (63 mm free, E = 72 kPa) and its modes."""
    from matcal.solid import StripModel
    from matcal.solid.modal import modal_analysis
    from matcal.specimen import load_specimen
    from conftest import SPECIMENS
    model = StripModel.from_specimen(load_specimen(SPECIMENS / "ecoflex30_decay63.toml"))
    return model, modal_analysis(model, 72e3, 3)


@pytest.mark.parametrize("mode", [0, 1])
def test_modal_pull_is_the_mode_shape(ecoflex63, mode):
    """Small release_mode pull: the released mid-line is static + a * phi_k (linear limit)."""
    from matcal.solid.transient import simulate_decay
    model, modes = ecoflex63
    a = 0.05                     # mm: the second-order tip rise ~ a^2 stays < 1 % of a
    dec = simulate_decay(model, 72e3, KelvinVoigt(0.002), release_mm=a, duration_s=1e-3,
                         dt_s=1e-3, centerline_every=1, release_mode=mode)
    assert dec.tip_mm[0, 0] == pytest.approx(dec.static.tip_mm[0] + a, abs=1e-4)
    moved = dec.centerlines_mm[0] - dec.static.centerline_mm        # (n, 2) mm
    shape = modes.shapes_mm[mode] * a / modes.shapes_mm[mode][-1, 0]
    assert np.abs(moved - shape).max() < 0.01 * a
    if mode == 0:                # mode 2's inertia load has a near-zero lateral resultant
        assert dec.pull_N > 0


def modal_coordinates(dec, modes):
    """Modal coordinates of a decay's mid-line motion, (nc, k) ndarray, mm.

    The displacement from the gravity equilibrium, d(s, t), is projected on the
    model's mid-line mode shapes phi_k(s) with the strip's line mass (uniform
    rho A ds: the mass inner product of a slender strip): q = G^-1 b with
    G_jk = int phi_j . phi_k ds and b_k = int phi_k . d ds. Linear and unique
    (G is well conditioned: the modes are mass-orthogonal).

    Returns
    -------
    q : (nc, k) ndarray, mm per mm of shape (shapes_mm are 1 mm at their largest)
    off : float, largest off-diagonal of G normalised by its diagonal
    """
    from scipy.integrate import trapezoid
    phi, s = modes.shapes_mm, dec.s_mm                       # (k, n, 2), (n,)
    d = dec.centerlines_mm - dec.static.centerline_mm        # (nc, n, 2)
    G = trapezoid(np.einsum("jnc,knc->jkn", phi, phi), s, axis=-1)
    b = trapezoid(np.einsum("tnc,knc->tkn", d, phi), s, axis=-1)
    dg = np.sqrt(np.diag(G))
    off = np.abs(G / np.outer(dg, dg) - np.eye(len(G))).max()
    return np.linalg.solve(G, b.T).T, off


def test_modal_release_excites_one_mode_tip_pull_two(ecoflex63):
    """An 8 mm tip pull of the hanging Ecoflex strip leaves >5 % of the tip swing in mode 2
    (measured 15 %); the inertia-shaped (mode 1) pull < 1 % (measured 0.3 %). Mode amplitudes
    are the largest modal coordinates over the run (mass projection on 3 mode shapes) times
    each shape's lateral tip value."""
    from matcal.solid.transient import simulate_decay
    model, modes = ecoflex63
    kv = KelvinVoigt(0.002)
    tip = modes.shapes_mm[:, -1, 0]
    ratio = {}
    for rm in (None, 0):
        dec = simulate_decay(model, 72e3, kv, release_mm=8.0, duration_s=2.5 * modes.periods_s[0],
                             steps_per_period=32, release_mode=rm, centerline_every=1)
        q, off = modal_coordinates(dec, modes)
        assert off < 0.01                                    # mid-line shapes ~ orthogonal
        assert (q[0] * tip).sum() == pytest.approx(8.0, rel=0.03)  # 3 modes hold the pull
        a = np.abs(q * tip).max(axis=0)
        ratio[rm] = a[1] / a[0]
    assert ratio[None] > 0.05
    assert ratio[0] < 0.01


def test_release_mode_validated(ecoflex63):
    from matcal.solid.transient import simulate_decay
    model, _ = ecoflex63
    with pytest.raises(InputError, match="release_mode"):
        simulate_decay(model, 72e3, None, release_mm=1.0, duration_s=0.01, release_mode=-1)


def test_undamped_soft_tip_pull_runs_with_step_halving(ecoflex63):
    """No damping, 8 mm tip pull of the Ecoflex strip, 32 steps/period (default scheme): Newton
    fails in a step near t = 1.1 T (its predictor is far off with the higher modes excited);
    halving that step completes the run, and the swing carries on (rho_inf = 0.9 only damps the
    highest modes)."""
    from matcal.solid.transient import simulate_decay
    model, modes = ecoflex63
    T = modes.periods_s[0]
    dec = simulate_decay(model, 72e3, None, release_mm=8.0, duration_s=1.5 * T,
                         steps_per_period=32)
    assert dec.step_cuts >= 1
    assert len(dec.t_s) == 49 and dec.t_s[-1] == pytest.approx(48 * dec.dt_s)
    x = dec.tip_mm[:, 0] - dec.static.tip_mm[0]
    assert np.abs(x).max() < 8.0 * 1.05
    assert np.abs(x[dec.t_s > T]).max() > 0.7 * 8.0


def test_second_mode_release_decays_at_its_modal_zeta(ecoflex63):
    """release_mode=1: a one-mode decay at mode 2's frequency and Kelvin-Voigt zeta (complex
    single-mode root), time step per mode-2 period."""
    from matcal.fit.trace import analyse_trace
    from matcal.solid.transient import simulate_decay
    model, modes = ecoflex63
    kv = KelvinVoigt(0.002)
    T2 = modes.periods_s[1]
    dec = simulate_decay(model, 72e3, kv, release_mm=1.0, duration_s=5 * T2,
                         steps_per_period=32, release_mode=1)
    assert dec.dt_s == pytest.approx(T2 / 32)
    an = analyse_trace(dec.t_s, dec.tip_mm[:, 0], unit="mm")
    pred = _predicted_zeta(kv, modes.omega[1], modes.material_share[1])
    assert an.damping_ratio == pytest.approx(pred, rel=0.03)
    assert an.natural_frequency_hz == pytest.approx(modes.frequencies_hz[1], rel=0.005)
