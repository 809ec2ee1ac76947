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

Modules: :mod:`matcal.video.cover` (grid visibility), :mod:`matcal.video.clamp`
and :mod:`matcal.video.root` (step 2), :mod:`matcal.video.march`
(step 3: stations, edge finders, tip), :mod:`matcal.video.translucent`
(step 3, the lightened-band path); this module holds the feature image
(step 1), the lab frame (step 4) and :func:`measure_strip`.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, MeasurementError
from .clamp import Clamp, clamp_origin, find_clamp
from .cover import channel_max, channel_sumsq, paper_view
from .march import detect_look, end_axis, march, tip_end
from .root import find_root
from .translucent import follow_band, grid_line_mask, lightening, tip_translucent

__all__ = ["StripMeasurement", "StripScene", "strip_scene", "measure_strip", "strip_feature", "lightening", "grid_line_mask", "tip_translucent", "find_clamp", "Clamp"]

log = logging.getLogger(__name__)

#: the longest a strip can appear on the paper scale, in free lengths: magnified by
#: parallax (a strip at depth h before the paper, camera at D: D/(D-h); 1.25 for
#: h = D/5, beyond any admissible parallax of matcal.diagnose.registry); longer is
#: not the strip (e.g. a march that ran along a grid line).
MAX_APPARENT_LENGTH = 1.25
#: a translucent strip followed with the major lines masked has stations over at least
#: this share of its length: each family of major lines (pitch P) hides a strip of
#: thickness w over at most (w + line)/P of it, ~0.25 for a 2 mm strip on 10 mm lines.
MIN_RIM_COVER = 0.5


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
    band : bool
        True when a translucent strip's rims were lost and it was followed on
        its lightened band (:func:`matcal.video.translucent.follow_band`).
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
    band: bool = False


@dataclass(frozen=True)
class StripScene:
    """What stays put while the strip moves: paper view, clamp block, paper model.

    With the camera and the clamp fixed (a sag video: the camera model is
    already fitted on the first frame only) these hold for every frame;
    :func:`measure_strip` then reuses them instead of finding them again.

    Attributes
    ----------
    view : PaperView        :func:`matcal.video.cover.paper_view` of the frame
    clamp : Clamp           the block and its face (:func:`matcal.video.clamp.find_clamp`)
    paper : (h, w, 3) float32 ndarray or None
        Paper model of the frame (:func:`paper_model`, clamp painted); None:
        each frame gets its own.
    ink : (3,) ndarray or None
        The grid ink's colour direction belonging to ``paper``.
    """

    view: object
    clamp: Clamp
    paper: np.ndarray = None
    ink: np.ndarray = None


def strip_scene(image, camera, spec, paper: bool = True) -> StripScene:
    """The :class:`StripScene` of one image (a video's first frame), for :func:`measure_strip`.

    Parameters
    ----------
    image : (h, w, 3) uint8 BGR
    camera : CameraModel
    spec : Specimen
    paper : bool
        Also keep the paper model (reused by later frames; static lighting).
    """
    img = np.asarray(image)
    mmpp = camera.mm_per_px
    w_exp = spec.geometry.thickness_mm / mmpp
    view = paper_view(img, camera)
    clamp = find_clamp(img, view, spec.setup.clamp_side, w_exp, camera.pitch_mm / mmpp,
                       min_area_px=(2.0 / mmpp) ** 2, camera=camera)
    if not paper:
        return StripScene(view, clamp)
    pm, ink = paper_model(_painted(img, clamp.mask, view.paper_bgr, w_exp),
                          camera.pitch_mm / mmpp, w_exp)
    return StripScene(view, clamp, pm, ink)


# ---------------------------------------------------------------- feature image
def strip_feature(image, pitch_px: float, strip_px: float, clamp=None, paper_bgr=None,
                  paper=None) -> tuple:
    """Ink-free darkness ``E``, brightness relative to paper ``V`` and the raw
    brightest channel ``M``, each (h, w) float32.

    Parameters
    ----------
    image : (h, w, 3) uint8 BGR
    pitch_px : float
        Grid pitch in px (sizes the line filter).
    strip_px : float
        Expected strip thickness in px (the paper model must fill it).
    clamp : (h, w) bool ndarray, optional
        The clamp block; painted with ``paper_bgr`` before the paper model
        so that a block brighter than the paper does not bleed into it.
    paper : ((h, w, 3) float32, (3,)) tuple, optional
        Paper model and ink direction of an earlier frame of the same view
        (:attr:`StripScene.paper`, :attr:`StripScene.ink`), used instead of
        this image's own.
    """
    img = image.astype(np.float32)
    if paper is not None:
        paper, n = paper
    elif clamp is not None and paper_bgr is not None:
        paper, n = paper_model(_painted(img, clamp, paper_bgr, strip_px), pitch_px, strip_px)
    else:
        paper, n = paper_model(img, pitch_px, strip_px)
    mx = channel_max(img)
    D = 1.0 - (img + 1.0) / (paper + 1.0)      # linear in coverage (blurred edges)
    perp = D - (D @ n)[..., None] * n
    E = np.sqrt(channel_sumsq(perp))
    V = mx / np.maximum(channel_max(paper), 1.0)
    return E.astype(np.float32), V.astype(np.float32), mx


