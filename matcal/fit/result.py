"""Fit results shared by every matcal fit: named parameters, covariance, budget.

A fit in matcal is a least-squares problem over a few *named, bounded*
parameters (``E``, ``alpha``, ``beta``, ...). This module holds

- :class:`Parameter` -- a frozen named parameter (value, bounds, vary flag,
  unit; after a fit also ``stderr`` and ``ci95``),
- :class:`FitResult` -- fitted parameters with covariance, correlation,
  residual statistics, an uncertainty budget (statistical + propagated input
  uncertainties), identifiability figures and warnings, a text report and the
  calibration-record form of the parameters,
- :func:`least_squares_fit` -- a thin wrapper of
  :func:`scipy.optimize.least_squares` that works on named parameters and
  returns a :class:`FitResult` with the covariance from the Jacobian,
  ``cov = s^2 (J^T J)^-1`` with ``s^2 = sum(r^2) / dof``.

Propagated input uncertainty (e.g. thickness tolerance) is added with
:meth:`FitResult.with_input_uncertainty`: for an input ``q`` with standard
deviation ``sigma_q`` and sensitivities ``dp/dq`` of the fitted parameters,
the variance ``(dp/dq * sigma_q)^2`` is added to each parameter's variance
(inputs assumed independent of each other and of the measurement noise).
:func:`input_sensitivity` gives ``dp/dq = -pinv(J) dr/dq`` from the residual's
derivative with respect to the input (first-order implicit function theorem).

Example
-------
>>> import numpy as np
>>> t = np.linspace(0, 1, 50)
>>> y = 2.0 * t + 0.5
>>> res = least_squares_fit(lambda p: p[0] * t + p[1] - y,
...                         [Parameter("a", 1.0), Parameter("b", 0.0)])
>>> round(res.value("a"), 6), round(res.value("b"), 6)
(2.0, 0.5)
"""
from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

from ..errors import ConvergenceError, InputError

__all__ = ["ci95_interval", "Parameter", "BudgetTerm", "Identifiability", "FitResult",
           "least_squares_fit", "input_sensitivity", "covariance_from_jacobian",
           "BARELY_DETERMINED_REL", "STRONG_CORRELATION"]

log = logging.getLogger(__name__)

#: relative stderr above which a parameter is flagged "barely determined".
BARELY_DETERMINED_REL = 0.3
#: |correlation| above which a parameter pair is flagged "not separately determined".
STRONG_CORRELATION = 0.95


@dataclass(frozen=True)
class Parameter:
    """A named fit parameter.

    Parameters
    ----------
    name : str
        Key used in results and records (``"E"``, ``"alpha"``, ...).
    value : float
        Start value before a fit, fitted value after.
    min, max : float
        Bounds (inclusive), default unbounded.
    vary : bool
        False keeps the parameter fixed at ``value``.
    unit : str
        SI unit string for reports and records (``"Pa"``, ``"1/s"``).
    stderr : float
        One-sigma standard error after a fit (NaN before; 0 for fixed).
    ci95 : tuple of float or None
        95 % confidence interval after a fit.
    """

    name: str
    value: float
    min: float = -math.inf
    max: float = math.inf
    vary: bool = True
    unit: str = ""
    stderr: float = math.nan
    ci95: tuple[float, float] | None = None

    def __post_init__(self):
        if not self.name:
            raise InputError("a fit parameter needs a name")
        if not self.min <= self.max:
            raise InputError(f"parameter {self.name}: min {self.min} > max {self.max}")

    @property
    def relative_stderr(self) -> float:
        """stderr / |value| (inf for a zero value)."""
        v = abs(self.value)
        return self.stderr / v if v > 0 else math.inf

    def clipped(self, x: float) -> float:
        """``x`` clipped into [min, max]."""
        return float(min(max(x, self.min), self.max))


@dataclass(frozen=True)
class BudgetTerm:
    """One input's share of one parameter's uncertainty.

    ``stderr`` is the one-sigma contribution to the parameter (its unit);
    ``share`` the fraction of the parameter's total variance (0-1);
    ``kind`` is ``"statistical"`` (measurement noise through the fit) or
    ``"propagated"`` (an input's tolerance); ``input_std`` and ``input_unit``
    describe the input for propagated terms.
    """

    input: str
    stderr: float
    share: float
    kind: str = "propagated"
    input_std: float = math.nan
    input_unit: str = ""


