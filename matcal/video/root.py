"""Where and in which direction the strip leaves the clamp face.

A clamp may hold the strip rotated (its root leaves the face at an angle),
and the strip may leave at a dark split line or at the block's end. The
root is searched over positions along the face and angles about the face
normal (:func:`find_root`): for each angle, rays from every face point are
sampled on the ink-free darkness ``E`` over three strip widths beyond the
face (starting half a width out, clear of the face's own blur) and averaged
into a profile along the face; a box of the strip's width is matched to
it against the higher of its two flanks (a strip is a band with paper on
both sides; a shadow or the block's end is a step and scores nothing).
The best position and angle -- and the face normal, for a faint
translucent band whose rims blur when sampled at a wrong angle -- are each
checked with two stations (one and four widths out, :func:`centre_root`,
opaque plateau or translucent rim pair); the better pair gives the first
station and the measured march direction.
"""
from __future__ import annotations

import numpy as np

from ..errors import MeasurementError
from .march import measure_station, sample_image

__all__ = ["find_root", "band_score", "rims_score", "centre_root"]


def band_score(prof, step, half_w):
    """Box-minus-higher-flank score of a profile at every position, (n,) (NaN at the ends).

    Parameters
    ----------
    prof : (n,) ndarray
        Profile sampled every ``step`` px.
    half_w : float
        Half width of the box, px; each flank is 0.75 box widths, starting a
        quarter width clear of the box.
    """
    c = np.concatenate([[0.0], np.cumsum(np.nan_to_num(prof))])
    n = len(prof)
    hb = max(int(round(half_w / step)), 1)
    g = max(int(round(0.4 * half_w / step)), 1)
    fl = max(int(round(1.25 * half_w / step)), 2)
    i = np.arange(n)

    def mean(lo, hi):
        ok = (lo >= 0) & (hi <= n)
        lo_, hi_ = np.clip(lo, 0, n), np.clip(hi, 0, n)
        return np.where(ok, (c[hi_] - c[lo_]) / np.maximum(hi_ - lo_, 1), np.nan)

    box = mean(i - hb, i + hb + 1)
    left = mean(i - hb - g - fl, i - hb - g)
    right = mean(i + hb + g + 1, i + hb + g + fl + 1)
    return box - np.maximum(left, right)


def rims_score(prof, step, half_w):
    """Two-rims score of a profile at every position, (n,) (NaN at the ends): the
    weaker of the two samples ``half_w`` either side minus the highest of the
    centre and the samples two half widths out (a translucent strip: dark
    refracting rims, paper-like inside and beside). Same arguments as
    :func:`band_score`."""
    n = len(prof)
    h = max(int(round(half_w / step)), 1)
    i = np.arange(n)

    def at(k):
        ok = (k >= 0) & (k < n)
        return np.where(ok, prof[np.clip(k, 0, n - 1)], np.nan)

    rims = np.minimum(at(i - h), at(i + h))
    return rims - np.maximum(np.maximum(at(i), at(i - 2 * h)), at(i + 2 * h))


def find_root(E, clamp, w_exp, max_deg: float = 15.0, step_deg: float = 1.0, skip=None):
    """First station centre and direction of the strip leaving the clamp face.

    Parameters
    ----------
    E : (h, w) float32
        Ink-free darkness (:func:`matcal.video.strip.strip_feature`).
    clamp : Clamp
    w_exp : float
        Expected strip thickness, px.
    max_deg, step_deg : float
        Angles searched about the face normal, degrees.
    skip : (h, w) float32, optional
        1 on pixels the scan leaves out (predicted major grid lines, whose
        residual in ``E`` leaving the face looks like a faint band), else 0.

    Returns
    -------
    start : (2,) px
        One strip width out from the face, on the strip's axis.
    t0 : (2,) unit direction away from the clamp.
    """
    x, y, bw, bh = clamp.box
    corners = np.array([[x, y], [x + bw, y], [x, y + bh], [x + bw, y + bh]], float)
    along = (corners - clamp.p0) @ clamp.d
    step = 0.5
    b = np.arange(along.min() - 2.5 * w_exp, along.max() + 2.5 * w_exp, step)
    a = 0.5 * w_exp + np.arange(0.0, 3.0 * w_exp + 1e-9, max(0.5, 0.25 * w_exp))
    inside = (b > along.min() - 0.5 * w_exp) & (b < along.max() + 0.5 * w_exp)
    degs = np.arange(-max_deg, max_deg + 1e-9, step_deg)
    best = None
    for score_fn in (band_score, rims_score):   # a band darker than the paper; two rims
        score, deg, b0 = _scan(E, clamp, b, a, degs, inside, w_exp, skip, score_fn)
        if not np.isfinite(score) or score <= 0:
            continue
        near = np.abs(b - b0) <= 0.5 * w_exp                     # refine the angle
        _, deg, b0 = _scan(E, clamp, b, a, deg + np.arange(-1.0, 1.01, 0.125) * step_deg, near,
                           w_exp, skip, score_fn)
        for dg in {deg, 0.0}:     # the scan's angle, and the face normal for a faint band
            th = np.deg2rad(dg)
            t = np.cos(th) * clamp.normal + np.sin(th) * clamp.d
            b_at = b0 if dg == deg else float(((clamp.p0 + b0 * clamp.d + w_exp * np.cos(th) * t)
                                               - clamp.p0) @ clamp.d)
            r = _two_stations(E, clamp.p0 + b_at * clamp.d + 1.0 * w_exp * t, t, w_exp)
            if r is not None and (best is None or r[0] > best[0]):
                best = r
    if best is None:
        raise MeasurementError("strip not found at the clamp edge")
    return best[1], best[2]


