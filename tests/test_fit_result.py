"""matcal.fit.result: named least squares, covariance, budget, record form."""
from __future__ import annotations

import doctest
import math

import numpy as np
import pytest

import matcal.fit.result as result_mod
from matcal.errors import ConvergenceError, InputError
from matcal.fit.result import (FitResult, Parameter, covariance_from_jacobian,
                               input_sensitivity, least_squares_fit)


def test_doctest():
    assert doctest.testmod(result_mod).failed == 0


def _line_problem(seed=0, n=200, sigma=0.1):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2.0, n)
    y = 3.0 * t - 1.0 + sigma * rng.standard_normal(n)
    return t, y


def test_linear_fit_matches_normal_equations():
    t, y = _line_problem()
    res = least_squares_fit(lambda p: p[0] * t + p[1] - y,
                            [Parameter("a", 1.0, unit="1/s"), Parameter("b", 0.0)])
    A = np.column_stack([t, np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    r = A @ coef - y
    cov = (r @ r) / (t.size - 2) * np.linalg.inv(A.T @ A)
    assert res.value("a") == pytest.approx(coef[0], rel=1e-8)
    assert res.value("b") == pytest.approx(coef[1], abs=1e-8)
    np.testing.assert_allclose(res.covariance, cov, rtol=1e-5)
    assert res.dof == t.size - 2 and res.n_points == t.size
    assert res.rms == pytest.approx(np.sqrt(np.mean(r * r)), rel=1e-6)
    lo, hi = res.params["a"].ci95
    assert lo < res.value("a") < hi
    assert (hi - lo) / 2 == pytest.approx(1.972 * res.stderr("a"), rel=2e-3)  # t(198)


def test_ci95_coverage_over_seeds():
    """The 95 % interval should cover the truth in roughly 95 % of seeds."""
    hits = 0
    n_seeds = 200
    for seed in range(n_seeds):
        t, y = _line_problem(seed, n=30, sigma=0.3)
        res = least_squares_fit(lambda p: p[0] * t + p[1] - y,
                                [Parameter("a", 1.0), Parameter("b", 0.0)])
        lo, hi = res.params["a"].ci95
        hits += lo <= 3.0 <= hi
    assert 0.90 <= hits / n_seeds <= 0.99


def test_fixed_parameter_and_bounds():
    t, y = _line_problem()
    res = least_squares_fit(lambda p: p[0] * t + p[1] - y,
                            [Parameter("a", 1.0, min=0.0, max=2.0),
                             Parameter("b", -1.0, vary=False)])
    assert res.names == ("a",)
    assert res.value("a") == pytest.approx(2.0)
    assert any("bound" in w for w in res.warnings)
    rec = res.to_record_parameters()
    assert rec["b"]["fixed"] is True and rec["b"]["stderr"] is None


def test_record_form_and_report():
    t, y = _line_problem()
    res = least_squares_fit(lambda p: p[0] * t + p[1] - y,
                            [Parameter("E", 1.0, unit="Pa"), Parameter("b", 0.0)])
    rec = res.to_record_parameters()
    assert set(rec["E"]) >= {"value", "unit", "stderr", "ci95"}
    assert rec["E"]["unit"] == "Pa" and len(rec["E"]["ci95"]) == 2
    text = res.report()
    assert "E" in text and "correlation" in text


def test_unidentifiable_pair_is_flagged():
    """Two parameters that only enter as a sum cannot be separated."""
    t, y = _line_problem()
    res = least_squares_fit(lambda p: (p[0] + p[1]) * t - y,
                            [Parameter("alpha", 1.0), Parameter("beta", 1.0)],
                            raise_on_failure=False)
    assert not res.identifiability["alpha"].determined
    assert any("not determined" in w or "correlated" in w or "barely" in w
               for w in res.warnings)
    assert res.to_record_parameters()["alpha"].get("identified") is False


def test_barely_determined_warning():
    rng = np.random.default_rng(1)
    t = np.linspace(0, 1, 20)
    y = 0.01 * t + rng.standard_normal(20)
    res = least_squares_fit(lambda p: p[0] * t - y, [Parameter("E", 0.5)])
    assert any(w.startswith("E barely determined") for w in res.warnings)


def test_input_uncertainty_budget_against_monte_carlo():
    """Propagated input uncertainty ~ Monte-Carlo spread of refits."""
    t = np.linspace(0.1, 2.0, 100)
    h_true, sig_h = 2.0, 0.05
    y = 5.0 * t * h_true ** 3                    # model: y = a * h^3 * t

    def fit(h, yy):
        return least_squares_fit(lambda p: p[0] * h ** 3 * t - yy, [Parameter("a", 1.0)])

    base = fit(h_true, y + 1e-3 * np.random.default_rng(0).standard_normal(t.size))
    dr_dh = 3 * base.value("a") * h_true ** 2 * t
    g = input_sensitivity(base.jacobian, dr_dh)
    res = base.with_input_uncertainty("thickness", {"a": g[0]}, sig_h, "mm")
    rng = np.random.default_rng(2)
    mc = [fit(h_true + sig_h * rng.standard_normal(), y).value("a") for _ in range(300)]
    assert res.stderr("a") == pytest.approx(np.std(mc), rel=0.15)
    shares = {k: b.share for k, b in res.budget["a"].items()}
    assert shares["thickness"] > 0.99 and sum(shares.values()) == pytest.approx(1.0)


def test_covariance_rank_deficient_gives_inf():
    J = np.column_stack([np.ones(10), np.ones(10)])
    cov = covariance_from_jacobian(J, np.ones(10))
    assert np.isinf(cov).all()


def test_bad_inputs():
    with pytest.raises(InputError):
        Parameter("x", 1.0, min=2.0, max=1.0)
    with pytest.raises(InputError):
        least_squares_fit(lambda p: p, [Parameter("x", 1.0, vary=False)])
    with pytest.raises(InputError):
        least_squares_fit(lambda p: p, [Parameter("x", 1.0), Parameter("x", 2.0)])
    with pytest.raises(ConvergenceError):
        least_squares_fit(lambda p: np.array([np.nan, 1.0]) * p[0], [Parameter("x", 1.0)])


def test_frozen():
    p = Parameter("E", 1e6, unit="Pa")
    with pytest.raises(Exception):
        p.value = 2.0  # type: ignore[misc]
    assert math.isnan(p.stderr)
    assert isinstance(FitResult, type)