@dataclass(frozen=True)
class Identifiability:
    """How strongly the data determine one parameter.

    ``sensitivity`` : RMS change of the residual (residual unit) for a 1 %
    change of the parameter -- compare it with the residual RMS.
    ``relative_stderr`` : total stderr / |value|.
    ``max_correlation`` : largest |correlation| with another varied
    parameter, and ``correlated_with`` its name.
    ``determined`` : False when the relative stderr (which already holds
    the effect of correlations) reaches :data:`BARELY_DETERMINED_REL`.
    """

    sensitivity: float
    relative_stderr: float
    max_correlation: float
    correlated_with: str | None
    determined: bool


@dataclass(frozen=True)
class FitResult:
    """Outcome of a least-squares fit over named parameters.

    Attributes
    ----------
    params : dict str -> Parameter
        All parameters with fitted ``value``, ``stderr`` (total: statistical
        and propagated) and ``ci95``.
    names : tuple of str
        Varied parameter names, the order of ``covariance``'s rows.
    covariance : (k, k) ndarray
        Total covariance of the varied parameters (statistical + propagated).
    residual : (n,) ndarray
        Residual at the solution, in ``residual_unit``.
    budget : dict str -> dict str -> BudgetTerm
        ``budget[param][input]``; always holds the ``"statistical"`` term.
    notes : tuple of str
        Warnings added by the caller (:meth:`with_warning`); ``warnings``
        adds the automatic flags (barely determined, correlated, at a bound).
    jacobian : (n, k) ndarray or None
        d residual / d varied parameters at the solution.
    """

    params: dict
    names: tuple
    covariance: np.ndarray
    residual: np.ndarray
    residual_unit: str = ""
    budget: dict = field(default_factory=dict)
    notes: tuple = ()
    jacobian: np.ndarray | None = None
    statistical_covariance: np.ndarray | None = None
    nfev: int = 0
    success: bool = True
    message: str = ""
    absolute_sigma: bool = False

    # ---------------------------------------------------------- statistics
    @property
    def n_points(self) -> int:
        """Number of residual entries."""
        return int(np.size(self.residual))

    @property
    def dof(self) -> int:
        """Degrees of freedom: n_points minus the number of varied parameters."""
        return self.n_points - len(self.names)

    @property
    def rms(self) -> float:
        """Root-mean-square residual (residual unit)."""
        r = np.asarray(self.residual, float)
        return float(np.sqrt(np.mean(r * r))) if r.size else math.nan

    @property
    def correlation(self) -> np.ndarray:
        """(k, k) correlation matrix of the varied parameters."""
        c = np.asarray(self.covariance, float)
        d = np.sqrt(np.clip(np.diag(c), 0, None))
        with np.errstate(invalid="ignore", divide="ignore"):
            r = c / np.outer(d, d)
        r[~np.isfinite(r)] = 0.0
        np.fill_diagonal(r, 1.0)
        return r

    @property
    def warnings(self) -> tuple:
        """Caller notes followed by automatic identifiability flags."""
        return _merge(self.notes, _auto_warnings(self))

    def value(self, name: str) -> float:
        """Fitted value of ``name``."""
        return self.params[name].value

    def stderr(self, name: str) -> float:
        """Total one-sigma stderr of ``name``."""
        return self.params[name].stderr

    @property
    def values(self) -> dict:
        """name -> fitted value."""
        return {k: p.value for k, p in self.params.items()}

    # ----------------------------------------------------- identifiability
    @property
    def identifiability(self) -> dict:
        """name -> :class:`Identifiability` for every varied parameter."""
        out = {}
        corr = self.correlation
        n = max(self.n_points, 1)
        for i, name in enumerate(self.names):
            p = self.params[name]
            if self.jacobian is not None:
                col = np.asarray(self.jacobian)[:, i]
                scale = abs(p.value) if p.value != 0 else 1.0
                sens = float(np.linalg.norm(col) * 0.01 * scale / math.sqrt(n))
            else:
                sens = math.nan
            others = [(abs(corr[i, j]), self.names[j]) for j in range(len(self.names)) if j != i]
            mc, cw = max(others) if others else (0.0, None)
            rel = p.relative_stderr
            det = bool(rel < BARELY_DETERMINED_REL)
            out[name] = Identifiability(sens, float(rel), float(mc), cw, det)
        return out

    # --------------------------------------------------------- propagation
    def with_input_uncertainty(self, input_name: str, dparams_dinput: Mapping[str, float],
                               input_std: float, input_unit: str = "") -> "FitResult":
        """Add an input's propagated uncertainty; return a new result.

        Parameters
        ----------
        input_name : str
            Budget key (``"thickness"``, ``"scale"``, ...).
        dparams_dinput : mapping str -> float
            Sensitivity of each varied parameter to the input
            (parameter unit per input unit); missing names count as 0.
        input_std : float
            One-sigma uncertainty of the input (input unit).
        """
        if not (input_std >= 0 and math.isfinite(input_std)):
            raise InputError(f"input {input_name}: standard deviation must be finite and >= 0")
        g = np.array([float(dparams_dinput.get(n, 0.0)) for n in self.names])
        dp = g * input_std
        cov = np.asarray(self.covariance, float) + np.outer(dp, dp)
        budget = {k: dict(v) for k, v in self.budget.items()}
        for i, n in enumerate(self.names):
            budget.setdefault(n, {})[input_name] = BudgetTerm(
                input_name, float(abs(dp[i])), 0.0, "propagated", float(input_std), input_unit)
        return self._rebuilt(cov, budget)

    def _rebuilt(self, cov: np.ndarray, budget: dict) -> "FitResult":
        """New result with total covariance ``cov``: stderr, ci95, shares, warnings."""
        params = dict(self.params)
        z = _ci_factor(0 if self.absolute_sigma else self.dof)
        for i, n in enumerate(self.names):
            se = float(math.sqrt(max(cov[i, i], 0.0))) if np.isfinite(cov[i, i]) else math.inf
            p = params[n]
            params[n] = dataclasses.replace(p, stderr=se, ci95=(p.value - z * se, p.value + z * se))
            var = se * se
            budget[n] = {k: dataclasses.replace(t, share=(t.stderr ** 2 / var if var > 0 else 0.0))
                         for k, t in budget.get(n, {}).items()}
        return dataclasses.replace(self, params=params, covariance=cov, budget=budget)

    def with_warning(self, *text: str) -> "FitResult":
        """A copy with extra warnings appended (duplicates dropped)."""
        return dataclasses.replace(self, notes=_merge(self.notes, text))

    # -------------------------------------------------------------- output
    def to_record_parameters(self) -> dict:
        """Parameters in the calibration-record form.

        Returns ``{"E": {"value", "unit", "stderr", "ci95"}, ...}`` for every
        varied parameter; fixed ones add ``"fixed": true`` (stderr null). A
        parameter that is not determined carries ``"identified": false``.
        """
        ident = self.identifiability
        out = {}
        for name, p in self.params.items():
            if p.vary:
                se = p.stderr if math.isfinite(p.stderr) else None
                ci = [float(c) for c in p.ci95] if (p.ci95 and se is not None) else None
                rec = {"value": float(p.value), "unit": p.unit, "stderr": se, "ci95": ci}
                if not ident[name].determined:
                    rec["identified"] = False
            else:
                rec = {"value": float(p.value), "unit": p.unit, "stderr": None, "ci95": None,
                       "fixed": True}
            out[name] = rec
        return out

    def budget_table(self, name: str) -> list:
        """Rows (input, kind, stderr, share) of ``name``'s budget, largest first."""
        rows = [(t.input, t.kind, t.stderr, t.share) for t in self.budget.get(name, {}).values()]
        return sorted(rows, key=lambda r: -r[3])

    def report(self) -> str:
        """Plain-text summary: parameters, budget, correlations, warnings."""
        lines = [f"fit: {self.n_points} points, {len(self.names)} varied, dof {self.dof}, "
                 f"rms {self.rms:.4g} {self.residual_unit}".rstrip()]
        lines.append(f"{'name':<10} {'value':>13} {'stderr':>11} {'ci95':>29} unit")
        for n, p in self.params.items():
            if p.vary:
                ci = f"[{p.ci95[0]:.5g}, {p.ci95[1]:.5g}]" if p.ci95 else "-"
                lines.append(f"{n:<10} {p.value:>13.6g} {p.stderr:>11.3g} {ci:>29} {p.unit}")
            else:
                lines.append(f"{n:<10} {p.value:>13.6g} {'(fixed)':>11} {'':>29} {p.unit}")
        for n in self.names:
            rows = self.budget_table(n)
            if len(rows) > 1:
                lines.append(f"budget of {n}: " + ", ".join(
                    f"{inp} {100 * sh:.1f}% ({se:.3g})" for inp, _k, se, sh in rows))
        if len(self.names) > 1:
            c = self.correlation
            pairs = [f"{self.names[i]}/{self.names[j]} {c[i, j]:+.3f}"
                     for i in range(len(self.names)) for j in range(i + 1, len(self.names))]
            lines.append("correlation: " + ", ".join(pairs))
        lines += [f"warning: {w}" for w in self.warnings]
        return "\n".join(lines)


