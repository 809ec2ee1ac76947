"""Strip coverage by a distance field to its mid-line, with analytic anti-aliasing and blur.

Every pixel that may see the strip carries its lab-frame position p (ray
cast onto the strip plane). Its foot point on the mid-line c(s) is found by
a nearest-sample search (k-d tree) once and then by Newton steps
``s <- s + (p - c(s)) . t(s)`` (warm-started from the previous frame in a
video). With d the signed normal distance, a band of half-thickness a seen
through a Gaussian PSF of width sigma covers ``Phi((d + a)/sigma) -
Phi((d - a)/sigma)`` of the pixel: exact for a locally straight edge. Motion
blur is the average of that profile over the normal travel Delta during the
exposure (a box), in closed form with ``int Phi = x Phi + sigma phi``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree
from scipy.special import ndtr

__all__ = ["Curve", "foot_points", "line_cover", "band_sample"]

_SQ2PI = np.sqrt(2 * np.pi)


@dataclass(frozen=True)
class Curve:
    """Mid-line on a uniform arc-length grid ``s`` (m,) with points ``c`` (m, 2), lab mm.

    ``s`` may start below 0 (the part inside the clamp, continued along the
    root tangent); the free end is at ``s_end``.
    """

    s: np.ndarray
    c: np.ndarray
    s_end: float

    @property
    def t(self) -> np.ndarray:
        d = np.gradient(self.c, self.s, axis=0)
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    @classmethod
    def with_root(cls, s_mm, xy_mm, inside_mm: float, ds: float = 0.1) -> "Curve":
        """Resample a free mid-line (s from 0) and continue it ``inside_mm`` into the clamp."""
        s_mm, xy_mm = np.asarray(s_mm, float), np.asarray(xy_mm, float)
        L = float(s_mm[-1])
        sg = np.arange(-inside_mm, L + 0.5 * ds, ds)
        sg[-1] = L
        xy = np.column_stack([np.interp(sg, s_mm, xy_mm[:, k]) for k in (0, 1)])
        t0 = (xy_mm[1] - xy_mm[0]) / np.linalg.norm(xy_mm[1] - xy_mm[0])
        neg = sg < 0
        xy[neg] = xy_mm[0] + sg[neg, None] * t0
        return cls(sg, xy, L)


def _interp(s, curve: Curve, arr):
    """Linear interpolation of the rows of ``arr`` (m, k) at arc lengths s (n,) -> (n, k).

    The grid of :meth:`Curve.with_root` is uniform but for a shorter or longer
    last step, so the interval index comes from one division (exact: the
    index is clipped to the last interval, whose own length is used).
    """
    S = curve.s
    ds = S[1] - S[0]
    i = np.clip(((s - S[0]) / ds).astype(np.int64), 0, len(S) - 2)
    if not np.allclose(np.diff(S[:-1]), ds, rtol=1e-9, atol=1e-12) or S[-1] - S[-2] > 1.5 * ds:
        i = np.clip(np.searchsorted(S, s, side="right") - 1, 0, len(S) - 2)
    s_lo, s_hi = S.take(i), S.take(i + 1)
    f = np.clip((s - s_lo) / (s_hi - s_lo), 0.0, 1.0)
    out = np.empty((len(s), arr.shape[1]))
    for k, col in enumerate(arr.T):           # 1-d takes: far cheaper than row gathers
        a0 = col.take(i)
        out[:, k] = a0 + f * (col.take(i + 1) - a0)
    return out


def foot_points(p, curve: Curve, s0=None, iters: int = 3):
    """(s clipped to the curve, s_raw, d): foot-point arc length and signed normal distance.

    ``s_raw`` is the arc length continued past the ends along the end
    tangents (> s_end beyond the tip). ``d`` > 0 on the left of the tangent.
    """
    if s0 is None:
        _, idx = cKDTree(curve.c).query(p)
        s = curve.s[idx].astype(float)
    else:
        s = np.clip(np.asarray(s0, float), curve.s[0], curve.s[-1])
    ct = np.hstack([curve.c, curve.t])
    for _ in range(iters):
        q = _interp(s, curve, ct)
        s_raw = s + np.einsum("ij,ij->i", p - q[:, :2], q[:, 2:])
        s = np.clip(s_raw, curve.s[0], curve.s[-1])
    q = _interp(s, curve, ct)
    c, t = q[:, :2], q[:, 2:]
    r = p - c
    s_raw = s + np.sum(r * t, axis=1)
    d = t[:, 0] * r[:, 1] - t[:, 1] * r[:, 0]
    return s, s_raw, d


def _ramp(x, sigma):
    """Antiderivative of Phi(x / sigma)."""
    z = x / sigma
    return x * ndtr(z) + sigma * np.exp(-0.5 * z * z) / _SQ2PI


def line_cover(d, centre, width, sigma, travel=None):
    """Coverage of a line of ``width`` centred at ``centre`` seen at distance ``d``.

    ``travel`` (same shape as d, mm): box motion blur along d; None or 0 = static.
    """
    lo, hi = d - centre - width / 2, d - centre + width / 2
    static = ndtr(hi / sigma) - ndtr(lo / sigma)
    if travel is None:
        return static
    D = np.abs(np.asarray(travel, float))
    big = D > 1e-3 * sigma
    Ds = np.where(big, D, 1.0)
    blurred = (_ramp(hi + Ds / 2, sigma) - _ramp(hi - Ds / 2, sigma)
               - _ramp(lo + Ds / 2, sigma) + _ramp(lo - Ds / 2, sigma)) / Ds
    return np.where(big, blurred, static)


def band_sample(p, curve: Curve, half_thickness: float, sigma: float, s0=None,
                travel_n=None, travel_t_end: float = 0.0, iters: int | None = None):
    """Coverage (n,) of the strip band at lab points p (n, 2), plus what shading needs.

    Returns (cov, s, d, travel at s or None, indices of the pixels near the
    band, tip-end factor, arc length continued past the ends).

    ``travel_n`` (m,) normal travel during the exposure along the curve (mm),
    ``travel_t_end`` the tip's travel along its tangent (mm); ``iters`` Newton
    steps of the foot points (default 3 from a k-d tree start, 2 warm).
    """
    iters = iters or (3 if s0 is None else 2)
    s, s_raw, d = foot_points(p, curve, s0, iters=iters)
    tn = None if travel_n is None else np.interp(s, curve.s, travel_n)
    reach = half_thickness + 6 * sigma + (0.0 if tn is None else 0.5 * np.abs(tn))
    near = np.flatnonzero(np.abs(d) < reach)
    cov = np.zeros_like(d)
    cov[near] = line_cover(d[near], 0.0, 2 * half_thickness, sigma,
                           None if tn is None else tn[near])
    sr = s_raw[near]
    tip = near[(sr > curve.s_end - 6 * sigma - abs(travel_t_end)) | (sr < curve.s[0] + 6 * sigma)]
    end = np.ones_like(d)
    end[tip] = line_cover(s_raw[tip], 0.5 * (curve.s[0] + curve.s_end),
                          curve.s_end - curve.s[0], sigma,
                          None if not travel_t_end else np.full(len(tip), travel_t_end))
    cov *= end
    return cov, s, d, tn, near, end, s_raw
