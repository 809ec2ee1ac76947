"""Camera model from the graph paper: homography + radial distortion, mm per px.

Algorithm (:func:`calibrate_grid`)
----------------------------------
1. Line response: the darkest colour channel, black top-hat along image x
   (keeps the roughly vertical lines) and along image y (roughly horizontal
   lines). The top-hat suppresses anything wider than a line (strip, clamp,
   hands); dark or saturated non-paper regions are masked as well.
2. Sub-pixel samples: along every row (column) each local maximum of the
   response is refined to the centroid of its peak -> points on vertical
   (horizontal) lines.
3. Rough grid: the 2-D spectrum of a patch rich in lines gives the pitch in px,
   the orientation and the phase of each family -> a local affine map.
4. Region growing: line indices are assigned by rounding the model's paper
   coordinate; the model (homography, then + radial k1, k2) is refitted on
   a growing disc until it covers the frame, then refined by
   ``scipy.optimize.least_squares`` on the normal distance (px) of each sample
   to its grid line, with outliers rejected.
5. Major lines (every ``major_every``, darker/thicker) fix the integer index:
   paper coordinates are multiples of ``major_every * pitch`` on major lines.

Coordinates: image px ``(x right, y down)``, pixel centres at integers.
Paper mm ``(u right, v up)`` as the camera sees the paper.
Lens model (OpenCV convention about the image centre ``c``, normalised by
``r0`` = half the image diagonal): ``x_d = c + (x_u - c) (1 + k1 r^2 + k2 r^4)``,
``r = |x_u - c| / r0``; ``x_u = H^-1 (u, v)`` with the homography ``H`` (paper
mm -> undistorted px).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, MeasurementError

__all__ = ["CameraModel", "calibrate_grid", "line_samples"]

log = logging.getLogger(__name__)

_MIN_LINES = 8            # per family
_MIN_COVERAGE = 0.30      # fraction of frame blocks with accepted line samples
_MAX_RESIDUAL_PX = 0.6    # RMS normal distance of samples after the fit
_MIN_PROMINENCE = 12.0    # spectral peak / median spectrum in the search band


@dataclass(frozen=True)
class CameraModel:
    """Paper-plane camera model fitted to graph-paper lines.

    Attributes
    ----------
    H : (3, 3) ndarray
        Paper mm -> undistorted px homography, ``H[2, 2] = 1``.
    k : (2,) ndarray
        Radial distortion ``(k1, k2)`` about ``center_px``, normalised by ``r0_px``.
    center_px : (2,) ndarray
        Distortion centre (image centre), px.
    r0_px : float
        Normalising radius (half the image diagonal), px.
    image_size : (int, int)
        ``(width, height)`` of the calibrated image, px.
    pitch_mm : float
        Minor line pitch, mm.
    mm_per_px : float
        Local scale at the image centre (square root of the area ratio), mm/px.
    mm_per_px_std : float
        1-sigma uncertainty of ``mm_per_px`` from the fit (each line counted
        as one independent datum), mm/px.
    residual_px : float
        RMS normal distance of all accepted line samples to their model line, px
        (the acceptance test uses the major lines' RMS when they are recognised).
    straightness_px : float
        RMS of those residuals averaged over ~5-pitch segments of each line
        (systematic departure from straight lines after the model), px.
    n_lines : (int, int)
        Lines used: (vertical family, horizontal family).
    n_samples : int
        Sub-pixel line samples used.
    majors_found : bool
        Whether the major lines were recognised (else the index origin is arbitrary).
    coverage : float
        Fraction of the frame (in blocks) where grid lines were found.
    """

    H: np.ndarray
    k: np.ndarray
    center_px: np.ndarray
    r0_px: float
    image_size: tuple
    pitch_mm: float
    mm_per_px: float
    mm_per_px_std: float
    residual_px: float
    straightness_px: float
    n_lines: tuple
    n_samples: int
    majors_found: bool
    coverage: float

    # ------------------------------------------------------------ lens
    def undistort_px(self, pts) -> np.ndarray:
        """Observed px -> undistorted px, (n, 2)."""
        p = np.asarray(pts, float).reshape(-1, 2)
        return _undistort(p, self.k, self.center_px, self.r0_px)

    def distort_px(self, pts) -> np.ndarray:
        """Undistorted px -> observed px, (n, 2)."""
        p = np.asarray(pts, float).reshape(-1, 2)
        return _distort(p, self.k, self.center_px, self.r0_px)

    # ------------------------------------------------------------ mapping
    def px_to_mm(self, pts) -> np.ndarray:
        """Image px ``(n, 2)`` -> paper mm ``(n, 2)`` (u right, v up)."""
        return _apply_h(np.linalg.inv(self.H), self.undistort_px(pts))

    def mm_to_px(self, pts) -> np.ndarray:
        """Paper mm ``(n, 2)`` -> image px ``(n, 2)``."""
        p = np.asarray(pts, float).reshape(-1, 2)
        return self.distort_px(_apply_h(self.H, p))

    def jacobian_mm_per_px(self, pt) -> np.ndarray:
        """d(paper mm)/d(px) at one pixel, (2, 2)."""
        p = np.asarray(pt, float).reshape(1, 2)
        e = 0.5
        q = self.px_to_mm(np.vstack([p, p + [e, 0], p + [0, e]]))
        return np.column_stack([q[1] - q[0], q[2] - q[0]]) / e

    def mm_per_px_at(self, pt) -> float:
        """Local isotropic scale (sqrt of the area ratio) at a pixel, mm/px."""
        return float(np.sqrt(abs(np.linalg.det(self.jacobian_mm_per_px(pt)))))

    def to_dict(self) -> dict:
        return {"H_paper_mm_to_px": self.H.tolist(), "k1": float(self.k[0]),
                "k2": float(self.k[1]), "center_px": self.center_px.tolist(),
                "r0_px": self.r0_px, "image_size": list(self.image_size),
                "pitch_mm": self.pitch_mm, "mm_per_px": self.mm_per_px,
                "mm_per_px_std": self.mm_per_px_std, "residual_px": self.residual_px,
                "straightness_px": self.straightness_px, "n_lines": list(self.n_lines),
                "n_samples": self.n_samples, "majors_found": self.majors_found,
                "coverage": self.coverage}


# ---------------------------------------------------------------- geometry helpers
def _apply_h(H, p):
    x, y = p[:, 0], p[:, 1]
    w = H[2, 0] * x + H[2, 1] * y + H[2, 2]
    return np.column_stack([(H[0, 0] * x + H[0, 1] * y + H[0, 2]) / w,
                            (H[1, 0] * x + H[1, 1] * y + H[1, 2]) / w])


def _distort(p, k, c, r0):
    x = (p - c) / r0
    r2 = (x[:, 0] * x[:, 0] + x[:, 1] * x[:, 1])[:, None]
    return c + r0 * x * (1.0 + k[0] * r2 + k[1] * r2 * r2)


def _undistort(p, k, c, r0):
    """Invert the radial model by Newton on the radius."""
    if k[0] == 0 and k[1] == 0:
        return p.copy()
    x = (p - c) / r0
    rd = np.sqrt(x[:, 0] * x[:, 0] + x[:, 1] * x[:, 1])
    r = rd.copy()
    for _ in range(5):
        r2 = r * r
        f = r * (1 + k[0] * r2 + k[1] * r2 * r2) - rd
        r = r - f / (1 + 3 * k[0] * r2 + 5 * k[1] * r2 * r2)
    scale = np.divide(r, rd, out=np.ones_like(rd), where=rd > 0)
    return c + r0 * x * scale[:, None]


# ---------------------------------------------------------------- line samples
@dataclass(frozen=True)
class _Samples:
    """Sub-pixel points on the lines of one family (pixel coordinates)."""

    xy: np.ndarray        # (m, 2) px
    amp: np.ndarray       # (m,) peak height of the response
    family: int           # 0: vertical lines (u = const), 1: horizontal (v = const)


def _darkness(image) -> np.ndarray:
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
    (vertical, horizontal) : tuple of _Samples
    """
    import cv2
    d = _darkness(image)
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


def _peaks(T, ok, hw, fam) -> _Samples:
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
    return _Samples(xy.astype(float), amp.astype(float), fam)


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
def _rough_pitch(d) -> float:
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
    f, prom = _spectral_peak(B - B.mean(), band=(1 / 80, 1 / 2.5), axis=None)
    if prom < _MIN_PROMINENCE:
        raise MeasurementError("no graph-paper grid found in the frame (no periodic lines)")
    return 1.0 / float(np.hypot(*f))


def _spectral_peak(patch, band, axis):
    """Peak frequency (fx, fy) cycles/px and its prominence in a frequency band.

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
    return np.array([fx[0, j], fy[i, 0]]), float(prom)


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


def _initial_affine(image, mask, pitch_px):
    """Affine guess ``uv = A @ (x, y, 1)`` in line units from a line-rich patch."""
    import cv2
    d = _darkness(image)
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


# ---------------------------------------------------------------- model fitting
def _model_uv(p, xy, c, r0):
    """Line coordinates (u, v) of observed px ``xy`` for parameters ``p`` (10,)."""
    G = np.append(p[:8], 1.0).reshape(3, 3)
    q = (_undistort(xy, p[8:10], c, r0) - c) / r0
    return _apply_h(G, q)


def _linear_fit(xy, idx, fam, k, c, r0):
    """DLT-like linear solve of the 8 homography entries for fixed distortion k."""
    q = (_undistort(xy, k, c, r0) - c) / r0
    m = len(q)
    A = np.zeros((m, 8))
    one = np.ones(m)
    f0 = fam == 0
    A[f0, 0:3] = np.column_stack([q[f0], one[f0]])
    A[~f0, 3:6] = np.column_stack([q[~f0], one[~f0]])
    A[:, 6:8] = -idx[:, None] * q
    sol, *_ = np.linalg.lstsq(A, idx, rcond=None)
    return np.concatenate([sol, k])


def _residual_px(p, xy, idx, fam, wpx, c, r0):
    uv = _model_uv(p, xy, c, r0)
    return (uv[np.arange(len(xy)), fam] - idx) * wpx


def _pitch_weights(p, xy, fam, c, r0):
    """Local line spacing in px at each sample (turns line units into px)."""
    uv0 = _model_uv(p, xy, c, r0)
    gx = _model_uv(p, xy + [1.0, 0.0], c, r0) - uv0
    gy = _model_uv(p, xy + [0.0, 1.0], c, r0) - uv0
    ar = np.arange(len(xy))
    return 1.0 / np.hypot(gx[ar, fam], gy[ar, fam])


def _nonlinear_fit(p0, xy, idx, fam, c, r0, fit_k=True, weight=None):
    """Least squares on the weighted normal distances (px), analytic Jacobian."""
    from scipy.optimize import least_squares
    wpx = _pitch_weights(p0, xy, fam, c, r0)
    if weight is not None:
        wpx = wpx * weight
    free = np.arange(10) if fit_k else np.arange(8)

    def full(pf):
        p = p0.copy()
        p[free] = pf
        return p

    res = least_squares(lambda pf: _residual_px(full(pf), xy, idx, fam, wpx, c, r0),
                        p0[free], jac=lambda pf: _jacobian(full(pf), xy, fam, wpx, c, r0)[:, free],
                        method="lm", x_scale="jac")
    return full(res.x), res


def _jacobian(p, xy, fam, wpx, c, r0):
    """d(residual)/d(p) for :func:`_residual_px`, (m, 10)."""
    G = np.append(p[:8], 1.0).reshape(3, 3)
    k1, k2 = p[8], p[9]
    xn = (xy - c) / r0
    rd = np.sqrt(xn[:, 0] ** 2 + xn[:, 1] ** 2)
    q = (_undistort(xy, p[8:10], c, r0) - c) / r0
    ru = np.sqrt(q[:, 0] ** 2 + q[:, 1] ** 2)
    qx, qy = q[:, 0], q[:, 1]
    den = G[2, 0] * qx + G[2, 1] * qy + 1.0
    row = np.where(fam == 0, 0, 1)
    num = G[row, 0] * qx + G[row, 1] * qy + G[row, 2]
    val = num / den
    m = len(xy)
    J = np.zeros((m, 10))
    f0 = fam == 0
    for j, col in enumerate((qx, qy, np.ones(m))):
        J[f0, j] = col[f0] / den[f0]
        J[~f0, 3 + j] = col[~f0] / den[~f0]
    J[:, 6] = -val * qx / den
    J[:, 7] = -val * qy / den
    # distortion: q = xn * ru / rd with ru(1 + k1 ru^2 + k2 ru^4) = rd
    dfdr = 1 + 3 * k1 * ru ** 2 + 5 * k2 * ru ** 4
    scale = np.divide(1.0, rd, out=np.zeros_like(rd), where=rd > 0)
    dval_dq = np.column_stack([(G[row, 0] - val * G[2, 0]) / den,
                               (G[row, 1] - val * G[2, 1]) / den])
    for j, pw in ((8, 3), (9, 5)):
        dru = -ru ** pw / dfdr
        dq = xn * (dru * scale)[:, None]
        J[:, j] = np.sum(dval_dq * dq, axis=1)
    return J * wpx[:, None]


def _assign(p, xy, fam, c, r0, tol=0.3):
    uv = _model_uv(p, xy, c, r0)
    val = uv[np.arange(len(xy)), fam]
    idx = np.round(val)
    return idx, np.abs(val - idx) < tol


def _grow(p, xy, fam, seed, c, r0, size):
    """Refit on a growing disc around ``seed`` (px) until it covers the frame."""
    w, h = size
    far = max(np.hypot(x - seed[0], y - seed[1]) for x in (0, w) for y in (0, h))
    dist = np.hypot(xy[:, 0] - seed[0], xy[:, 1] - seed[1])
    R = 96.0
    while True:
        R = min(R * 1.5, far)
        sel = dist <= R
        idx, ok = _assign(p, xy[sel], fam[sel], c, r0)
        s = np.nonzero(sel)[0][ok]
        s = s[::max(1, len(s) // 4000)]
        idx_s = np.round(_model_uv(p, xy[s], c, r0)[np.arange(len(s)), fam[s]])
        if len(s) < 50 or len(np.unique(fam[s])) < 2:
            raise MeasurementError("no graph-paper grid found (too few consistent line points)")
        if R >= 0.25 * r0:
            p, _ = _nonlinear_fit(p, xy[s], idx_s, fam[s], c, r0, fit_k=True)
        else:
            p = _linear_fit(xy[s], idx_s, fam[s], p[8:10], c, r0)
        if R >= far:
            return p


def _major_offset(idx, amp, every):
    """Index offset m (0..every-1) of the major lines, or None if not recognised."""
    lines = np.unique(idx)
    if len(lines) < every + 2:
        return None
    med = np.array([np.median(amp[idx == i]) for i in lines])
    scores = []
    for m in range(every):
        on = (lines - m) % every == 0
        if on.sum() == 0 or (~on).sum() == 0:
            scores.append(0.0)
            continue
        scores.append(np.median(med[on]) / np.median(med[~on]))
    m = int(np.argmax(scores))
    return m if scores[m] > 1.2 else None


def _straightness(res, xy, idx, fam, seg_px):
    """RMS of residuals averaged over segments of length ``seg_px`` along each line."""
    along = np.where(fam == 0, xy[:, 1], xy[:, 0])
    key = (fam * 100000 + idx.astype(int) + 50000) * 100000 + (along // seg_px).astype(int)
    _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    mean = np.bincount(inv, weights=res) / cnt
    good = cnt >= 5
    return float(np.sqrt(np.mean(mean[good] ** 2))) if good.any() else float("nan")


def _coverage(xy, size, nb=(16, 9)):
    w, h = size
    bx = np.clip((xy[:, 0] / w * nb[0]).astype(int), 0, nb[0] - 1)
    by = np.clip((xy[:, 1] / h * nb[1]).astype(int), 0, nb[1] - 1)
    cnt = np.bincount(by * nb[0] + bx, minlength=nb[0] * nb[1])
    return float(np.mean(cnt >= 5))


def _px_to_mm_matrix(p, c, r0, pitch_mm, shift):
    G = np.append(p[:8], 1.0).reshape(3, 3)
    N = np.array([[1 / r0, 0, -c[0] / r0], [0, 1 / r0, -c[1] / r0], [0, 0, 1.0]])
    S = np.array([[pitch_mm, 0, -pitch_mm * shift[0]], [0, pitch_mm, -pitch_mm * shift[1]],
                  [0, 0, 1.0]])
    return S @ G @ N


def _camera(p, c, r0, size, pitch_mm, shift, **stats) -> CameraModel:
    H = np.linalg.inv(_px_to_mm_matrix(p, c, r0, pitch_mm, shift))
    H = H / H[2, 2]
    cam = CameraModel(H=H, k=np.asarray(p[8:10], float).copy(), center_px=c, r0_px=r0,
                      image_size=tuple(size), pitch_mm=pitch_mm, mm_per_px=0.0,
                      mm_per_px_std=0.0, residual_px=0.0, straightness_px=0.0,
                      n_lines=(0, 0), n_samples=0, majors_found=False, coverage=0.0)
    from dataclasses import replace
    return replace(cam, mm_per_px=cam.mm_per_px_at(c), **stats)


def _scale_std(p, res, c, r0, size, pitch_mm, shift, n_lines):
    """1-sigma of the centre scale from the fit covariance, lines as independent data."""
    J = res.jac
    m, n = J.shape
    s2 = float(np.sum(res.fun ** 2) / max(m - n, 1))
    cov = np.linalg.pinv(J.T @ J) * s2 * (m / max(n_lines, 1))
    base = _camera(p, c, r0, size, pitch_mm, shift).mm_per_px
    g = np.zeros(n)
    for j in range(n):
        dp = p.copy()
        h = 1e-6 * max(abs(p[j]), 1e-3)
        dp[j] += h
        g[j] = (_camera(dp, c, r0, size, pitch_mm, shift).mm_per_px - base) / h
    return float(np.sqrt(max(g @ cov @ g, 0.0)))


def calibrate_grid(image, pitch_mm: float = 1.0, major_every: int = 10,
                   mask=None, max_samples: int = 20000,
                   require_majors: bool = True) -> CameraModel:
    """Fit the camera model to the graph paper seen in one image.

    Parameters
    ----------
    image : (h, w, 3) ndarray, uint8 (BGR) or (h, w) grey
        A frame showing graph paper; the strip, clamp or hands may cover part.
    pitch_mm : float
        Minor line pitch, mm.
    major_every : int
        Minor pitches between major (darker, thicker) lines.
    mask : (h, w) bool ndarray, optional
        True where the paper may be used for calibration.
    max_samples : int
        Line samples used by the final least-squares fit (evenly thinned).
    require_majors : bool
        Refuse a grid whose major lines are not recognised (default). The
        major lines prove that the fitted pitch is the minor pitch: without
        them a 10x wrong scale could not be excluded.

    Returns
    -------
    CameraModel

    Raises
    ------
    InputError
        Not an image array.
    MeasurementError
        No grid, too little of it visible, or lines inconsistent with a camera model.
    """
    img = np.asarray(image)
    if img.ndim not in (2, 3) or img.dtype != np.uint8 or min(img.shape[:2]) < 32:
        raise InputError("calibrate_grid needs a uint8 image of at least 32x32 px")
    if not pitch_mm > 0 or int(major_every) < 2:
        raise InputError("pitch_mm must be > 0 and major_every >= 2")
    h, w = img.shape[:2]
    size = (w, h)
    c = np.array([(w - 1) / 2.0, (h - 1) / 2.0])
    r0 = float(np.hypot(w, h) / 2.0)
    pitch_px = _rough_pitch(_darkness(img))
    A, seed = _initial_affine(img, mask, pitch_px)
    samples = line_samples(img, pitch_px, mask)
    xy = np.vstack([s.xy for s in samples])
    amp = np.concatenate([s.amp for s in samples])
    fam = np.concatenate([np.full(len(s.xy), s.family) for s in samples])
    thin = slice(None, None, max(1, len(xy) // 60000))
    xy, amp, fam = xy[thin], amp[thin], fam[thin]
    if len(xy) < 200:
        raise MeasurementError("no graph-paper grid found (too few line points)")
    # affine in px -> parameters on normalised coordinates
    N = np.array([[r0, 0, c[0]], [0, r0, c[1]], [0, 0, 1.0]])
    G0 = np.vstack([A, [0, 0, 1.0]]) @ N
    p = np.concatenate([(G0 / G0[2, 2]).ravel()[:8], [0.0, 0.0]])
    p = _grow(p, xy, fam, seed, c, r0, size)
    cam = _finish(p, xy, amp, fam, c, r0, size, pitch_mm, int(major_every), max_samples)
    if require_majors and not cam.majors_found:
        raise MeasurementError("grid found but its major lines (every "
                               f"{major_every} minor lines) are not recognised: scale not trusted")
    return cam


def _finish(p, xy, amp, fam, c, r0, size, pitch_mm, every, max_samples) -> CameraModel:
    """Final robust fit, major-line index, statistics and acceptance checks.

    Major and minor samples are weighted by their own robust scatter: thin
    minor lines imaged narrower than a pixel are pixel-locked (up to ~0.15 px),
    the wider major lines are not.
    """
    idx, ok = _assign(p, xy, fam, c, r0, tol=0.25)
    inlier_frac = float(ok.mean())
    xy, amp, fam, idx = xy[ok], amp[ok], fam[ok], idx[ok]
    shift = [_major_offset(idx[fam == f], amp[fam == f], every) for f in (0, 1)]
    majors = all(s is not None for s in shift)
    if not majors:
        log.warning("major grid lines not recognised; paper origin is arbitrary")
    shift = [s or 0 for s in shift]
    is_major = ((idx - np.where(fam == 0, shift[0], shift[1])) % every == 0) & majors
    wcls = np.ones(len(xy))
    step = max(1, len(xy) // max_samples)
    for _ in range(3):
        sub = slice(None, None, step)
        p, res = _nonlinear_fit(p, xy[sub], idx[sub], fam[sub], c, r0, weight=wcls[sub])
        r = _residual_px(p, xy, idx, fam, _pitch_weights(p, xy, fam, c, r0), c, r0)
        keep = np.ones(len(xy), bool)
        for cls in (is_major, ~is_major):
            if cls.sum() < 20:
                continue
            sig = max(1.4826 * float(np.median(np.abs(r[cls]))), 0.01)
            keep[cls] = np.abs(r[cls]) < 3.0 * sig
            wcls[cls] = 1.0 / sig
        xy, amp, fam, idx, r = xy[keep], amp[keep], fam[keep], idx[keep], r[keep]
        is_major, wcls = is_major[keep], wcls[keep]
        step = max(1, len(xy) // max_samples)
    n_lines = tuple(len(np.unique(idx[fam == f])) for f in (0, 1))
    cov = _coverage(xy, size)
    rms = float(np.sqrt(np.mean(r ** 2)))
    ref = is_major if is_major.sum() >= 200 else np.ones(len(xy), bool)
    _accept(n_lines, cov, float(np.sqrt(np.mean(r[ref] ** 2))), inlier_frac)
    pitch_px = float(np.median(_pitch_weights(p, xy[::50], fam[::50], c, r0)))
    std = _scale_std(p, res, c, r0, size, pitch_mm, shift, sum(n_lines))
    stats = dict(mm_per_px_std=std, residual_px=rms,
                 straightness_px=_straightness(r[ref], xy[ref], idx[ref], fam[ref], 5 * pitch_px),
                 n_lines=n_lines, n_samples=int(len(xy)), majors_found=majors, coverage=cov)
    return _camera(p, c, r0, size, pitch_mm, shift, **stats)


def _accept(n_lines, coverage, rms, inlier_frac) -> None:
    if min(n_lines) < _MIN_LINES:
        raise MeasurementError(f"no graph-paper grid found: only {min(n_lines)} lines in one "
                               f"direction (need {_MIN_LINES})")
    if coverage < _MIN_COVERAGE:
        raise MeasurementError(f"graph paper visible on only {coverage:.0%} of the frame "
                               f"(need {_MIN_COVERAGE:.0%}): uncover the grid")
    if rms > _MAX_RESIDUAL_PX or inlier_frac < 0.5:
        raise MeasurementError(f"grid lines do not fit a camera model (residual {rms:.2f} px, "
                               f"{inlier_frac:.0%} consistent points)")
