"""Strip centerline from one image: clamp edge, both long edges, tip (lab frame, mm).

Algorithm (:func:`measure_strip`)
---------------------------------
1. Paper model: a large grey closing + blur of the image (lines and strip
   filled) gives the local paper colour ``P``; the log-darkness
   ``D = 1 - I / P`` (per channel, linear in the covered fraction) is split into the component along the
   grid ink's colour direction (estimated from the darkest line pixels) and
   the rest. The rest, ``E = |D_perp|``, shows the strip, the clamp and a
   translucent strip's refracting rims, but (almost) no grid lines.
2. Clamp: the largest very dark block; its face towards the strip is fitted
   as a straight line from sub-pixel step positions (the clamp edge).
3. March: from the clamp face the strip is followed in steps of ``step_mm``;
   at each station ``E`` is sampled along the normal (bilinear, averaged over
   3 px along the strip), both long edges are located with sub-pixel
   accuracy (opaque strip: half-level crossings of the plateau; translucent
   strip: centroids of the two rim peaks) and their midpoint is a
   centerline point. The march stops where the band fades: the tip is the
   end edge along the last tangent.
   Translucent strip whose rims are lost before 90 % of the free length
   (e.g. hanging along a grid line, whose edges outshine the rims): the
   march is redone on :func:`lightening` -- the strip's lightening of the
   paper with the grid-line pixels (:func:`grid_line_mask`, from the
   camera model) left out -- each station centred by a box match of the
   known thickness; the tip is :func:`tip_translucent` (band end refined
   on the end rim) and the origin a slope-free quadratic at the clamp.
4. Pixels -> paper mm with the :class:`~matcal.video.grid.CameraModel`, then
   the lab frame of docs/internals.md (origin at the clamp edge on the
   mid-line, x away from the clamp / lateral for a decay, y up), taking the
   grid as gravity-aligned (a rotated grid is the ``gravity_tilt`` effect,
   left to the diagnosis).

The result is on the PAPER plane scale: a strip standing in front of the
paper appears enlarged by ``D/(D-h)`` (the ``parallax`` effect, left to the
diagnosis, not corrected here).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, MeasurementError

__all__ = ["StripMeasurement", "measure_strip", "strip_feature", "lightening", "grid_line_mask", "tip_translucent", "find_clamp", "Clamp"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StripMeasurement:
    """A measured strip mid-line.

    Attributes
    ----------
    s_mm : (n,) ndarray, mm
        Arc length along the measured mid-line from the clamp edge.
    centerline_mm : (n, 2) ndarray, mm
        Mid-line in the lab frame (paper-plane scale), first point at the clamp edge.
    confidence : (n,) ndarray
        0..1 per point (edge contrast and width consistency).
    tip_mm : (2,) ndarray, mm
        Tip (end of the mid-line) in the lab frame.
    edges_px : (n, 2, 2) ndarray, px
        The two long-edge points of each station (image px, x/y).
    centerline_px : (n, 2) ndarray, px
    tip_px : (2,) ndarray, px
    clamp_edge_px : (2, 2) ndarray, px
        Two points of the clamp face line (image px).
    origin_px : (2,) ndarray, px
        Clamp edge on the mid-line (lab origin) in the image.
    width_mm : (n,) ndarray, mm
        Apparent strip thickness at each station (paper scale).
    look : str
        ``"opaque"`` or ``"translucent"`` (as detected).
    """

    s_mm: np.ndarray
    centerline_mm: np.ndarray
    confidence: np.ndarray
    tip_mm: np.ndarray
    edges_px: np.ndarray
    centerline_px: np.ndarray
    tip_px: np.ndarray
    clamp_edge_px: np.ndarray
    origin_px: np.ndarray
    width_mm: np.ndarray
    look: str


@dataclass(frozen=True)
class Clamp:
    """Clamp block found in an image: face line ``p0 + t * d`` (px) and outward normal."""

    p0: np.ndarray       # (2,) px, a point on the face
    d: np.ndarray        # (2,) unit direction along the face
    normal: np.ndarray   # (2,) unit, pointing away from the block (towards the strip)
    box: tuple           # (x, y, w, h) px bounding box of the block


# ---------------------------------------------------------------- feature image
def strip_feature(image, pitch_px: float, strip_px: float) -> tuple:
    """Ink-free darkness ``E``, brightness relative to paper ``V`` and the raw
    brightest channel ``M``, each (h, w) float32.

    Parameters
    ----------
    image : (h, w, 3) uint8 BGR
    pitch_px : float
        Grid pitch in px (sizes the line filter).
    strip_px : float
        Expected strip thickness in px (the paper model must fill it).
    """
    img = image.astype(np.float32)
    paper, n = paper_model(img, pitch_px, strip_px)
    mx = img.max(axis=2)
    D = 1.0 - (img + 1.0) / (paper + 1.0)      # linear in coverage (blurred edges)
    perp = D - (D @ n)[..., None] * n
    E = np.sqrt(np.sum(perp * perp, axis=2))
    V = img.max(axis=2) / np.maximum(paper.max(axis=2), 1.0)
    return E.astype(np.float32), V.astype(np.float32), mx


def paper_model(img, pitch_px: float, strip_px: float):
    """Local paper colour (lines, strip filled; clamp left out) and the ink direction.

    Parameters
    ----------
    img : (h, w, 3) float32 BGR

    Returns
    -------
    paper : (h, w, 3) float32
    ink : (3,) unit colour direction of the grid ink in ``1 - I/P`` space
    """
    import cv2
    k = int(max(2.5 * strip_px, 2.2 * pitch_px, 9)) | 1
    paper = cv2.morphologyEx(img, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_RECT, (k, k)))
    mx = img.max(axis=2)
    w = (mx > 0.4 * float(np.percentile(mx, 95))).astype(np.float32)   # not the clamp
    num = cv2.GaussianBlur(paper * w[..., None], (0, 0), k / 4.0)
    den = cv2.GaussianBlur(w, (0, 0), k / 4.0)[..., None]
    paper = np.where(den > 1e-3, num / np.maximum(den, 1e-3), paper).astype(np.float32)
    D = 1.0 - (img + 1.0) / (paper + 1.0)
    return paper, _ink_direction(D, img, paper).astype(np.float32)


def _ink_direction(D, img, paper) -> np.ndarray:
    """Unit colour direction of the grid ink in log-darkness space (PCA of line pixels)."""
    bright = img.max(axis=2) > 0.6 * paper.max(axis=2)
    Dn = np.linalg.norm(D, axis=2)
    cand = bright & (Dn > 0.05)
    if cand.sum() < 100:
        return np.ones(3) / np.sqrt(3.0)
    v = D[cand & (Dn > np.percentile(Dn[cand], 80))]
    v = v[:: max(1, len(v) // 20000)]
    _, vecs = np.linalg.eigh(v.T @ v)
    n = vecs[:, -1]
    return n * np.sign(n.sum())


# ---------------------------------------------------------------- clamp
def find_clamp(M, side: str, min_area_px: float) -> Clamp:
    """Largest dark block and its face towards the strip.

    Parameters
    ----------
    M : (h, w) ndarray
        Brightest colour channel of the image (dark block: < 40 % of the paper level).
    side : {"left", "right", "top"}
        Where the clamp is (``spec.setup.clamp_side``).
    min_area_px : float
        Smallest accepted block area, px^2.
    """
    import cv2
    Mn = M / float(np.percentile(M, 95))
    dark = (Mn < 0.4).astype(np.uint8)
    dark = cv2.morphologyEx(dark, cv2.MORPH_OPEN, np.ones((5, 5), np.uint8))
    n, lab, stats, _ = cv2.connectedComponentsWithStats(dark)
    if n < 2:
        raise MeasurementError("clamp block not found (no large dark region in the frame)")
    big = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    x, y, w, h, area = stats[big]
    if area < min_area_px:
        raise MeasurementError("clamp block not found (dark region too small)")
    blk = lab == big
    normal = {"left": np.array([1.0, 0.0]), "right": np.array([-1.0, 0.0]),
              "top": np.array([0.0, 1.0])}[side]
    pts = _face_points(Mn, blk, normal, (x, y, w, h))
    if len(pts) < 6:
        raise MeasurementError("clamp edge not found (face of the dark block not visible)")
    p0, d = _fit_line(pts)
    if d @ np.array([-normal[1], normal[0]]) < 0:
        d = -d
    nrm = np.array([d[1], -d[0]])
    nrm = nrm if nrm @ normal > 0 else -nrm
    return Clamp(p0=p0, d=d, normal=nrm, box=(int(x), int(y), int(w), int(h)))


def _face_points(V, blk, normal, box):
    """Sub-pixel positions of the dark->paper step on the block's face, (m, 2) px."""
    x, y, w, h = box
    horiz = abs(normal[0]) > 0.5
    Vt = V if horiz else V.T
    bt = blk if horiz else blk.T
    lo, hi = (y, y + h) if horiz else (x, x + w)
    pts = []
    for r in range(lo + 2, hi - 2):
        cols = np.nonzero(bt[r])[0]
        if len(cols) == 0:
            continue
        edge = cols.max() if (normal[0] if horiz else normal[1]) > 0 else cols.min()
        step = 1 if (normal[0] if horiz else normal[1]) > 0 else -1
        prof = Vt[r, np.clip(edge + step * np.arange(-6, 10), 0, Vt.shape[1] - 1)]
        inside, outside = np.median(prof[:4]), np.median(prof[-5:])
        if outside - inside < 0.3:
            continue                     # strip or another object beyond the face
        half = 0.5 * (inside + outside)
        k = np.nonzero(prof >= half)[0]
        if len(k) == 0 or k[0] == 0:
            continue
        k = k[0]
        f = (half - prof[k - 1]) / (prof[k] - prof[k - 1])
        pos = edge + step * (k - 6 - 1 + f)
        pts.append((pos, r) if horiz else (r, pos))
    return np.array(pts, float)


