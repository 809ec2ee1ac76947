"""Residual statistics for the diagnosis: noise floor, structure tests, BIC.

- :func:`noise_floor` -- the measurement noise estimated from the data
  itself: the scatter of second differences of an ordered residual
  (``Var(r[i+1] - 2 r[i] + r[i-1]) = 6 sigma^2`` for white noise), with a
  robust (median-absolute-deviation) scale, so that smooth model error does
  not count as noise.
- :func:`runs_test` -- Wald-Wolfowitz runs of residual signs about zero.
- :func:`ljung_box` -- portmanteau test of the first autocorrelations.
- :func:`assess_structure` -- the two together against the noise floor:
  *structure* is residual RMS above the floor **and** non-random ordering.
- :func:`bic` and :func:`effective_n` -- Bayesian information criterion of a
  Gaussian least-squares fit, counted with the effective number of
  independent points when residuals are correlated along the ordering.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["noise_floor", "runs_test", "ljung_box", "Structure", "assess_structure",
           "bic", "effective_n", "STRUCTURE_P", "FLOOR_RATIO"]

#: p-value below which ordering in the residual counts as structure.
STRUCTURE_P = 1e-3
#: residual RMS / noise floor above which the residual counts as "above the floor".
FLOOR_RATIO = 1.3


def _ordered(r, order=None) -> np.ndarray:
    r = np.asarray(r, float).ravel()
    return r if order is None else r[np.argsort(np.asarray(order, float).ravel(), kind="stable")]


def noise_floor(residual, order=None, segments=None) -> float:
    """Noise standard deviation from second differences of the ordered residual.

    Parameters
    ----------
    residual : (n,) ndarray
    order : (n,) ndarray, optional
        Sort key (arc length, time); default: the given order.
    segments : sequence of int, optional
        Lengths of independent consecutive pieces (several frames); the
        differences never straddle two pieces.

    Returns
    -------
    float
        sigma in the residual's unit (robust: 1.4826 MAD / sqrt(6)).
    """
    r = np.asarray(residual, float).ravel()
    pieces = [r] if segments is None else np.split(r, np.cumsum(segments)[:-1])
    orders = [order] if segments is None else (
        [None] * len(pieces) if order is None else np.split(np.asarray(order), np.cumsum(segments)[:-1]))
    d2 = np.concatenate([np.diff(_ordered(p, o), 2) for p, o in zip(pieces, orders)
                         if len(p) >= 3] or [np.zeros(0)])
    if d2.size < 3:
        return math.nan
    mad = np.median(np.abs(d2 - np.median(d2)))
    return float(1.482602218505602 * mad / math.sqrt(6.0))


def runs_test(residual, order=None) -> float:
    """Two-sided p-value of the Wald-Wolfowitz runs test on residual signs."""
    r = _ordered(residual, order)
    s = r[r != 0] > 0
    n1, n2 = int(s.sum()), int((~s).sum())
    n = n1 + n2
    if n1 == 0 or n2 == 0:
        return 0.0 if n > 10 else 1.0
    runs = 1 + int(np.count_nonzero(s[1:] != s[:-1]))
    mu = 2.0 * n1 * n2 / n + 1.0
    var = 2.0 * n1 * n2 * (2.0 * n1 * n2 - n) / (n * n * (n - 1.0))
    if var <= 0:
        return 1.0
    z = (runs - mu) / math.sqrt(var)
    return float(math.erfc(abs(z) / math.sqrt(2.0)))


def ljung_box(residual, order=None, lags: int = 10) -> float:
    """p-value of the Ljung-Box statistic over the first ``lags`` autocorrelations."""
    from scipy.stats import chi2

    r = _ordered(residual, order)
    r = r - r.mean()
    n = r.size
    lags = int(min(lags, max(n // 5, 1)))
    den = float(r @ r)
    if n < 8 or den <= 0:
        return 1.0
    q = sum((float(r[k:] @ r[:-k]) / den) ** 2 / (n - k) for k in range(1, lags + 1))
    return float(chi2.sf(n * (n + 2) * q, lags))


def effective_n(residual, order=None) -> float:
    """n (1 - rho1) / (1 + rho1) with rho1 the lag-1 autocorrelation (clipped to [0, 0.95])."""
    r = _ordered(residual, order)
    r = r - r.mean()
    den = float(r @ r)
    rho = float(r[1:] @ r[:-1]) / den if den > 0 and r.size > 2 else 0.0
    rho = min(max(rho, 0.0), 0.95)
    return r.size * (1.0 - rho) / (1.0 + rho)


def bic(rss: float, n: float, k: int) -> float:
    """Gaussian BIC ``n ln(rss / n) + k ln n``."""
    return float(n * math.log(max(rss, 1e-300) / n) + k * math.log(n))


@dataclass(frozen=True)
class Structure:
    """What is left in a residual.

    rms, noise_floor : residual unit; ratio = rms / noise_floor;
    runs_p, ljung_box_p : p-values of ordering tests; structured : bool.
    """

    rms: float
    noise_floor: float
    ratio: float
    runs_p: float
    ljung_box_p: float
    structured: bool

    def to_dict(self) -> dict:
        return {"residual_rms": self.rms, "noise_floor": self.noise_floor,
                "ratio": self.ratio, "runs_p": self.runs_p, "ljung_box_p": self.ljung_box_p,
                "structured": self.structured}


def assess_structure(residual, order=None, segments=None, floor: float | None = None) -> Structure:
    """Residual vs its noise floor, with runs and Ljung-Box tests of its ordering.

    ``structured`` is True when the RMS exceeds :data:`FLOOR_RATIO` times the
    floor and either ordering test rejects randomness at :data:`STRUCTURE_P`.
    """
    r = np.asarray(residual, float).ravel()
    fl = noise_floor(r, order, segments) if floor is None else float(floor)
    rms = float(np.sqrt(np.mean(r * r))) if r.size else math.nan
    pieces = [(r, order)] if segments is None else list(zip(
        np.split(r, np.cumsum(segments)[:-1]),
        [None] * len(segments) if order is None else np.split(np.asarray(order),
                                                              np.cumsum(segments)[:-1])))
    m = max(len(pieces), 1)                      # Bonferroni over independent pieces
    rp = min(1.0, m * min(runs_test(p, o) for p, o in pieces)) if pieces else 1.0
    lb = min(1.0, m * min(ljung_box(p, o) for p, o in pieces)) if pieces else 1.0
    ratio = rms / fl if fl > 0 else math.inf
    structured = bool(ratio > FLOOR_RATIO and min(rp, lb) < STRUCTURE_P)
    return Structure(rms, fl, float(ratio), rp, lb, structured)