# ----------------------------------------------------------------- helpers
def _ci_factor(dof: int) -> float:
    """Two-sided 95 % factor: Student t for dof > 0, else the normal 1.96."""
    if dof <= 0:
        return 1.959963984540054
    from scipy.stats import t
    return float(t.ppf(0.975, dof))


def ci95_interval(value: float, stderr: float, dof: int = 0) -> tuple[float, float]:
    """The one 95 % interval rule: value -/+ factor * stderr (Student t(dof), dof <= 0: normal)."""
    k = _ci_factor(dof) * float(stderr)
    return float(value) - k, float(value) + k


def _merge(old: Sequence[str], new: Sequence[str]) -> tuple:
    out = list(old)
    for w in new:
        if w not in out:
            out.append(w)
    return tuple(out)


def _auto_warnings(res: FitResult) -> tuple:
    """Barely-determined / correlated / at-bound flags."""
    out = []
    for n, idf in res.identifiability.items():
        p = res.params[n]
        if not math.isfinite(idf.relative_stderr) or idf.relative_stderr >= BARELY_DETERMINED_REL:
            out.append(f"{n} barely determined (relative stderr "
                       f"{100 * idf.relative_stderr:.0f} %)" if math.isfinite(idf.relative_stderr)
                       else f"{n} not determined by the data")
        at_bound = (np.isfinite(p.min) and math.isclose(p.value, p.min, rel_tol=1e-9, abs_tol=1e-300)) \
            or (np.isfinite(p.max) and math.isclose(p.value, p.max, rel_tol=1e-9, abs_tol=1e-300))
        if at_bound:
            out.append(f"{n} ended at a bound ({p.value:.4g})")
    c = res.correlation
    for i in range(len(res.names)):
        for j in range(i + 1, len(res.names)):
            if abs(c[i, j]) >= STRONG_CORRELATION:
                idf = res.identifiability
                weak = not (idf[res.names[i]].determined and idf[res.names[j]].determined)
                out.append(f"{res.names[i]} and {res.names[j]} strongly correlated "
                           f"(r = {c[i, j]:+.3f})"
                           + (": not separately determined" if weak else ""))
    return tuple(out)


