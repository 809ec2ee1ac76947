"""The translucent strip's second path: the lightened band between the grid lines.

A white translucent strip is followed first by its two refracting rims
(:func:`matcal.video.march.edges_rims`). Where the rims are lost before
90 % of the free length (e.g. a strip hanging along a grid line, whose
edges outshine the rims), :func:`follow_band` redoes the march on
:func:`lightening` -- the strip's lightening of the paper with the
grid-line pixels (:func:`grid_line_mask`, from the camera model) left out
-- each station centred by a box match of the known thickness; the tip is
:func:`tip_translucent` (band end refined on the end rim).
:func:`attenuation` is the strip's third contrast: the share of the grid
lines' darkness it takes away (against the strip-free paper of
:func:`shifted_median`), what the decay tracker follows a band-followed
strip on when its first frame shows it better there.
"""
from __future__ import annotations

import numpy as np

from ..errors import MeasurementError
from .clamp import fit_line
from .march import march, sample_image

__all__ = ["grid_line_mask", "shifted_median", "attenuation", "attenuation_model", "lightening", "tip_translucent",
           "follow_band", "BAND_MIN_CON"]

#: a band station counts when its contrast exceeds this share of the median.
BAND_MIN_CON = 0.35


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
    br = image[..., 0].astype(np.float32) + image[..., 2]
    B = shifted_median(br, camera, shifts_mm)
    k = int(3 * strip_px) | 1
    med = cv2.medianBlur(np.clip(B / 2, 0, 255).astype(np.uint8), k).astype(np.float32) * 2
    return B < (1.0 - depth) * med