def _fit_line(pts):
    """Robust total-least-squares line through points: (point, unit direction)."""
    keep = np.ones(len(pts), bool)
    for _ in range(3):
        c = pts[keep].mean(axis=0)
        _, _, vt = np.linalg.svd(pts[keep] - c)
        d = vt[0]
        dist = np.abs((pts - c) @ np.array([-d[1], d[0]]))
        sig = max(1.4826 * np.median(dist[keep]), 0.05)
        keep = dist < 3 * sig
    return c, d


# ---------------------------------------------------------------- profiles
def _sample(E, pts):
    """Bilinear samples of E at (m, 2) px points (outside -> nan)."""
    import cv2
    m = pts.reshape(-1, 1, 2).astype(np.float32)
    out = cv2.remap(E, m[..., 0], m[..., 1], cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    return out.reshape(pts.shape[:-1])


def _normal_profile(E, p, t, half_px, step=0.25, along=(-2.0, -1.0, 0.0, 1.0, 2.0)):
    """E along the normal of direction t through p, averaged along t: (offsets, values)."""
    n = np.array([-t[1], t[0]])
    o = np.arange(-half_px, half_px + step / 2, step)
    pts = p + o[None, :, None] * n + np.asarray(along)[:, None, None] * t
    return o, np.nanmean(_sample(E, pts), axis=0) if len(along) > 1 else _sample(E, pts)[0]


def _edges_opaque(o, v, w_exp):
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


def _edges_rims(o, v, w_exp):
    """The two rim peaks of a translucent strip -> (left, right, contrast) or None.

    The pair of local maxima whose spacing is closest to the expected width
    (0.7-1.2 ``w_exp``) and whose weaker peak is strongest wins; each peak is
    then refined to its centroid.
    """
    outer = v[np.abs(o) > 0.8 * w_exp]
    if len(outer) < 4 or np.isnan(v).any():
        return None
    base = np.median(outer)
    pk = np.nonzero((v[1:-1] > v[:-2]) & (v[1:-1] >= v[2:]))[0] + 1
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
        wv = np.maximum(v[win] - base, 0.0)
        res.append(float(o[win] @ wv / wv.sum()) if wv.sum() > 0 else float(o[k]))
    return res[0], res[1], float(score[i, j] - base)


# ---------------------------------------------------------------- march
@dataclass
class _Station:
    c: np.ndarray        # centre px
    t: np.ndarray        # unit tangent
    left: np.ndarray     # edge points px
    right: np.ndarray
    width: float         # px
    contrast: float


def _edges_box(o, v, w_exp):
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


_BAND_MIN_CON = 0.35


def grid_line_mask(image, camera, strip_px: float, depth: float = 0.03,
                   shifts_mm=(-20.0, -10.0, 10.0, 20.0)) -> np.ndarray:
    """Pixels on a grid line, (h, w) bool, found without looking at the strip.

    The grid repeats every major pitch (10 mm): the median of the image
    shifted by whole major pitches along u (paper mm, through the camera
    model) is the paper with its lines but without a (hanging, narrow)
    strip. Its blue + red brightness more than ``depth`` below the local
    paper level marks the line pixels, also where the strip covers them.

    Parameters
    ----------
    image : (h, w, 3) uint8 BGR
    camera : CameraModel
    strip_px : float
        Strip thickness, px (sizes the paper-level window).
    """
    import cv2
    h, w = image.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    uv = camera.px_to_mm(np.column_stack([xx.ravel(), yy.ravel()]))
    br = image[..., 0].astype(np.float32) + image[..., 2]
    stack = []
    for du in shifts_mm:
        q = camera.mm_to_px(uv + np.array([du * camera.pitch_mm, 0.0])).astype(np.float32)
        sh = cv2.remap(br, q[:, 0].reshape(h, w), q[:, 1].reshape(h, w), cv2.INTER_LINEAR,
                       borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
        stack.append(np.where(np.isfinite(sh), sh, br))     # outside the frame: unshifted
    B = np.median(np.stack(stack), axis=0)
    k = int(3 * strip_px) | 1
    med = cv2.medianBlur(np.clip(B / 2, 0, 255).astype(np.uint8), k).astype(np.float32) * 2
    return B < (1.0 - depth) * med


def lightening(image, strip_px: float, green_dn: float = 8.0, sigma_px: float = 1.5,
               grow_px: int = 0, dark: float = 0.03, line_mask=None) -> np.ndarray:
    """How much brighter than the local paper the non-ink pixels are, (h, w) float32.

    A white translucent strip lightens the blue + red channels of the paper
    between the grid lines; the green ink darkens them. ``L = (B + R) / m - 1``
    with ``m`` the median of ``B + R`` over a window of three strip widths
    (the paper level). Pixels that are ink (greener than the local median
    by more than ``green_dn``, which a 55 %-opaque strip does not hide) or
    dark (``L < -0.08``: lines, refracting rims) are left out and filled by
    a normalised Gaussian average (``sigma_px``). A grid line parallel to the
    strip therefore does not compete with it.

    Parameters
    ----------
    image : (h, w, 3) uint8 BGR
    strip_px : float
        Expected strip thickness, px.
    """
    import cv2
    img = image.astype(np.float32)
    br = img[..., 0] + img[..., 2]
    k = int(3 * strip_px) | 1
    med = cv2.medianBlur(np.clip(br / 2, 0, 255).astype(np.uint8), k).astype(np.float32) * 2
    L = br / np.maximum(med, 1.0) - 1.0
    g = img[..., 1] - 0.5 * br
    g = g - cv2.medianBlur(np.clip(g + 128, 0, 255).astype(np.uint8), k).astype(np.float32) + 128
    ink = (g >= green_dn) if line_mask is None else line_mask
    wt = (~ink & (L > -dark)).astype(np.uint8)
    if grow_px > 0:                    # partly covered pixels next to the ink too
        wt = cv2.erode(wt, np.ones((2 * grow_px + 1,) * 2, np.uint8))
    wt = wt.astype(np.float32)
    out = np.zeros_like(L)
    for sig in (4.0 * sigma_px, sigma_px):   # wide fill for gaps, fine where there are data
        num = cv2.GaussianBlur(L * wt, (0, 0), sig)
        den = cv2.GaussianBlur(wt, (0, 0), sig)
        out = np.where(den > 0.15, num / np.maximum(den, 0.15), out)
    return out.astype(np.float32)


def _measure_at(E, p, t, w_exp, look):
    o, v = _normal_profile(E, p, t, 1.6 * w_exp)
    r = {"opaque": _edges_opaque, "box": _edges_box}.get(look, _edges_rims)(o, v, w_exp)
    if r is None:
        return None
    lo, hi, con = r
    n = np.array([-t[1], t[0]])
    return _Station(c=p + 0.5 * (lo + hi) * n, t=t, left=p + lo * n, right=p + hi * n,
                    width=hi - lo, contrast=float(con))


def _detect_look(E, p, t, w_exp) -> str:
    o, v = _normal_profile(E, p, t, 1.6 * w_exp)
    inner = np.nanmedian(v[np.abs(o) < 0.25 * w_exp])
    outer = np.nanmedian(v[np.abs(o) > 0.8 * w_exp])
    peak = np.nanmax(v[np.abs(o) < 0.8 * w_exp])
    return "opaque" if inner - outer > 0.55 * (peak - outer) else "translucent"


def _march(E, start, t0, w_exp, step_px, look, max_len_px, max_miss: int = 3, tan_k: int = 3,
           min_con: float = 0.5):
    """Follow the strip from ``start`` along ``t0``; returns the list of stations.

    The march direction is the chord over the last ``tan_k`` stations; a
    station counts when its contrast exceeds ``min_con`` times the median.
    """
    st = _measure_at(E, start, t0, w_exp, look)
    if st is None or st.contrast <= 0 or not (0.5 < st.width / w_exp < 1.8):
        raise MeasurementError("strip not found at the clamp edge")
    out = [st]
    misses = 0
    h, w = E.shape
    p = st.c
    while len(out) * step_px < max_len_px:
        last = out[-1]
        t = last.t
        if len(out) >= 3:
            d = out[-1].c - out[-min(len(out), tan_k)].c
            t = d / np.linalg.norm(d)
        p = (last.c if misses == 0 else p) + step_px * t
        margin = 0.6 * w_exp
        if not (margin < p[0] < w - 1 - margin and margin < p[1] < h - 1 - margin):
            raise MeasurementError("strip leaves the frame before its tip")
        st = _measure_at(E, p, t, w_exp, look)
        con_ref = np.median([s.contrast for s in out])
        wid_ref = np.median([s.width for s in out[-10:]])
        nrm = np.array([-t[1], t[0]])
        good = (st is not None and st.contrast > min_con * con_ref
                and 0.7 < st.width / wid_ref < 1.35
                and abs((st.c - p) @ nrm) < 0.3 * wid_ref)     # no sideways jump
        if not good:
            misses += 1
            if misses >= max_miss:
                break
            continue
        misses = 0
        d = st.c - last.c                 # tangent from the new centre
        st.t = d / np.linalg.norm(d)
        out.append(st)
    return out


def _tip(E, last: _Station, w_exp, look):
    """Sub-pixel tip along the last tangent (opaque: half level; translucent: end rim)."""
    t = last.t
    n = np.array([-t[1], t[0]])
    o = np.arange(-1.0 * w_exp, 3.0 * w_exp, 0.25)
    lat = np.linspace(-0.25, 0.25, 5) * last.width
    pts = last.c + o[None, :, None] * t + lat[:, None, None] * n
    v = np.nanmean(_sample(E, pts), axis=0)
    inner = np.nanmedian(v[o < 0])
    outer = np.nanmedian(v[o > 2.2 * w_exp])
    if look == "opaque":
        half = 0.5 * (inner + outer)
        k = np.nonzero((o > 0) & (v < half))[0]
        if len(k) == 0:
            raise MeasurementError("strip tip not found (strip may leave the frame)")
        k = k[0]
        f = (v[k - 1] - half) / (v[k - 1] - v[k])
        s = o[k - 1] + f * 0.25
    else:
        sel = o > -0.3 * w_exp
        k = np.nonzero(sel)[0][np.argmax(v[sel])]
        win = slice(max(k - 6, 0), k + 7)
        wv = np.maximum(v[win] - outer, 0.0)
        s = float(o[win] @ wv / wv.sum()) if wv.sum() > 0 else o[k]
    return last.c + s * t


def tip_translucent(sample_L, sample_E, c, d, w_exp):
    """Tip of a translucent strip along the axis ``c + s d`` (px) -> (2,) px or None.

    The lightened band (``sample_L``, see :func:`lightening`) ends where it
    falls to half its plateau (coarse end ``s_L``); the end rim is the peak
    of the ink-free darkness (``sample_E``) within ``s_L - 0.3 w .. s_L + 0.6 w``
    (centroid-refined). Both samplers map (..., 2) px points to values.
    """
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(d))):
        return None
    n = np.array([-d[1], d[0]])
    o = np.arange(-2.0 * w_exp, 3.0 * w_exp, 0.25)
    lat = np.linspace(-0.25, 0.25, 5) * w_exp
    pts = c + o[None, :, None] * d + lat[:, None, None] * n
    vL = sample_L(pts).mean(axis=0)
    if np.isnan(vL).any():
        return None                    # the end region leaves the frame
    inner, outer = np.median(vL[o < 0]), np.median(vL[o > 2.0 * w_exp])
    half = 0.5 * (inner + outer)
    k = np.nonzero((o > -0.5 * w_exp) & (vL < half))[0]
    if inner - outer <= 0 or len(k) == 0 or k[0] == 0:
        return None
    k = k[0]
    sL = o[k - 1] + 0.25 * (vL[k - 1] - half) / (vL[k - 1] - vL[k])
    vE = sample_E(pts).mean(axis=0)
    sel = np.nonzero((o > sL - 0.3 * w_exp) & (o < sL + 0.6 * w_exp))[0]
    if len(sel) == 0 or np.isnan(vE).any():
        return None
    j = sel[np.argmax(vE[sel])]
    base = np.nanmedian(vE[o > sL + 1.0 * w_exp])
    win = slice(max(j - 4, 0), j + 5)
    wv = np.maximum(vE[win] - base, 0.0)
    s = float(o[win] @ wv / wv.sum()) if wv.sum() > 0 else o[j]
    return c + s * d