def _two_stations(E, p, t, w_exp):
    """(score, first centre, measured direction) of the band at ``p`` and three
    widths further along ``t``; None when either station is missing."""
    try:
        c1 = centre_root(E, p, t, w_exp)
        c2 = centre_root(E, c1 + 3.0 * w_exp * t, t, w_exp, reach=0.75)
    except MeasurementError:
        return None
    d = c2 - c1
    d = d / np.linalg.norm(d)
    s1 = _station_score(E, c1, d, w_exp)
    s2 = _station_score(E, c2, d, w_exp)
    return min(s1, s2), c1, d


def _station_score(E, c, t, w_exp):
    best = 0.0
    for look in ("opaque", "translucent"):
        st = measure_station(E, c, t, w_exp, look)
        if st is not None and 0.6 < st.width / w_exp < 1.4:
            best = max(best, st.contrast * (1 - abs(st.width / w_exp - 0.95)))
    return best


def centre_root(E, p, t, w_exp, reach: float = 1.5):
    """The first station's centre near ``p`` across ``t``: probes within ``reach``
    widths either side, each measured as opaque (plateau) and as translucent
    (rim pair); the best contrast of plausible width wins, (2,) px."""
    n = np.array([-t[1], t[0]])
    best = None
    for off in np.arange(-reach, reach + 0.01, 0.25) * w_exp:
        for look in ("opaque", "translucent"):
            st = measure_station(E, p + off * n, t, w_exp, look)
            if st is None or not (0.6 < st.width / w_exp < 1.4):
                continue
            st = measure_station(E, st.c, t, w_exp, look) or st
            score = st.contrast * (1 - abs(st.width / w_exp - 0.95))
            if best is None or score > best[0]:
                best = (score, st.c)
    if best is None:
        raise MeasurementError("strip not found at the clamp edge")
    return best[1]


def _ray_mean(E, pts, skip):
    """Mean of E over each ray (axis 1) of ``pts`` (m, k, 2), ``skip`` samples left out;
    NaN where a ray leaves the frame or keeps under a third of its samples, (m,)."""
    v = sample_image(E, pts)
    wt = np.isfinite(v).astype(np.float32)
    if skip is not None:
        wt = wt * (np.nan_to_num(sample_image(skip, pts), nan=1.0) < 0.5)
    num = np.sum(np.nan_to_num(v) * wt, axis=1)
    den = np.sum(wt, axis=1)
    out = num / np.maximum(den, 1.0)
    return np.where(np.isnan(v).any(axis=1) | (den < v.shape[1] / 3.0), np.nan, out)


def _scan(E, clamp, b, a, degs, allowed, w_exp, skip=None, score_fn=band_score):
    """Best (score, angle deg, face position px) of the band over angles and positions
    (``score_fn``: :func:`band_score` or :func:`rims_score`)."""
    best = (-np.inf, 0.0, 0.0)
    for deg in degs:
        th = np.deg2rad(deg)
        t = np.cos(th) * clamp.normal + np.sin(th) * clamp.d
        pts = clamp.p0 + b[:, None, None] * clamp.d + a[None, :, None] * t
        prof = _ray_mean(E, pts, skip)
        hw = (0.6 if score_fn is band_score else 0.5) * w_exp / np.cos(th)
        sc = score_fn(prof, b[1] - b[0], hw)
        sc = np.where(allowed & np.isfinite(sc), sc, -np.inf)
        k = int(np.argmax(sc))
        if sc[k] > best[0]:
            best = (float(sc[k]), float(deg), float(b[k]))
    return best