def shifted_median(channel, camera, shifts_mm=(-20.0, -10.0, 10.0, 20.0)) -> np.ndarray:
    """Median of a (h, w) float32 image shifted by whole major pitches along u
    (paper mm, through the camera model): the paper with its grid lines but
    without a narrow hanging strip (outside the frame: the unshifted image)."""
    import cv2
    h, w = channel.shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    uv = camera.px_to_mm(np.column_stack([xx.ravel(), yy.ravel()]))
    stack = []
    for du in shifts_mm:
        q = camera.mm_to_px(uv + np.array([du * camera.pitch_mm, 0.0])).astype(np.float32)
        sh = cv2.remap(channel, q[:, 0].reshape(h, w), q[:, 1].reshape(h, w), cv2.INTER_LINEAR,
                       borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
        stack.append(np.where(np.isfinite(sh), sh, channel))
    return np.median(np.stack(stack), axis=0)


def attenuation(image, camera, strip_px: float, model=None) -> np.ndarray:
    """How much of the grid lines' darkness a translucent strip takes away, (h, w) float32.

    A translucent strip does not hide the grid lines behind it, it
    attenuates them: a line seen through a strip of opacity ``a`` keeps
    ``1 - a`` of its darkness, whatever the strip's and the paper's
    colours. The strip-free paper (:func:`attenuation_model`) gives each
    line-core pixel's static darkness; the image's darkness there is
    ``D = (1 - A) D_static`` (``A`` 0 on open paper, ``a`` under the strip),
    ``A`` fitted by least squares over a Gaussian window of half a pitch
    (deep line pixels weigh most). A strip hanging along a grid line shows
    as clearly as one across them (the minor lines cross it every pitch).

    Parameters
    ----------
    image : (h, w, 3) uint8 BGR
    camera : CameraModel
    strip_px : float
        Strip thickness, px.
    model : tuple, optional
        :func:`attenuation_model` of an earlier frame of the same view (the
        paper does not move), reused.
    """
    import cv2
    P, wt, den, sig, floor = model if model is not None else attenuation_model(
        image, camera, strip_px)
    d_ob = 1.0 - image.astype(np.float32).sum(axis=2) / P
    num = cv2.GaussianBlur(wt * d_ob, (0, 0), sig)
    return np.where(den > floor, 1.0 - num / np.maximum(den, floor), 0.0).astype(np.float32)


def attenuation_model(image, camera, strip_px: float, core: float = 0.5,
                      min_depth: float = 0.04) -> tuple:
    """The static part of :func:`attenuation`: paper level ``P`` (h, w), line-core
    weights (h, w), their Gaussian-summed squares (h, w), the window sigma (px)
    and the denominator floor.

    With the strip-free paper from :func:`shifted_median` (grey, the sum of
    the three channels) and its local level ``P`` (median over three strip
    widths), line-core pixels are those whose static darkness exceeds
    ``core`` of the line's own peak and ``min_depth``; each weighs by its
    static darkness.
    """
    import cv2
    S = image.astype(np.float32).sum(axis=2)
    B = shifted_median(S, camera)
    k = int(3 * strip_px) | 1
    P = np.maximum(cv2.medianBlur(np.clip(B / 3, 0, 255).astype(np.uint8), k)
                   .astype(np.float32) * 3, 1.0)
    d_st = 1.0 - B / P
    on = (d_st > core * cv2.dilate(d_st, np.ones((3, 3), np.uint8))) & (d_st > min_depth)
    wt = np.where(on, d_st, 0.0).astype(np.float32)
    sig = 0.5 * camera.pitch_mm / camera.mm_per_px
    den = cv2.GaussianBlur(wt * d_st, (0, 0), sig)
    return P, wt, den, sig, 0.02 * min_depth ** 2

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


def tip_translucent(sample_L, sample_E, c, d, w_exp):
    """Tip of a translucent strip along the axis ``c + s d`` (px) -> (2,) px or None.

    The lightened band (``sample_L``, see :func:`lightening`) ends where it
    falls to half its plateau (coarse end ``s_L``); the end rim is the peak
    of the ink-free darkness (``sample_E``) within ``s_L - 0.3 w .. s_L + 0.6 w``
    (centroid-refined above the darkness level from one width beyond the band
    end). When the band ends within one width of the sampled window's end
    (``s_L`` > 2 w past ``c``) there is no paper level to refine against and
    the rim is the peak sample itself (0.25 px grid). Both samplers map
    (..., 2) px points to values.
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
    beyond = vE[o > sL + 1.0 * w_exp]
    if len(beyond) == 0:               # no paper sampled beyond the end rim: nothing to
        return c + o[j] * d            # refine against, the peak sample is the rim
    base = np.nanmedian(beyond)
    win = slice(max(j - 4, 0), j + 5)
    wv = np.maximum(vE[win] - base, 0.0)
    s = float(o[win] @ wv / wv.sum()) if wv.sum() > 0 else o[j]
    return c + s * d


def follow_band(image, camera, E, start, t0, w_exp, step_px, max_len_px) -> tuple:
    """March along the lightened band of a translucent strip and find its tip.

    Parameters
    ----------
    image : (h, w, 3) uint8 BGR
    camera : CameraModel
        Gives the grid-line pixels (:func:`grid_line_mask`).
    E : (h, w) float32
        Ink-free darkness (:func:`matcal.video.strip.strip_feature`), for the end rim.
    start, t0 : (2,) ndarray, px
        First station centre at the clamp face and the direction away from it.
    w_exp : float
        Expected strip thickness, px.
    step_px, max_len_px : float
        Station spacing and the longest march, px.

    Returns
    -------
    stations : list of Station
        Faded end stations dropped; the last one's tangent is the end axis.
    tip_px : (2,) ndarray, px

    Raises
    ------
    MeasurementError
        The band's end (tip) is not found.
    """
    L = lightening(image, w_exp, line_mask=grid_line_mask(image, camera, w_exp))
    stations = march(L, start, t0, w_exp, step_px, "box", max_len_px,
                     max_miss=6, tan_k=9, min_con=BAND_MIN_CON)
    con = np.array([s.contrast for s in stations])
    while len(stations) > 12 and stations[-1].contrast < 0.6 * np.median(con):
        stations.pop()
    c, d = fit_line(np.array([s.c for s in stations[-16:]]))
    d = d if d @ stations[-1].t > 0 else -d
    c = c + ((stations[-1].c - c) @ d) * d
    stations[-1].t = d
    tip_px = tip_translucent(lambda q: sample_image(L, q), lambda q: sample_image(E, q), c, d, w_exp)
    if tip_px is None:
        raise MeasurementError("strip tip not found (strip may leave the frame)")
    return stations, tip_px
