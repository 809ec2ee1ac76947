"""fit.modulus / fit.geometry: E from sag centerlines with known truth.

The truth shapes come from :func:`truth_sag`, an independent boundary-value
solve (scipy ``solve_bvp``, moment/force formulation, SI units) of the heavy
elastica, with the effects the diagnosis knows (gravity tilt, compliant clamp,
initial curvature) and one it does not (a thickness taper). The library's
rod model is a shooting solve of a different formulation, so agreement is a
check, not a tautology. Other test modules import these helpers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from conftest import make_specimen
from matcal.fit.geometry import elastica_sag, project_to_curve
from matcal.fit.modulus import Centerline, SagProblem, fit_modulus


# ------------------------------------------------------------------ truth helpers
def truth_sag(spec, E, *, gravity_tilt=0.0, clamp_k=None, kappa0_per_mm=0.0, taper=0.0,
              n=401, g=9.81):
    """Heavy cantilever elastica by collocation; returns (s_mm, xy_mm).

    clamp_k : rotational clamp stiffness per width, N*m/rad/m (None: rigid).
    taper : thickness h(s) = h0 (1 - taper * s / L) (out-of-vocabulary effect).
    """
    from scipy.integrate import solve_bvp

    L = spec.geometry.free_length_m
    h0 = spec.geometry.thickness_m
    rho = spec.material.density_kg_m3
    Ep = E * spec.effective_modulus_factor
    gv = np.array([math.sin(gravity_tilt), -math.cos(gravity_tilt)])
    k0 = kappa0_per_mm * 1e3

    def h(s):
        return h0 * (1.0 - taper * s / L)

    def f(s, y):
        th, M, Fx, Fy = y[0], y[1], y[2], y[3]
        EI = Ep * h(s) ** 3 / 12.0
        q = rho * g * h(s)
        return np.vstack([M / EI + k0, -(np.cos(th) * Fy - np.sin(th) * Fx),
                          -q * gv[0] * np.ones_like(s), -q * gv[1] * np.ones_like(s),
                          np.cos(th), np.sin(th)])

    def bc(ya, yb):
        root = ya[0] - (ya[1] / clamp_k if clamp_k else 0.0)
        return np.array([root, ya[4], ya[5], yb[1], yb[2], yb[3]])

    s = np.linspace(0, L, 300)
    y = np.zeros((6, s.size))
    y[4] = s
    # continuation in gravity from a light strip to the real one
    sol = None
    for frac in (0.05, 0.2, 0.5, 1.0):
        g_now = g * frac

        def fg(s_, y_, g_now=g_now):
            out = f(s_, y_)
            out[1:4] = out[1:4]
            out[2:4] *= g_now / g
            return out
        sol = solve_bvp(fg, bc, s, y, tol=1e-7, max_nodes=400000)
        assert sol.success, sol.message
        s, y = sol.x, sol.y
    ss = np.linspace(0, L, n)
    yy = sol.sol(ss)
    return ss * 1e3, np.stack([yy[4], yy[5]], axis=1) * 1e3


@dataclass(frozen=True)
class Meas:
    s_mm: np.ndarray
    centerline_mm: np.ndarray
    confidence: np.ndarray
    t_s: float | None = None
    scale_rel_std: float = 0.0


def measure(s, xy, *, noise=0.0, seed=0, scale=1.0, every=1, offset=(0.0, 0.0), t_s=None,
            scale_rel_std=0.0):
    """Points of a truth curve as a 'measurement': subsampled, scaled, offset, noisy."""
    rng = np.random.default_rng(seed)
    idx = np.unique(np.r_[np.arange(0, len(s), every), len(s) - 1])   # keep root and tip
    s, xy = s[idx], xy[idx] * scale + np.asarray(offset)
    xy = xy + rng.normal(0.0, noise, xy.shape) if noise else xy
    return Meas(s, xy, np.ones(len(s)), t_s, scale_rel_std)


@pytest.fixture(scope="module")
def spec():
    return make_specimen("sag")


# ------------------------------------------------------------------ geometry
def test_rod_matches_independent_bvp(spec):
    s, xy = truth_sag(spec, 1.0e6)
    rod = elastica_sag(spec, 1.0e6, n=401)
    assert np.max(np.abs(rod.centerline_mm - xy)) < 1e-3


def test_rod_peirce_chord_angle(spec):
    """wL^3/EI = 8 (overhang = 2 bending lengths) gives a 41.5 deg chord (Peirce)."""
    E = 1e6 * spec.heavy_elastica_number(1e6) / 8.0
    tip = elastica_sag(spec, E).centerline_mm[-1]
    assert math.degrees(math.atan2(-tip[1], tip[0])) == pytest.approx(41.5, abs=0.1)


def test_normal_distance_and_derivative():
    t = np.linspace(0, 1, 50)
    curve = np.stack([t * 10, np.sin(t)], axis=1)
    pts = curve[5:45:3] + np.array([0.0, 0.1])
    pr = project_to_curve(pts, curve)
    # a vertical offset of 0.1 is a normal distance of 0.1*cos(slope)
    slope = np.arctan(np.cos(t[5:45:3]) / 10)
    assert np.allclose(pr.distance, 0.1 * np.cos(slope), atol=2e-4)
    # derivative wrt a translation of the curve matches a difference quotient
    h = 1e-6
    d2 = project_to_curve(pts, curve + [0, h]).distance
    assert np.allclose((d2 - pr.distance) / h, pr.derivative(np.tile([0.0, 1.0], (50, 1))),
                       atol=1e-5)
    # a point beyond the end: Euclidean distance to the end point
    far = project_to_curve(np.array([[11.0, np.sin(1.0)]]), curve)
    assert abs(far.distance[0]) == pytest.approx(1.0, abs=1e-9)


# ------------------------------------------------------------------ fits
@pytest.mark.parametrize("E_true", [0.6e6, 1.0e6, 3.0e6])
def test_clean_recovers_E_within_1pct(spec, E_true):
    s, xy = truth_sag(spec, E_true)
    res = fit_modulus(measure(s, xy, every=2), spec, model="rod")
    assert res.value("E") == pytest.approx(E_true, rel=0.01)
    assert res.rms < 0.01


def test_noise_offset_scale_within_2pct_and_budget(spec):
    s, xy = truth_sag(spec, 1.0e6)
    m = measure(s, xy, noise=0.08, seed=3, offset=(0.3, -0.2), scale_rel_std=0.002)
    res = fit_modulus(m, spec, model="rod")
    assert res.value("E") == pytest.approx(1.0e6, rel=0.02)
    assert res.value("offset_x_mm") == pytest.approx(0.3, abs=0.1)
    b = {k: t.share for k, t in res.budget["E"].items()}
    assert set(b) >= {"statistical", "thickness", "density", "scale"}
    assert sum(b.values()) == pytest.approx(1.0, rel=1e-6)
    # thickness 0.05/2.1 mm -> 4.8 % on E: it dominates the budget
    assert max(b, key=b.get) == "thickness"
    assert res.budget["E"]["thickness"].stderr == pytest.approx(2 * 0.05 / 2.1 * res.value("E"),
                                                                rel=1e-9)
    lo, hi = res.params["E"].ci95
    assert lo < 1.0e6 < hi


def test_thickness_invariance_holds_in_the_model(spec):
    """d lnE / d lnh = -2 (used for the budget): shape at (E, h) equals shape at (E(h/h')^2, h')."""
    a = elastica_sag(spec, 1e6).centerline_mm
    s2 = spec.replace(geometry={"thickness_mm": 2.2})
    b = elastica_sag(s2, 1e6 * (2.1 / 2.2) ** 2).centerline_mm
    assert np.max(np.abs(a - b)) < 1e-6


def test_joint_frames_and_jacobian(spec):
    s, xy = truth_sag(spec, 1.0e6)
    ms = [measure(s, xy, noise=0.05, seed=k, every=3) for k in range(3)]
    prob = SagProblem(ms, spec, model="rod")
    names, x0, _, _ = prob.layout(())
    x0[0] = math.log(0.9e6)
    r, J, _ = prob.residual_jacobian(x0, names)
    for i in range(len(names)):
        h = 1e-5
        xp = x0.copy()
        xp[i] += h
        r2 = prob.residual_jacobian(xp, names)[0]
        assert np.allclose((r2 - r) / h, J[:, i], atol=2e-3 * np.abs(J[:, i]).max() + 1e-6)
    fit = prob.fit()
    assert fit.n_points == sum(len(m.s_mm) for m in ms)
    assert fit.E == pytest.approx(1.0e6, rel=0.01)


def test_identifiability_warns_for_soft_long_strip():
    soft = make_specimen("sag", geometry={"thickness_mm": 1.0, "length_mm": 200.0,
                                          "clamp_mm": 10.0, "thickness_tol_mm": 0.02},
                         material={"density_kg_m3": 1070.0})
    E = 100e3          # wL^3/EI ~ 6600: beyond the collocation truth; the rod (checked above) is used
    rod = elastica_sag(soft, E, n=401)
    s, xy = rod.s_mm, rod.centerline_mm
    res = fit_modulus(measure(s, xy, noise=0.3, seed=1, every=4), soft, model="rod")
    stiff_s, stiff_xy = truth_sag(make_specimen("sag"), 1e6)
    ok = fit_modulus(measure(stiff_s, stiff_xy, noise=0.3, seed=1, every=4), make_specimen("sag"),
                     model="rod")
    rel_soft = res.budget["E"]["statistical"].stderr / res.value("E")
    rel_ok = ok.budget["E"]["statistical"].stderr / ok.value("E")
    assert rel_soft > 3 * rel_ok
    assert any("wL^3/EI" in w for w in res.warnings)
    assert not any("barely determined by the shape" in w for w in ok.warnings)


def test_bad_input():
    from matcal.errors import InputError, MeasurementError
    with pytest.raises(InputError):
        fit_modulus(Centerline(np.arange(6.0), np.zeros((6, 2)), np.ones(6)),
                    make_specimen("decay"), model="rod")
    with pytest.raises(MeasurementError):
        fit_modulus(Centerline(np.arange(3.0), np.zeros((3, 2)), np.ones(3)),
                    make_specimen("sag"), model="rod")


# ------------------------------------------------------------------ coverage (slow)
def _ar1(rng, n, rho, sigma):
    e = rng.normal(0, sigma * math.sqrt(1 - rho * rho), (n, 2))
    out = np.zeros((n, 2))
    out[0] = rng.normal(0, sigma, 2)
    for i in range(1, n):
        out[i] = rho * out[i - 1] + e[i]
    return out


@pytest.mark.slow
@pytest.mark.parametrize("rho", [0.0, 0.6])
def test_ci95_coverage_over_seeds(rho):
    """Statistical ci95 (no tolerances) covers the truth in >= 90 % of 30 noise seeds,
    for white noise and for AR(1)-correlated noise along the strip (lag-1 rho)."""
    spec = make_specimen("sag", geometry={"thickness_tol_mm": 0.0})
    s, xy = truth_sag(spec, 1.0e6)
    idx = np.arange(0, len(s), 2)
    hits = 0
    for seed in range(30):
        rng = np.random.default_rng(100 + seed)
        pts = xy[idx] + _ar1(rng, len(idx), rho, 0.1)
        res = fit_modulus(Centerline(s[idx], pts, np.ones(len(idx))), spec, model="rod",
                          density_rel_std=0.0)
        lo, hi = res.params["E"].ci95
        hits += lo <= 1.0e6 <= hi
    assert hits >= 27, hits


def test_hermite_shapes_match_exact_solves(spec):
    prob = SagProblem([measure(*truth_sag(spec, 1e6), every=4)], spec, model="rod")
    for E in (0.93e6, 1.0e6, 1.037e6):
        h = prob._solve_hermite(E, 0.0, 0.0)
        ex = prob.forward.solve(E)
        assert np.max(np.abs(h.centerline_mm - ex.centerline_mm)) < 1e-6
        assert np.max(np.abs(h.dcenterline_dE - ex.dcenterline_dE)) < 1e-3 * np.abs(
            ex.dcenterline_dE).max()


def test_thickness_invariance_in_the_solid(spec):
    """The continuum model keeps E h^2 invariance to << a 1 % E change (budget's -2 holds)."""
    from matcal.solid import StripModel, solve_static
    a = solve_static(StripModel.from_specimen(spec), 1e6)
    b = solve_static(StripModel.from_specimen(spec.replace(geometry={"thickness_mm": 2.2})),
                     1e6 * (2.1 / 2.2) ** 2)
    c = solve_static(StripModel.from_specimen(spec), 1.01e6)
    rms = lambda p, q: float(np.sqrt(np.mean(project_to_curve(p, q).distance ** 2)))  # noqa
    assert rms(b.centerline_mm, a.centerline_mm) < 0.1 * rms(c.centerline_mm, a.centerline_mm)


def test_origin_point_is_not_a_measurement(spec):
    """A first point exactly at (0, 0) defines the frame: it is dropped, and a clamp-edge
    error (all points shifted) goes into the offset, not into E."""
    from matcal.fit.modulus import as_centerline
    s, xy = truth_sag(spec, 1.0e6)
    m = measure(s, xy, every=2, offset=(0.4, -0.3))
    xy2 = m.centerline_mm.copy()
    xy2[0] = 0.0                                 # the frame origin, as the video reports it
    c = as_centerline(Meas(m.s_mm, xy2, m.confidence))
    assert len(c.s_mm) == len(m.s_mm) - 1
    res = fit_modulus(c, spec, model="rod")
    assert res.value("E") == pytest.approx(1.0e6, rel=0.002)
    assert res.value("offset_x_mm") == pytest.approx(0.4, abs=0.02)
    assert res.value("offset_y_mm") == pytest.approx(-0.3, abs=0.02)


def test_end_weight_scales_only_the_end_terms(spec):
    s, xy = truth_sag(spec, 1.0e6)
    m = measure(s, xy, noise=0.05, seed=8, every=4)
    a = SagProblem(m, spec, model="rod")
    b = SagProblem(m, spec, model="rod", end_weight=0.1)
    names, x0, _, _ = a.layout(())
    x0[0] = math.log(0.95e6)
    ra, rb = a.residual_jacobian(x0, names)[0], b.residual_jacobian(x0, names)[0]
    n = len(m.s_mm)
    assert np.allclose(ra[:n], rb[:n])
    assert np.allclose(0.1 * ra[n:], rb[n:])