# ---------------------------------------------------------------- lab frame
def lab_axes(side: str) -> np.ndarray:
    """Paper (u right, v up) -> lab (x, y) linear map for a clamp side, (2, 2)."""
    return np.diag([-1.0, 1.0]) if side == "right" else np.eye(2)


def _to_lab(camera, pts_px, origin_px, side):
    mm = camera.px_to_mm(pts_px) - camera.px_to_mm(origin_px[None])[0]
    return mm @ lab_axes(side).T


def _arclength(xy):
    """Cumulative polyline length, mm."""
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])


# ---------------------------------------------------------------- entry point
def measure_strip(image, camera, spec, step_mm: float = 0.5, look: str | None = None,
                  feature=None) -> StripMeasurement:
    """Measure the strip's mid-line in one image.

    Parameters
    ----------
    image : (h, w, 3) ndarray, uint8 BGR
    camera : CameraModel
        From :func:`matcal.video.grid.calibrate_grid` (same camera and size).
    spec : Specimen
        Thickness and free length (expected sizes), ``setup.clamp_side``.
    step_mm : float
        Station spacing along the strip, mm.
    look : {"opaque", "translucent"}, optional
        Strip appearance; detected from the first station when None.
    feature : (E, V, M) tuple, optional
        Pre-computed :func:`strip_feature` output (for speed in loops).

    Returns
    -------
    StripMeasurement
        Lab frame, paper-plane scale (parallax not corrected).

    Raises
    ------
    MeasurementError
        Clamp or strip not found, or the strip leaves the frame.
    """
    img = np.asarray(image)
    if img.ndim != 3 or img.dtype != np.uint8:
        raise InputError("measure_strip needs a BGR uint8 image")
    if tuple(camera.image_size) != (img.shape[1], img.shape[0]):
        raise InputError("image size differs from the calibrated camera's")
    mmpp = camera.mm_per_px
    w_exp = spec.geometry.thickness_mm / mmpp
    E, _, M = feature if feature is not None else strip_feature(img, camera.pitch_mm / mmpp, w_exp)
    side = spec.setup.clamp_side
    clamp = find_clamp(M, side, min_area_px=(2.0 / mmpp) ** 2)
    start, t0 = _start_point(E, clamp, w_exp)
    lk = look or _detect_look(E, start, t0, w_exp)
    free_px = spec.geometry.free_length_mm / mmpp
    stations = _march(E, start, t0, w_exp, step_mm / mmpp, lk, 1.1 * free_px)
    band = lk == "translucent" and len(stations) * step_mm / mmpp < 0.9 * free_px
    if band:        # rims lost (e.g. along a grid line): follow the lightened band instead
        L = lightening(img, w_exp, line_mask=grid_line_mask(img, camera, w_exp))
        stations = _march(L, start, t0, w_exp, step_mm / mmpp, "box", 1.1 * free_px,
                          max_miss=6, tan_k=9, min_con=_BAND_MIN_CON)
        con = np.array([s.contrast for s in stations])
        while len(stations) > 12 and stations[-1].contrast < 0.6 * np.median(con):
            stations.pop()
        c, d = _fit_line(np.array([s.c for s in stations[-16:]]))
        d = d if d @ stations[-1].t > 0 else -d
        c = c + ((stations[-1].c - c) @ d) * d
        stations[-1].t = d
        tip_px = tip_translucent(lambda q: _sample(L, q), lambda q: _sample(E, q), c, d, w_exp)
        if tip_px is None:
            raise MeasurementError("strip tip not found (strip may leave the frame)")
    else:
        tip_px = _tip(E, stations[-1], w_exp, lk)
    while len(stations) > 2 and (stations[-1].c - tip_px) @ stations[-1].t > -0.25 * w_exp:
        stations.pop()                    # stations on the end face itself or beyond the tip
    origin = _origin(clamp, stations, clamped=band)
    c_px = np.vstack([origin, _smooth([s.c for s in stations]), tip_px])
    edges = np.array([[s.left, s.right] for s in stations])
    edges = np.vstack([edges[:1], edges, edges[-1:]])
    con = np.array([s.contrast for s in stations])
    wid = np.array([s.width for s in stations])
    conf = np.clip(con / np.median(con), 0, 1) * np.clip(1 - np.abs(wid / np.median(wid) - 1), 0, 1)
    conf = np.concatenate([[conf[0]], conf, [conf[-1]]])
    xy = _to_lab(camera, c_px, origin, side)
    s_mm = _arclength(xy)
    if s_mm[-1] < 0.6 * spec.geometry.free_length_mm:
        raise MeasurementError(f"strip not found: only {s_mm[-1]:.1f} mm of the "
                               f"{spec.geometry.free_length_mm:g} mm free length could be followed")
    e_mm = camera.px_to_mm(edges.reshape(-1, 2)).reshape(-1, 2, 2)
    width_mm = np.hypot(*(e_mm[:, 1] - e_mm[:, 0]).T)
    return StripMeasurement(s_mm=s_mm, centerline_mm=xy, confidence=conf,
                            tip_mm=xy[-1].copy(), edges_px=edges, centerline_px=c_px,
                            tip_px=tip_px, clamp_edge_px=np.array([clamp.p0, clamp.p0 + 10 * clamp.d]),
                            origin_px=origin, width_mm=width_mm, look=lk)