def covariance_from_jacobian(jac: np.ndarray, residual: np.ndarray,
                             rcond: float = 1e-12, absolute_sigma: bool = False) -> np.ndarray:
    """Statistical covariance ``s^2 (J^T J)^+`` of least-squares parameters.

    Parameters
    ----------
    jac : (n, k) ndarray
        d residual / d parameters at the solution.
    residual : (n,) ndarray
        Residual at the solution; ``s^2 = sum(r^2) / (n - k)``.
    absolute_sigma : bool
        The residual is already divided by known standard deviations: use
        ``s^2 = 1`` (works with zero degrees of freedom too).

    Returns
    -------
    (k, k) ndarray
        Covariance; directions the data do not determine (singular values
        below ``rcond`` times the largest) get infinite variance.
    """
    J = np.atleast_2d(np.asarray(jac, float))
    n, k = J.shape
    r = np.asarray(residual, float)
    dof = n - k
    s2 = 1.0 if absolute_sigma else (float(r @ r) / dof if dof > 0 else math.inf)
    _, sv, vt = np.linalg.svd(J, full_matrices=False)
    keep = sv > rcond * (sv[0] if sv.size else 0.0)
    if sv.size == 0 or not keep.any():
        return np.full((k, k), math.inf)
    inv = (vt[keep].T / sv[keep] ** 2) @ vt[keep]
    cov = s2 * inv
    if not keep.all():
        null = vt[~keep]
        bad = np.any(np.abs(null) > 1e-8, axis=0)
        cov[bad, :] = math.inf
        cov[:, bad] = math.inf
    return cov


def input_sensitivity(jac: np.ndarray, dresidual_dinput: np.ndarray) -> np.ndarray:
    """First-order ``dp/dq = -pinv(J) dr/dq`` of least-squares parameters.

    Parameters
    ----------
    jac : (n, k) ndarray
        d residual / d parameters at the solution.
    dresidual_dinput : (n,) ndarray
        d residual / d input at fixed parameters.

    Returns
    -------
    (k,) ndarray
        Change of each parameter per unit change of the input.
    """
    return -np.linalg.lstsq(np.asarray(jac, float), np.asarray(dresidual_dinput, float),
                            rcond=None)[0]


def _numeric_jac(fun: Callable, x: np.ndarray, r0: np.ndarray, idx: np.ndarray) -> np.ndarray:
    J = np.empty((r0.size, idx.size))
    for c, i in enumerate(idx):
        h = 1e-6 * max(abs(x[i]), 1e-12) if x[i] != 0 else 1e-8
        xp = x.copy()
        xp[i] += h
        J[:, c] = (np.asarray(fun(xp), float) - r0) / h
    return J