def _painted(img, clamp, paper_bgr, strip_px: float) -> np.ndarray:
    """(h, w, 3) float32 copy of ``img`` with the clamp block (grown by a strip
    width) painted in the paper colour ``paper_bgr``."""
    import cv2
    k = int(max(strip_px, 3)) | 1
    grown = cv2.dilate(clamp.astype(np.uint8), np.ones((k, k), np.uint8)) > 0
    img_p = np.array(img, np.float32)
    img_p[grown] = np.asarray(paper_bgr, np.float32)
    return img_p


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
    mx = channel_max(img)
    w = (mx > 0.4 * float(np.percentile(mx, 95))).astype(np.float32)   # not the clamp
    num = cv2.GaussianBlur(paper * w[..., None], (0, 0), k / 4.0)
    den = cv2.GaussianBlur(w, (0, 0), k / 4.0)[..., None]
    paper = np.where(den > 1e-3, num / np.maximum(den, 1e-3), paper).astype(np.float32)
    D = 1.0 - (img + 1.0) / (paper + 1.0)
    return paper, _ink_direction(D, img, paper).astype(np.float32)


def _ink_direction(D, img, paper) -> np.ndarray:
    """Unit colour direction of the grid ink in log-darkness space (PCA of line pixels)."""
    bright = channel_max(img) > 0.6 * channel_max(paper)
    Dn = np.sqrt(channel_sumsq(D))
    cand = bright & (Dn > 0.05)
    if cand.sum() < 100:
        return np.ones(3) / np.sqrt(3.0)
    v = D[cand & (Dn > np.percentile(Dn[cand], 80))]
    v = v[:: max(1, len(v) // 20000)]
    _, vecs = np.linalg.eigh(v.T @ v)
    n = vecs[:, -1]
    return n * np.sign(n.sum())


def major_line_pixels(view, mm_per_px: float, half_mm: float = 0.3) -> np.ndarray:
    """1 on pixels within ``half_mm`` (at least 2 px) of a predicted major grid line, (h, w) float32.

    A major line's ink differs in colour from the minor lines' (darker,
    more saturated), so part of it survives the ink projection of ``E``.
    """
    r = max(2.0, half_mm / mm_per_px)
    return (view.major_dist.min(axis=0) < r).astype(np.float32)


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
                  feature=None, scene: StripScene | None = None) -> StripMeasurement:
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
    scene : StripScene, optional
        Paper view, clamp (and paper model) of an earlier frame of the same
        fixed camera and clamp (:func:`strip_scene`), reused (a sag video).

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
    pitch_px = camera.pitch_mm / mmpp
    side = spec.setup.clamp_side
    scene = scene if scene is not None else strip_scene(img, camera, spec, paper=False)
    view, clamp = scene.view, scene.clamp
    E, _, M = feature if feature is not None else strip_feature(
        img, pitch_px, w_exp, clamp=clamp.mask, paper_bgr=view.paper_bgr,
        paper=None if scene.paper is None else (scene.paper, scene.ink))
    start, t0 = find_root(E, clamp, w_exp, skip=major_line_pixels(view, mmpp))
    free_px = spec.geometry.free_length_mm / mmpp
    lk, stations = _march_look(E, start, t0, w_exp, step_mm / mmpp, free_px, look)
    tip_px = _rim_tip(E, stations, w_exp, lk)
    band = lk == "translucent" and (tip_px is None or _reach_px(clamp, stations, tip_px)
                                    < 0.9 * free_px)
    if band:        # rims lost at a line crossing: follow them with the major lines masked
        masked = _masked_rims(E, major_line_pixels(view, mmpp), clamp, start, t0, w_exp,
                              step_mm / mmpp, free_px)
        if masked is not None:
            (stations, tip_px), band = masked, False
    if band:        # rims lost (e.g. along a grid line): follow the lightened band instead
        stations, tip_px = follow_band(img, camera, E, start, t0, w_exp, step_mm / mmpp,
                                       1.1 * free_px)
    while len(stations) > 2 and (stations[-1].c - tip_px) @ stations[-1].t > -0.25 * w_exp:
        stations.pop()                    # stations on the end face itself or beyond the tip
    origin = clamp_origin(clamp, stations, clamped=band, root_dir=t0)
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
    if s_mm[-1] > MAX_APPARENT_LENGTH * spec.geometry.free_length_mm:
        raise MeasurementError(f"strip not found: {s_mm[-1]:.1f} mm followed, longer than the "
                               f"{spec.geometry.free_length_mm:g} mm free length can appear")
    e_mm = camera.px_to_mm(edges.reshape(-1, 2)).reshape(-1, 2, 2)
    width_mm = np.hypot(*(e_mm[:, 1] - e_mm[:, 0]).T)
    return StripMeasurement(s_mm=s_mm, centerline_mm=xy, confidence=conf,
                            tip_mm=xy[-1].copy(), edges_px=edges, centerline_px=c_px,
                            tip_px=tip_px, clamp_edge_px=np.array([clamp.p0, clamp.p0 + 10 * clamp.d]),
                            origin_px=origin, width_mm=width_mm, look=lk, band=bool(band))


def _march_look(E, start, t0, w_exp, step_px, free_px, look=None):
    """(look, stations) of the march from the root: ``look``, else the detected one;
    when that march ends before 90 % of the free length, the other look is
    marched too and the longer march wins (the look is what follows the strip)."""
    lk = look or detect_look(E, start, t0, w_exp)
    if look is not None:
        return lk, march(E, start, t0, w_exp, step_px, lk, 1.1 * free_px)
    stations = march(E, start, t0, w_exp, step_px, lk, 1.1 * free_px)
    if len(stations) * step_px >= 0.9 * free_px:
        return lk, stations
    other = "translucent" if lk == "opaque" else "opaque"
    try:
        alt = march(E, start, t0, w_exp, step_px, other, 1.1 * free_px)
    except MeasurementError:
        return lk, stations
    return (other, alt) if len(alt) > len(stations) else (lk, stations)


def _masked_rims(E, lines, clamp, start, t0, w_exp, step_px, free_px):
    """(stations, tip) of a translucent strip followed on its rims with the major grid
    lines masked, or None when that does not reach 90 % of the free length.

    Where a line crosses the strip at a shallow angle its residual beside a
    faint rim mimics a rim pair, and one crossing just past the tip an end
    rim: on ``E`` with the line pixels masked (:func:`_masked`) the march
    coasts across the crossing (:func:`matcal.video.march.march` with
    ``lines``) and the end rim is read off the lines. A march that ran along
    a line (most centres on it), or whose stations cover less than
    :data:`MIN_RIM_COVER` of the length it claims, is not the strip.
    """
    Em = _masked(E, lines)
    try:
        st = march(Em, start, t0, w_exp, step_px, "translucent", 1.1 * free_px, lines=lines)
    except MeasurementError:
        return None
    if _on_lines(lines, st) > 0.5:
        return None
    tip = _rim_tip(Em, st, w_exp, "translucent")
    reach = _reach_px(clamp, st, tip) if tip is not None else 0.0
    if reach < 0.9 * free_px or len(st) * step_px < MIN_RIM_COVER * reach:
        return None
    return st, tip


def _masked(E, lines):
    """``E`` with NaN on the grid-line pixels of ``lines`` (unchanged when None)."""
    return E if lines is None else np.where(lines >= 0.5, np.float32(np.nan), E)


def _on_lines(lines, stations) -> float:
    """Share of the stations whose centre lies on a grid-line pixel of ``lines``."""
    from .march import sample_image
    v = sample_image(lines, np.array([s.c for s in stations]))
    return float(np.mean(np.nan_to_num(v) >= 0.5))


def _rim_tip(E, stations, w_exp, look):
    """The end edge after the march (:func:`tip_end`); None for a translucent strip
    whose end is not found (the lightened band is tried next)."""
    try:
        return tip_end(E, stations[-1] if look == "opaque" else end_axis(stations), w_exp, look)
    except MeasurementError:
        if look == "opaque":
            raise
        return None


def _reach_px(clamp, stations, tip_px) -> float:
    """Length followed from the clamp face to the tip, px: the first station's
    distance from the face, the station polyline, and the last station to the tip."""
    c = np.array([s.c for s in stations] + [tip_px])
    return float((c[0] - clamp.p0) @ clamp.normal + np.sum(np.hypot(*np.diff(c, axis=0).T)))


def _smooth(pts, window: int = 9):
    """Local cubic smoothing of station centres along the strip, (n, 2) px.

    Over ``window`` stations (4 mm at the default step) a cubic in the arc
    length follows the bent strip exactly to third order; it averages the
    edge noise of each station. The fit is in the chord length, so stations
    missing where a grid line hid the strip leave no kink; the end stations
    use the cubic fitted to the first/last window.
    """
    p = np.asarray(pts, float)
    n, h = len(p), window // 2
    if n < window:
        return p
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    out = np.empty_like(p)
    for i in range(n):
        lo = min(max(i - h, 0), n - window)
        si = s[lo:lo + window] - s[i]
        sc = max(float(np.abs(si).max()), 1e-9)
        V = np.vander(si / sc, 4, increasing=True)
        coef, *_ = np.linalg.lstsq(V, p[lo:lo + window], rcond=None)
        out[i] = coef[0]
    return out
