"""Graph-paper lines in an image: sub-pixel line samples and the rough grid.

Steps 1-3 of :func:`matcal.video.grid.calibrate_grid`:

1. Line response (:func:`darkness`): the darkest colour channel, black
   top-hat along image x (keeps the roughly vertical lines) and along image
   y (roughly horizontal lines). The top-hat suppresses anything wider than
   a line (strip, clamp, hands); dark or saturated non-paper regions are
   masked as well.
2. Sub-pixel samples (:func:`line_samples`): along every row (column) each
   local maximum of the response is refined to the centroid of its peak ->
   points on vertical (horizontal) lines.
3. Rough grid: the 2-D spectrum of the frame gives the minor pitch in px
   (:func:`rough_pitch`); the spectrum of a line-rich patch gives the
   orientation and the phase of each family -> a local affine map
   (:func:`initial_affine`).

Coordinates: image px ``(x right, y down)``, pixel centres at integers.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MeasurementError

__all__ = ["LineSamples", "darkness", "line_samples", "rough_pitch", "initial_affine"]

_MIN_PROMINENCE = 12.0    # spectral peak / median spectrum in the search band


@dataclass(frozen=True)
class LineSamples:
    """Sub-pixel points on the lines of one family (pixel coordinates)."""

    xy: np.ndarray        # (m, 2) px
    amp: np.ndarray       # (m,) peak height of the response
    family: int           # 0: vertical lines (u = const), 1: horizontal (v = const)


def darkness(image) -> np.ndarray:
    """Line-contrast channel: 255 - darkest channel (grid lines are dark or coloured)."""
    img = np.asarray(image)
    if img.ndim == 2:
        return 255.0 - img.astype(np.float32)
    return 255.0 - img.min(axis=2).astype(np.float32)


def _paper_mask(image, k_close: int) -> np.ndarray:
    """True where the pixel looks like paper (not strip, clamp or a hand)."""
    import cv2
    img = image if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    ker = cv2.getStructuringElement(cv2.MORPH_RECT, (k_close, k_close))
    closed = cv2.morphologyEx(img, cv2.MORPH_CLOSE, ker)     # lines removed
    hsv = cv2.cvtColor(closed, cv2.COLOR_BGR2HSV)
    val, sat = hsv[..., 2].astype(np.float32), hsv[..., 1].astype(np.float32)
    bright = float(np.percentile(val, 95))
    ok = (val > 0.55 * bright) & (sat < 90)
    ok = cv2.erode(ok.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    return ok


def line_samples(image, pitch_px: float, mask=None) -> tuple:
    """Sub-pixel points on the two line families of a grid image.

    Parameters
    ----------
    image : (h, w, 3) or (h, w) ndarray, uint8
    pitch_px : float
        Rough line pitch, px (sets the filter sizes).
    mask : (h, w) bool ndarray, optional
        True where the paper may be used.

    Returns
    -------
    (vertical, horizontal) : tuple of LineSamples
    """
    import cv2
    d = darkness(image)
    kk = int(np.clip(round(0.8 * pitch_px), 5, 41)) | 1
    ok = _paper_mask(image, 2 * kk + 1)
    if mask is not None:
        ok &= np.asarray(mask, bool)
    hw = int(np.clip(np.floor(0.42 * pitch_px - 0.2), 1, 8))
    out = []
    for fam, ksize in ((0, (kk, 1)), (1, (1, kk))):
        ker = cv2.getStructuringElement(cv2.MORPH_RECT, ksize)
        # black top-hat of the image == white top-hat of its darkness
        T = cv2.morphologyEx(d, cv2.MORPH_TOPHAT, ker)
        T = cv2.GaussianBlur(T, (1, 5) if fam == 0 else (5, 1), 0)
        out.append(_peaks(T if fam == 0 else T.T, ok if fam == 0 else ok.T, hw, fam))
    return tuple(out)


def _peaks(T, ok, hw, fam) -> LineSamples:
    """Row-wise local maxima of T refined to a centroid; transposed for fam 1."""
    lo, hi = np.percentile(T[ok], [5, 99.5]) if ok.any() else (0.0, 1.0)
    thr = lo + 0.2 * (hi - lo)
    base = float(np.percentile(T[ok], 40)) if ok.any() else 0.0
    mid = T[:, hw:-hw]
    pk = (mid > T[:, hw - 1:-hw - 1]) & (mid >= T[:, hw + 1:T.shape[1] - hw + 1]) & (mid > thr)
    pk &= ok[:, hw:-hw]
    r, c = np.nonzero(pk)
    c = c + hw
    sub, amp, good = _subpixel(T, r, c, hw, base)
    r = r[good]
    xy = np.column_stack([sub, r]) if fam == 0 else np.column_stack([r, sub])
    return LineSamples(xy.astype(float), amp.astype(float), fam)


def _subpixel(T, r, c, hw, base):
    """Peak position along rows: centroid of ``T - base`` over +-hw px.

    For a line profile integrated over the pixel area the centroid of the
    samples is exact when the window holds the whole profile (no pixel locking).
    """
    offs = np.arange(-hw, hw + 1)
    win = np.maximum(T[r[:, None], c[:, None] + offs] - base, 0.0)
    s = win.sum(axis=1)
    good = np.nonzero(s > 0)[0]
    off = (win[good] @ offs) / s[good]
    return c[good] + off, T[r[good], c[good]], good


# ---------------------------------------------------------------- rough grid (spectrum)
def rough_pitch(d) -> float:
    """Minor line pitch of a darkness image, px (2-D spectrum of the clipped line map).

    Clipping the top-hat response at its 75th percentile makes major and
    minor lines about equally strong, so the spectrum peaks at the minor
    pitch, not on the comb of the major lines.
    """
    import cv2
    h, w = d.shape
    n = int(min(512, 2 ** np.floor(np.log2(min(h, w)))))
    y0, x0 = (h - n) // 2, (w - n) // 2
    patch = d[y0:y0 + n, x0:x0 + n]
    T = cv2.morphologyEx(patch, cv2.MORPH_TOPHAT,
                         cv2.getStructuringElement(cv2.MORPH_RECT, (11, 11)))
    B = np.minimum(T, float(np.percentile(T, 75)))      # majors clipped to the minors' level
    f, prom, P = _spectral_peak(B - B.mean(), band=(1 / 80, 1 / 2.5), axis=None, power=True)
    if prom < _MIN_PROMINENCE:
        raise MeasurementError("no graph-paper grid found in the frame (no periodic lines)")
    return 1.0 / float(np.hypot(*_fundamental(P, f, 1 / 80)))


#: a sub-harmonic peak at least this share of the found peak's power is the
#: grid's fundamental (a comb of thin lines, a pixel or less wide, has
#: harmonics about as strong as its fundamental; the major lines' comb,
#: clipped to the minors' level, leaves a few per cent at half the minor
#: frequency)
_SUBHARMONIC_SHARE = 0.25


def _fundamental(P, f, f_min):
    """The lowest harmonic of peak ``f`` (fx, fy) cycles/px whose power in the
    rfft2 power spectrum ``P`` (n, n//2+1) is a fair share of the peak's: f / k
    for the largest such k in 2..4 with |f / k| >= ``f_min``, else f."""
    n0 = P.shape[0]
    n1 = 2 * (P.shape[1] - 1)

    def power(g):
        j0, i0 = g[0] * n1, g[1] * n0
        best = 0.0
        for dj in (-1, 0, 1):
            for di in (-1, 0, 1):
                j, i = int(round(j0)) + dj, int(round(i0)) + di
                if 0 <= j < P.shape[1]:
                    best = max(best, float(P[i % n0, j]))
        return best

    p0 = power(f)
    for k in (4, 3, 2):
        g = f / k
        if np.hypot(*g) >= f_min and power(g) >= _SUBHARMONIC_SHARE * p0:
            return g
    return f


def _spectral_peak(patch, band, axis, power: bool = False):
    """Peak frequency (fx, fy) cycles/px and its prominence in a frequency band
    (and the windowed power spectrum (n0, n1//2+1) when ``power``).

    ``axis`` 0 restricts to |fx| >= |fy| (vertical lines), 1 to |fy| > |fx|.
    """
    n0, n1 = patch.shape
    win = np.outer(np.hanning(n0), np.hanning(n1))
    P = np.abs(np.fft.rfft2(patch * win)) ** 2
    fy = np.fft.fftfreq(n0)[:, None]
    fx = np.fft.rfftfreq(n1)[None, :]
    fr = np.hypot(fx, fy)
    sel = (fr >= band[0]) & (fr <= band[1])
    if axis == 0:
        sel &= np.abs(fx) >= np.abs(fy)
    elif axis == 1:
        sel &= np.abs(fy) > np.abs(fx)
    Pm = np.where(sel, P, 0.0)
    i, j = np.unravel_index(np.argmax(Pm), P.shape)
    prom = Pm[i, j] / (np.median(P[sel]) + 1e-12)
    f = np.array([fx[0, j], fy[i, 0]])
    return (f, float(prom), P) if power else (f, float(prom))


def _refine_phase(T, f, origin):
    """Frequency (fx, fy) and phase of a line family around ``origin`` (x, y) px.

    The frequency is refined by parabolic interpolation of the log power at
    +-1 spectral bin in each axis, then the phase is the angle of the windowed
    Fourier sum at that frequency (coordinates from ``origin``).
    """
    h, w = T.shape
    win = np.outer(np.hanning(h), np.hanning(w))
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    xx -= origin[0]
    yy -= origin[1]
    TW = T * win
    d = 1.0 / np.array([w, h])

    def fsum(fx, fy):
        return np.sum(TW * np.exp(-2j * np.pi * (fx * xx + fy * yy)))

    f = np.asarray(f, float).copy()
    for axis in (0, 1):
        e = np.zeros(2)
        e[axis] = d[axis]
        lp = [np.log(abs(fsum(*(f + s * e))) ** 2 + 1e-30) for s in (-1, 0, 1)]
        den = lp[0] - 2 * lp[1] + lp[2]
        if den < 0:
            f[axis] += e[axis] * float(np.clip(0.5 * (lp[0] - lp[2]) / den, -0.5, 0.5))
    return f, float(np.angle(fsum(*f)) / (2 * np.pi))


def initial_affine(image, mask, pitch_px):
    """Affine guess ``uv = A @ (x, y, 1)`` in line units from a line-rich patch."""
    import cv2
    d = darkness(image)
    h, w = d.shape
    n = int(min(256, 2 ** np.floor(np.log2(min(h, w)))))
    kk = int(np.clip(round(0.8 * pitch_px), 5, 41)) | 1
    ok = _paper_mask(image, 2 * kk + 1)
    if mask is not None:
        ok &= np.asarray(mask, bool)
    Ts = [cv2.morphologyEx(d, cv2.MORPH_TOPHAT,
                           cv2.getStructuringElement(cv2.MORPH_RECT, ks)) * ok
          for ks in ((kk, 1), (1, kk))]
    best, best_score = None, -1.0
    for y0 in np.linspace(0, h - n, 3).astype(int):
        for x0 in np.linspace(0, w - n, 5).astype(int):
            s = float(ok[y0:y0 + n, x0:x0 + n].mean())
            if s > best_score:
                best, best_score = (x0, y0), s
    x0, y0 = best
    rows = []
    for fam in (0, 1):
        patch = Ts[fam][y0:y0 + n, x0:x0 + n]
        f, prom = _spectral_peak(patch - patch.mean(), (0.7 / pitch_px, 1.4 / pitch_px), fam)
        if prom < _MIN_PROMINENCE:
            raise MeasurementError("no graph-paper grid found in the frame "
                                   "(line family not periodic)")
        centre = (n / 2.0, n / 2.0)
        f, phase = _refine_phase(patch, f, centre)
        sign = 1.0 if (f[0] if fam == 0 else -f[1]) > 0 else -1.0
        f, phase = sign * f, sign * phase
        cx, cy = x0 + centre[0], y0 + centre[1]
        rows.append([f[0], f[1], phase - f[0] * cx - f[1] * cy])
    return np.array(rows), (x0 + n / 2.0, y0 + n / 2.0)