def least_squares_fit(residual_fn: Callable[[np.ndarray], np.ndarray],
                      params: Sequence[Parameter], jac: Callable | None = None, *,
                      residual_unit: str = "", raise_on_failure: bool = True,
                      absolute_sigma: bool = False, **kwargs) -> FitResult:
    """Least squares over named, bounded parameters.

    Parameters
    ----------
    residual_fn : callable
        ``residual_fn(x) -> (n,) ndarray`` with ``x`` the (m,) vector of ALL
        parameters in the order of ``params`` (fixed ones held at their value).
    params : sequence of Parameter
        Start values, bounds, vary flags, units.
    jac : callable, optional
        ``jac(x) -> (n, m)`` d residual / d x (all parameters; fixed columns
        are ignored). Default: scipy's finite differences.
    residual_unit : str
        Unit of the residual, for reports.
    raise_on_failure : bool
        Raise :class:`ConvergenceError` when scipy reports no convergence.
    absolute_sigma : bool
        The residual is (data - model) / sigma with known sigma: covariance
        ``(J^T J)^-1`` without the ``s^2`` scaling (allowed with dof = 0).
    **kwargs
        Passed to :func:`scipy.optimize.least_squares` (``x_scale``,
        ``loss``, ``f_scale``, ``max_nfev``, ``xtol``, ...).

    Returns
    -------
    FitResult
        Statistical covariance ``s^2 (J^T J)^-1`` with ``s^2 = sum r^2 / dof``.
    """
    from scipy.optimize import least_squares

    params = list(params)
    names_all = [p.name for p in params]
    if len(set(names_all)) != len(names_all):
        raise InputError(f"duplicate parameter names in {names_all}")
    idx = np.array([i for i, p in enumerate(params) if p.vary], dtype=int)
    if idx.size == 0:
        raise InputError("no parameter to fit (all fixed)")
    x_full = np.array([p.value for p in params], float)
    lo = np.array([params[i].min for i in idx])
    hi = np.array([params[i].max for i in idx])
    x0 = np.array([params[i].clipped(x_full[i]) for i in idx])
    span = np.where(np.isfinite(hi - lo), hi - lo, np.abs(x0) + 1.0)
    x0 = np.where(x0 <= lo, lo + 1e-9 * span, x0)
    x0 = np.where(x0 >= hi, hi - 1e-9 * span, x0)

    def full(xv):
        x = x_full.copy()
        x[idx] = xv
        return x

    def fun(xv):
        r = np.asarray(residual_fn(full(xv)), float).ravel()
        if not np.all(np.isfinite(r)):
            raise ConvergenceError("the residual became non-finite during the fit")
        return r

    jac_arg = "2-point"
    if jac is not None:
        def jac_arg(xv):  # noqa: E306
            return np.atleast_2d(np.asarray(jac(full(xv)), float))[:, idx]
    kwargs.setdefault("x_scale", "jac")
    sol = least_squares(fun, x0, jac=jac_arg, bounds=(lo, hi), **kwargs)
    if raise_on_failure and sol.status <= 0:
        raise ConvergenceError(f"least-squares fit did not converge: {sol.message}")
    r = np.asarray(sol.fun, float)
    J = np.asarray(sol.jac, float)
    if J.shape != (r.size, idx.size):
        J = _numeric_jac(lambda x: residual_fn(x), full(sol.x), r, idx)
    cov = covariance_from_jacobian(J, r, absolute_sigma=absolute_sigma)
    fitted = {}
    x_end = full(sol.x)
    for i, p in enumerate(params):
        fitted[p.name] = dataclasses.replace(p, value=float(x_end[i]),
                                             stderr=math.nan if p.vary else 0.0)
    names = tuple(names_all[i] for i in idx)
    budget = {}
    for i, n in enumerate(names):
        se = math.sqrt(cov[i, i]) if np.isfinite(cov[i, i]) and cov[i, i] >= 0 else math.inf
        budget[n] = {"statistical": BudgetTerm("statistical", float(se), 1.0, "statistical")}
    res = FitResult(params=fitted, names=names, covariance=cov, residual=r,
                    residual_unit=residual_unit, budget=budget, jacobian=J,
                    statistical_covariance=cov.copy(), nfev=int(sol.nfev),
                    success=bool(sol.success), message=str(sol.message),
                    absolute_sigma=bool(absolute_sigma))
    return res._rebuilt(cov, budget)