def _start_point(E, clamp: Clamp, w_exp):
    """First station just outside the clamp face, centred on the strip band.

    The line parallel to the face (within the face's extent) is probed every
    quarter strip width; at each probe the band is measured as opaque and as
    translucent, and the best-contrast band of plausible width wins.
    """
    x, y, bw, bh = clamp.box
    corners = np.array([[x, y], [x + bw, y], [x, y + bh], [x + bw, y + bh]], float)
    along = (corners - clamp.p0) @ clamp.d
    span = np.arange(along.min(), along.max(), 0.5)
    pts = clamp.p0 + 1.0 * w_exp * clamp.normal + span[:, None] * clamp.d
    h, w = E.shape
    inside = (pts[:, 0] > 1) & (pts[:, 0] < w - 2) & (pts[:, 1] > 1) & (pts[:, 1] < h - 2)
    pts = pts[inside]
    if len(pts) < 4:
        raise MeasurementError("strip not found at the clamp edge")
    best = None
    for j in range(0, len(pts), max(1, int(0.5 * w_exp))):     # probe every w/4 px
        for look in ("opaque", "translucent"):
            st = _measure_at(E, pts[j], clamp.normal, w_exp, look)
            if st is None or not (0.6 < st.width / w_exp < 1.4):
                continue
            st = _measure_at(E, st.c, clamp.normal, w_exp, look) or st
            score = st.contrast * (1 - abs(st.width / w_exp - 0.95))
            if best is None or score > best[0]:
                best = (score, st.c)
    if best is None:
        raise MeasurementError("strip not found at the clamp edge")
    return best[1], clamp.normal


