"""Following the strip from the clamp face: stations, edge finders, march, tip.

Step 3 of :func:`matcal.video.strip.measure_strip`: from the root on the
clamp face (:func:`matcal.video.root.find_root`) the strip is followed in steps (:func:`march`); at
each station the feature image is sampled along the normal
(:func:`normal_profile`: bilinear, averaged over 5 samples along the strip)
and both long edges are located with sub-pixel accuracy
(:func:`measure_station`):

- opaque strip (:func:`edges_opaque`): half-level crossings of the plateau;
- translucent strip (:func:`edges_rims`): centroids of the two rim peaks;
- lightened band of a translucent strip (:func:`edges_box`, see
  :mod:`matcal.video.translucent`): best match of a box of the known width.

The march stops where the band fades; :func:`tip_end` finds the end edge
along the last tangent. Image coordinates are px ``(x right, y down)``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MeasurementError

__all__ = ["Station", "sample_image", "normal_profile", "edges_opaque", "edges_rims",
           "edges_box", "measure_station", "detect_look", "march", "predict", "tip_end", "end_rim", "end_axis",
           "nanmean_rows", "finite_median", "finite_max"]


def sample_image(E, pts):
    """Bilinear samples of E at (m, 2) px points (outside -> nan)."""
    import cv2
    flat = pts.reshape(-1, 2).astype(np.float32)
    n = len(flat)
    cols = 4096 if n > 4096 else max(n, 1)
    rows = -(-n // cols)                       # remap maps must stay below 32767 per side
    m = np.full((rows * cols, 2), -1e4, np.float32)
    m[:n] = flat
    m = m.reshape(rows, cols, 2)
    out = cv2.remap(E, m[..., 0], m[..., 1], cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    return out.reshape(-1)[:n].reshape(pts.shape[:-1])


def nanmean_rows(vals) -> np.ndarray:
    """``np.nanmean`` over axis 0, NaN (and no warning) where a column holds no number.

    ``vals`` : (k, m) ndarray; returns (m,) of its dtype.
    """
    vals = np.asarray(vals)
    out = np.full(vals.shape[1:], np.nan, dtype=np.result_type(vals.dtype, np.float32))
    has = (~np.isnan(vals)).any(axis=0)
    if has.any():
        out[has] = np.nanmean(vals[:, has], axis=0)
    return out


def finite_median(x) -> float:
    """``np.nanmedian`` of ``x``, or NaN (and no warning) when ``x`` holds no number."""
    x = np.asarray(x)
    return np.nanmedian(x) if (~np.isnan(x)).any() else np.nan


def finite_max(x) -> float:
    """``np.nanmax`` of ``x``, or NaN (and no warning) when ``x`` holds no number."""
    x = np.asarray(x)
    return np.nanmax(x) if (~np.isnan(x)).any() else np.nan


def normal_profile(E, p, t, half_px, step=0.25, along=(-2.0, -1.0, 0.0, 1.0, 2.0)):
    """E along the normal of direction t through p, averaged along t: (offsets, values)."""
    n = np.array([-t[1], t[0]])
    o = np.arange(-half_px, half_px + step / 2, step)
    pts = p + o[None, :, None] * n + np.asarray(along)[:, None, None] * t
    return o, nanmean_rows(sample_image(E, pts)) if len(along) > 1 else sample_image(E, pts)[0]


def edges_opaque(o, v, w_exp):
    """Half-level crossings of a plateau profile -> (left, right, contrast) or None."""
    inner = v[np.abs(o) < 0.25 * w_exp]
    outer = v[np.abs(o) > 0.8 * w_exp]
    if len(inner) == 0 or len(outer) < 4 or np.isnan(inner).any():
        return None
    lvl_in, lvl_out = np.median(inner), np.median(outer)
    half = 0.5 * (lvl_in + lvl_out)
    c = np.argmin(np.abs(o))
    res = []
    for sgn in (-1, 1):
        k = c
        while 0 < k < len(o) - 1 and v[k] > half:
            k += sgn
        if not (0 < k < len(o) - 1) or np.isnan(v[k]):
            return None
        k0 = k - sgn
        f = (v[k0] - half) / (v[k0] - v[k])
        res.append(o[k0] + sgn * f * abs(o[k] - o[k0]))
    return res[0], res[1], lvl_in - lvl_out


def edges_rims(o, v, w_exp, masked: bool = False):
    """The two rim peaks of a translucent strip -> (left, right, contrast) or None.

    The pair of local maxima whose spacing is closest to the expected width
    (0.7-1.2 ``w_exp``) and whose weaker peak is strongest wins; each peak is
    then refined to its centroid. Any NaN sample gives None, unless
    ``masked`` (NaN marks masked grid-line pixels): then NaN samples hold no
    peak, and a profile with a third of its band masked gives None.
    """
    fin = np.isfinite(v)
    outer = v[(np.abs(o) > 0.8 * w_exp) & fin]
    inner = np.abs(o) < 0.8 * w_exp
    if not masked and not fin.all():
        return None
    if len(outer) < 4 or np.count_nonzero(fin & inner) < (2 * np.count_nonzero(inner)) // 3:
        return None                 # off the frame, or a masked line hides a third of it
    base = np.median(outer)
    pk = np.nonzero((v[1:-1] > v[:-2]) & (v[1:-1] >= v[2:]))[0] + 1   # NaN: no peak
    pk = pk[np.abs(o[pk]) < 0.8 * w_exp]
    if len(pk) < 2:
        return None
    a, b = np.meshgrid(pk, pk, indexing="ij")
    sep = o[b] - o[a]
    ok = (sep > 0.7 * w_exp) & (sep < 1.2 * w_exp) & (np.abs(o[a] + o[b]) < 0.6 * w_exp)
    if not ok.any():
        return None
    score = np.where(ok, np.minimum(v[a], v[b]), -np.inf)
    i, j = np.unravel_index(np.argmax(score), score.shape)
    res = []
    for k in (pk[i], pk[j]):
        win = slice(max(k - 6, 0), k + 7)
        wv = np.nan_to_num(np.maximum(v[win] - base, 0.0))
        res.append(float(o[win] @ wv / wv.sum()) if wv.sum() > 0 else float(o[k]))
    return res[0], res[1], float(score[i, j] - base)


@dataclass
class Station:
    """One station of the march (px); the march resets ``t`` to the chord from the last centre."""

    c: np.ndarray        # centre px
    t: np.ndarray        # unit tangent
    left: np.ndarray     # edge points px
    right: np.ndarray
    width: float         # px
    contrast: float


def edges_box(o, v, w_exp):
    """Band centre as the best match of a box of the known width -> (left, right, contrast) or None.

    Used on the lightening image of a translucent strip (see
    :func:`lightening`): the profile is averaged over a sliding window of
    ``w_exp``, its maximum (parabola-refined) is the band centre; the
    returned edges are the centre -/+ ``w_exp / 2`` (width not measured).
    """
    step = o[1] - o[0]
    if np.isnan(v).any():
        return None
    n = max(int(round(w_exp / step)), 3)
    f = np.convolve(v, np.ones(n) / n, mode="same")
    sel = np.nonzero(np.abs(o) < 0.8 * w_exp)[0]
    k = sel[np.argmax(f[sel])]
    if k in (0, len(o) - 1):
        return None
    a, b, c = f[k - 1], f[k], f[k + 1]
    den = a - 2 * b + c
    cen = o[k] + (0.5 * (a - c) / den if den < 0 else 0.0) * step
    base = np.median(v[np.abs(o - cen) > 0.8 * w_exp])
    return cen - 0.5 * w_exp, cen + 0.5 * w_exp, float(b - base)


def measure_station(E, p, t, w_exp, look, masked: bool = False):
    """The station at ``p`` across direction ``t`` with the edge finder of ``look``, or None.
    ``masked``: NaN in ``E`` marks masked pixels (translucent rims, :func:`edges_rims`)."""
    o, v = normal_profile(E, p, t, 1.6 * w_exp)
    if look in ("opaque", "box"):
        r = (edges_opaque if look == "opaque" else edges_box)(o, v, w_exp)
    else:
        r = edges_rims(o, v, w_exp, masked=masked)
    if r is None:
        return None
    lo, hi, con = r
    n = np.array([-t[1], t[0]])
    return Station(c=p + 0.5 * (lo + hi) * n, t=t, left=p + lo * n, right=p + hi * n,
                   width=hi - lo, contrast=float(con))


def detect_look(E, p, t, w_exp) -> str:
    """``"opaque"`` when the profile is a plateau, ``"translucent"`` when it shows two rims."""
    o, v = normal_profile(E, p, t, 1.6 * w_exp)
    inner = finite_median(v[np.abs(o) < 0.25 * w_exp])
    outer = finite_median(v[np.abs(o) > 0.8 * w_exp])
    peak = finite_max(v[np.abs(o) < 0.8 * w_exp])
    return "opaque" if inner - outer > 0.55 * (peak - outer) else "translucent"


def march(E, start, t0, w_exp, step_px, look, max_len_px, max_miss: int = 3, tan_k: int = 3,
          min_con: float = 0.5, lines=None):
    """Follow the strip from ``start`` along ``t0``; returns the list of stations.

    The next station lies along the chord over the last ``tan_k`` stations;
    a station counts when its contrast exceeds ``min_con`` times the median.

    ``lines`` : (h, w) float32, optional
        1 on pixels of a predicted grid line (e.g.
        :func:`matcal.video.strip.major_line_pixels`), NaN in ``E`` on them
        (a translucent strip's faint rims). The next station is then
        predicted on the parabola through the centres of the last two strip
        widths (at least ``tan_k`` stations, :func:`predict`): a chord of a
        few stations spaced below a strip width turns by ~(edge noise / step)
        radians and aims the cross-section askew, and after a miss a bent
        strip is not left along a straight chord. A missed station whose
        band (within 0.6 widths of the axis) meets a line is not counted as a
        miss: a line crossing the strip at an angle theta hides it over
        ``(w + line) / sin(theta)``; such coasting is bounded by three strip
        widths (a crossing at 20 deg or steeper) plus the ``max_miss`` stations.
    """
    st = measure_station(E, start, t0, w_exp, look, masked=lines is not None)
    if st is None or st.contrast <= 0 or not (0.5 < st.width / w_exp < 1.8):
        raise MeasurementError("strip not found at the clamp edge")
    out = [st]
    misses = coast = 0
    max_coast = int(np.ceil(3.0 * w_exp / step_px)) if lines is not None else 0
    k_fit = max(tan_k, int(np.ceil(2.0 * w_exp / step_px)))
    h, w = E.shape
    p = st.c
    while len(out) * step_px < max_len_px:
        last = out[-1]
        t = last.t
        if len(out) >= 3:
            d = out[-1].c - out[-min(len(out), tan_k)].c
            t = d / np.linalg.norm(d)
        gap = misses + coast
        if lines is not None and len(out) >= 4:   # on the parabola through the last two widths
            p, t = predict(out, (gap + 1) * step_px, t, k=k_fit)
        else:
            p = (last.c if gap == 0 else p) + step_px * t
        margin = 0.6 * w_exp
        if not (margin < p[0] < w - 1 - margin and margin < p[1] < h - 1 - margin):
            raise MeasurementError("strip leaves the frame before its tip")
        st = measure_station(E, p, t, w_exp, look, masked=lines is not None)
        con_ref = np.median([s.contrast for s in out])
        wid_ref = np.median([s.width for s in out[-10:]])
        nrm = np.array([-t[1], t[0]])
        good = (st is not None and st.contrast > min_con * con_ref
                and 0.7 < st.width / wid_ref < 1.35
                and abs((st.c - p) @ nrm) < 0.3 * wid_ref)     # no sideways jump
        if not good:
            if coast < max_coast and _meets_line(lines, p, nrm, 0.6 * w_exp):
                coast += 1
                continue
            misses += 1
            if misses >= max_miss:
                break
            continue
        misses = coast = 0
        d = st.c - last.c                 # tangent from the new centre
        st.t = d / np.linalg.norm(d)
        out.append(st)
    return out


def predict(stations, dist, t_last, k: int = 9):
    """Point and unit tangent ``dist`` px past the last station, on the parabola
    (in the last chord's frame) through the centres of the last ``k`` stations;
    the straight chord ``t_last`` while fewer than four stations are known."""
    c = np.array([s.c for s in stations[-k:]])
    last = c[-1]
    if len(c) < 4:
        return last + dist * t_last, t_last
    n = np.array([-t_last[1], t_last[0]])
    a, b = (c - last) @ t_last, (c - last) @ n
    q = np.polyfit(a, b, 2)
    b1, slope = np.polyval(q, dist), np.polyval(np.polyder(q), dist)
    tt = (t_last + slope * n) / np.hypot(1.0, slope)
    return last + dist * t_last + b1 * n, tt


def _meets_line(lines, p, nrm, half_px) -> bool:
    """True when the cross-section ``p +- half_px nrm`` meets a grid-line pixel of ``lines``."""
    if lines is None:
        return False
    o = np.linspace(-half_px, half_px, max(int(2 * half_px), 3))
    v = sample_image(lines, p + o[:, None] * nrm)
    return bool(np.nanmax(v) >= 0.5) if np.isfinite(v).any() else False


def tip_end(E, last: Station, w_exp, look):
    """Sub-pixel tip along the last tangent (opaque: half level; translucent: end rim)."""
    t = last.t
    n = np.array([-t[1], t[0]])
    o = np.arange(-1.0 * w_exp, 3.0 * w_exp, 0.25)
    lat = np.linspace(-0.25, 0.25, 5) * last.width
    pts = last.c + o[None, :, None] * t + lat[:, None, None] * n
    v = nanmean_rows(sample_image(E, pts))
    inner = finite_median(v[o < 0])
    outer = finite_median(v[o > 2.2 * w_exp])
    if look == "opaque":
        half = 0.5 * (inner + outer)
        k = np.nonzero((o > 0) & (v < half))[0]
        if len(k) == 0:
            raise MeasurementError("strip tip not found (strip may leave the frame)")
        k = k[0]
        f = (v[k - 1] - half) / (v[k - 1] - v[k])
        s = o[k - 1] + f * 0.25
    else:
        lo, hi = _rims_end(E, last, w_exp)
        s = end_rim(lambda q: sample_image(E, q), last.c, t, w_exp, lo, hi)
        if s is None:
            raise MeasurementError("strip tip not found (strip may leave the frame)")
    return last.c + s * t


def _rims_end(E, last: Station, w_exp) -> tuple:
    """Window (lo, hi), in strip widths along ``last.t`` from ``last.c``, of a
    translucent strip's end rim: half a width either side of where its two
    long rims end (their darkness, median over a quarter width along the
    axis, falls to half way between the rims' level behind ``last.c`` and the
    paper's level 1.5-2.5 widths beyond). The end rim is a cross rim at the
    end of the long ones; darkness further out (a grid line, compression
    blocks) is paper. (-0.3, 2.0), the whole search, when no such fall is seen.
    """
    t = last.t
    n = np.array([-t[1], t[0]])
    o = np.arange(-1.0 * w_exp, 2.5 * w_exp, 0.25)
    lanes = np.concatenate([sg * 0.5 * last.width + np.array([-1.0, 0.0, 1.0]) for sg in (-1, 1)])
    A = nanmean_rows(sample_image(E, last.c + o[None, :, None] * t + lanes[:, None, None] * n))
    k = max(int(round(0.125 * w_exp / 0.25)), 1)
    A = np.array([finite_median(A[max(i - k, 0):i + k + 1]) for i in range(len(A))])
    inner, outer = finite_median(A[(o < -0.2 * w_exp)]), finite_median(A[o > 1.5 * w_exp])
    if not inner > outer:
        return -0.3, 2.0
    below = np.nonzero((o > -0.3 * w_exp) & (A < 0.5 * (inner + outer)))[0]
    if len(below) == 0 or o[below[0]] > 1.5 * w_exp:
        return -0.3, 2.0
    s_a = o[below[0]] / w_exp
    return max(s_a - 0.5, -0.3), min(s_a + 0.5, 2.0)


def end_axis(stations, n: int = 16):
    """A Station on the strip's end axis: the line fitted through the last ``n``
    station centres, at the last one (a chord of two noisy centres would aim
    the end search sideways)."""
    from .clamp import fit_line
    last = stations[-1]
    if len(stations) < 4:
        return last
    c, d = fit_line(np.array([s.c for s in stations[-n:]]))
    d = d if d @ last.t > 0 else -d
    return Station(c=c + ((last.c - c) @ d) * d, t=d, left=last.left, right=last.right,
                   width=last.width, contrast=last.contrast)


def end_rim(sample, c, t, w_exp, lo: float = -0.3, hi: float = 2.0):
    """Offset (px along ``t`` from ``c``) of a translucent strip's end rim, or None.

    The end face refracts: a dark rim across the band. It is told from a
    grid line crossing the strip (dark across the band *and* beside it) by
    scoring, at every offset ``lo w .. hi w``, the darkness inside the band
    (laterals within 0.3 w of the axis) minus the darkness beside it
    (0.8-1.3 w out on either side); the best score, centroid-refined over
    +-1 px, is the rim (its centre: the tip is read like the long edges,
    on the rims' centres).

    Parameters
    ----------
    sample : callable
        Maps (..., 2) px points to ink-free darkness values (NaN outside).
    c : (2,) px, on the strip's axis near its end.
    t : (2,) unit axis direction towards the tip.
    w_exp : float
        Strip width, px.
    """
    n = np.array([-t[1], t[0]])
    o = np.arange(lo * w_exp, hi * w_exp, 0.25)
    lat_in = np.linspace(-0.3, 0.3, 5) * w_exp
    side = np.linspace(0.8, 1.3, 3) * w_exp
    lat_out = np.concatenate([-side, side])
    def along(lat):
        return nanmean_rows(sample(c + o[None, :, None] * t + lat[:, None, None] * n))
    sc = along(lat_in) - along(lat_out)
    if np.isnan(sc).all():
        return None
    sc = np.nan_to_num(sc, nan=-np.inf)
    k = int(np.argmax(sc))
    base = float(np.median(sc[np.isfinite(sc)]))
    if not sc[k] > base:
        return None
    win = slice(max(k - 4, 0), k + 5)
    wv = np.maximum(sc[win] - base, 0.0)
    return float(o[win] @ wv / wv.sum())