def _smooth(pts, window: int = 9):
    """Savitzky-Golay (cubic) smoothing of station centres along the strip, (n, 2) px.

    Over ``window`` stations (4 mm at the default step) a cubic follows the
    bent strip exactly to third order; it averages the edge noise of each
    station. The end stations use the cubic fitted to the first/last window.
    """
    p = np.asarray(pts, float)
    n, h = len(p), window // 2
    if n < window:
        return p
    k = np.arange(-h, h + 1, dtype=float)
    V = np.vander(k, 4, increasing=True)               # (window, 4)
    P = np.linalg.pinv(V)                              # coefficients from samples
    out = np.empty_like(p)
    for i in range(2):
        out[h:n - h, i] = np.convolve(p[:, i], P[0][::-1], mode="valid")
        out[:h, i] = V[:h] @ (P @ p[:window, i])
        out[n - h:, i] = V[h + 1:] @ (P @ p[n - window:, i])
    return out


def _origin(clamp: Clamp, stations, clamped: bool = False):
    """Clamp edge on the mid-line: the first stations' lateral offset from the
    face, fitted as a quadratic in the distance from the face, at distance 0.

    ``clamped``: the quadratic has no linear term (the strip leaves the clamp
    along the face normal), fitted over the first 20 stations -- for noisy
    (translucent) station centres.
    """
    pts = np.array([s.c for s in stations[:20 if clamped else 10]])
    rel = pts - clamp.p0
    a = rel @ clamp.normal          # distance from the face
    b = rel @ clamp.d               # position along the face
    if clamped and len(pts) >= 5:
        A = np.column_stack([np.ones_like(a), a * a])
        return clamp.p0 + np.linalg.lstsq(A, b, rcond=None)[0][0] * clamp.d
    deg = 2 if len(pts) >= 5 else (1 if len(pts) >= 2 else 0)
    b0 = np.polyval(np.polyfit(a, b, deg), 0.0) if deg else b[0]
    return clamp.p0 + b0 * clamp.d
