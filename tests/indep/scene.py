"""Scene layout and compositing: paper, strip and clamp through the ray-cast camera.

Order of the light: paper (Z = 0, analytic grid, texture) -> strip (plane
Z = h, opaque or translucent with refracting rims) -> clamp block (same
plane) -> illumination x vignetting -> shot + read noise -> 8 bit -> codec.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial import cKDTree

from .camera import Camera, make_camera
from .looks import STRIP_COLOURS, Look, clamp_layer, illumination, paper_image
from .raster import Curve, band_sample, foot_points, line_cover

__all__ = ["Layout", "Stage", "make_stage", "encode_photo", "VideoOut", "write_truth"]

RIM_MM = 0.15          # translucent strip: width of the refracting rim
RIM_DARK = 0.45        # rim transmission loss


@dataclass(frozen=True)
class Layout:
    """Lab frame -> strip-plane world (u, v) mm, and the clamp block.

    sag: lab x away from the clamp (``sign`` -1 for a right clamp), y up;
    decay: x lateral, y up. The gravity-aligned assembly is turned by
    ``-tilt_rad`` on the paper (the paper is turned counter-clockwise by
    tilt relative to gravity). ``block`` is the clamp in clamp-local
    coordinates (a along the strip axis, < 0 inside; b across).
    """

    test: str
    sign: float
    tilt_rad: float
    origin_uv: np.ndarray
    plane_z: float
    block: tuple

    def _R(self, ang):
        c, s = math.cos(ang), math.sin(ang)
        return np.array([[c, -s], [s, c]])

    def lab_to_world(self, xy) -> np.ndarray:
        q = np.asarray(xy, float) * [self.sign, 1.0]
        return self.origin_uv + q @ self._R(-self.tilt_rad).T

    def world_to_lab(self, uv) -> np.ndarray:
        q = (np.asarray(uv, float) - self.origin_uv) @ self._R(-self.tilt_rad)
        return q * [self.sign, 1.0]

    def clamp_local(self, xy) -> np.ndarray:
        xy = np.asarray(xy, float)
        return xy if self.test == "sag" else np.column_stack([-xy[:, 1], xy[:, 0]])

    def block_corners_lab(self) -> np.ndarray:
        a0, a1, b0, b1 = self.block
        loc = np.array([[a0, b0], [a1, b0], [a1, b1], [a0, b1]])
        return loc if self.test == "sag" else np.column_stack([loc[:, 1], -loc[:, 0]])


@dataclass
class Stage:
    """Everything static of one scene: camera, layout, paper, region of interest."""

    look: Look
    camera: Camera
    layout: Layout
    paper: np.ndarray            # (h, w, 3) float, linear
    illum: np.ndarray            # (h, w)
    roi: tuple                   # (y0, y1, x0, x1) px
    mask: np.ndarray             # (roi pixels,) bool: pixels that may see strip or clamp
    lab: np.ndarray              # (n, 2) lab mm of the ROI pixels (strip plane)
    clamp_cov: np.ndarray
    clamp_col: np.ndarray
    sigma_mm: float
    half_thickness: float
    _buf: np.ndarray | None = None          # the frame (reused)
    _draw: np.ndarray | None = None         # ROI-sized scratch for the band polyline
    _px: np.ndarray | None = None           # flat ROI index of each work pixel
    _index: np.ndarray | None = None        # flat ROI index -> work pixel (-1: none)
    _bg: np.ndarray | None = None           # (n, 3) paper at the work pixels
    _il: np.ndarray | None = None           # (n, 1) illumination at the work pixels
    _static: np.ndarray | None = None       # (n, 3) paper + clamp, no strip
    _flat: np.ndarray | None = None         # flat frame index of each work pixel
    _last: np.ndarray | None = None         # work pixels the previous frame drew the strip on
    _mmpp_min: float = 0.0                  # smallest plausible strip-plane scale, mm/px

    def frame(self, curve: Curve, state=None, travel_n=None, travel_t_end=0.0):
        """Linear float32 frame (h, w, 3) and the foot-point state (next frame's warm start).

        Only the pixels of the work mask within reach of this frame's band
        (a thick polyline of the projected mid-line, conservative in width)
        get foot points and coverage; every other work pixel shows the static
        paper + clamp, which is exactly what the full computation gives there
        (coverage 0 beyond the reach). Foot points are warm-started from the
        previous frame where a pixel was already near the band, else from a
        k-d tree. The frame is a buffer reused by the next call.
        """
        y0, y1, x0, x1 = self.roi
        if self._buf is None:
            self._init()
        sub = self._near_band(curve, travel_n, travel_t_end)
        s_full, valid = state if state is not None else (np.zeros(len(self.lab)),
                                                         np.zeros(len(self.lab), bool))
        s0 = s_full[sub]
        fresh = ~valid[sub]
        if fresh.any():             # a k-d tree start and one more Newton step, as unwarmed
            pf = self.lab[sub][fresh]
            _, idx = cKDTree(curve.c).query(pf)
            s0[fresh] = foot_points(pf, curve, curve.s[idx], iters=1)[0]
        band = band_sample(self.lab[sub], curve, self.half_thickness, self.sigma_mm, s0,
                           None if travel_n is None else travel_n, travel_t_end, iters=2)
        out = self._composite(sub, band, curve, travel_t_end)
        flat = self._buf.reshape(-1, 3)
        flat[self._flat[self._last]] = self._static[self._last]
        flat[self._flat[sub]] = out
        self._last = sub
        s_new, v_new = s_full.copy(), np.zeros(len(self.lab), bool)
        s_new[sub], v_new[sub] = band[1], True
        return self._buf, (s_new, v_new)

    def _init(self):
        """Frame buffer, pixel index maps and the static (strip-free) work pixels."""
        y0, y1, x0, x1 = self.roi
        self._buf = self.paper.copy()
        self._px = np.flatnonzero(self.mask)
        self._index = np.full((y1 - y0) * (x1 - x0), -1, np.int64)
        self._index[self._px] = np.arange(len(self._px))
        self._bg = self.paper[y0:y1, x0:x1].reshape(-1, 3)[self._px].astype(float)
        self._il = self.illum[y0:y1, x0:x1].reshape(-1)[self._px][:, None]
        cc = self.clamp_cov[:, None]
        self._static = (self._bg * (1 - cc) + cc * self.clamp_col * self._il).astype(np.float32)
        w = self.paper.shape[1]
        rr, cc_ = np.divmod(self._px, x1 - x0)
        self._flat = (y0 + rr) * w + (x0 + cc_)
        self._buf.reshape(-1, 3)[self._flat] = self._static
        self._last = np.zeros(0, np.int64)
        # lens distortion and tilt change the scale across the view by < 15 %
        self._mmpp_min = self.camera.mm_per_px(self.layout.plane_z) / 1.15

    def _composite(self, sub, band, curve, travel_t_end=0.0):
        """Strip over paper, then clamp over both, at the work pixels ``sub`` ((n, 3) linear)."""
        cov, s, d, tn, near, end, s_raw = band
        bg, il = self._bg[sub], self._il[sub]
        bgr, alpha = STRIP_COLOURS[self.look.strip]
        col = np.array(bgr, float) * il
        a = self.half_thickness
        if alpha < 1:
            out = bg * (1 - alpha * cov[:, None]) + alpha * cov[:, None] * col
            dn, tnn = d[near], None if tn is None else tn[near]
            rim = line_cover(dn, a - RIM_MM / 2, RIM_MM, self.sigma_mm, tnn) \
                + line_cover(dn, -a + RIM_MM / 2, RIM_MM, self.sigma_mm, tnn)
            # the cut end face refracts too: a rim across the band at the tip
            across = line_cover(dn, 0.0, 2 * a, self.sigma_mm, tnn)
            tt = None if not travel_t_end else np.full(len(dn), travel_t_end)
            rim_end = across * line_cover(s_raw[near], curve.s_end - RIM_MM / 2, RIM_MM,
                                          self.sigma_mm, tt)
            rim = np.clip(rim * end[near] + rim_end, 0, 1)
            out[near] *= 1 - RIM_DARK * rim[:, None]
        else:
            shade = 1 + 0.06 * np.clip(1 - (d / a) ** 2, 0, 1)
            out = bg * (1 - cov[:, None]) + cov[:, None] * col * shade[:, None]
        cc = self.clamp_cov[sub][:, None]
        return out * (1 - cc) + cc * self.clamp_col[sub] * il

    def _near_band(self, curve: Curve, travel_n, travel_t_end) -> np.ndarray:
        """Indices (into the work pixels) of those that may see this frame's band.

        A polyline of the mid-line, continued past the tip by the reach, drawn
        with a width of twice the reach (half-thickness + 6 PSF sigma + half the
        blur travel) at 1.15x the central scale of the view plus 3 px: a
        superset of the pixels the coverage can reach.
        """
        y0, y1, x0, x1 = self.roi
        trav = 0.0 if travel_n is None else 0.5 * float(np.max(np.abs(travel_n)))
        reach = self.half_thickness + 6 * self.sigma_mm + trav + abs(travel_t_end)
        t_end = curve.c[-1] - curve.c[-2]
        t_end = t_end / np.linalg.norm(t_end)
        pts = np.vstack([curve.c, curve.c[-1] + reach * t_end])
        lay, z = self.layout, self.layout.plane_z
        px = self.camera.project(np.column_stack([lay.lab_to_world(pts),
                                                  np.full(len(pts), z)]))
        half_px = int(np.ceil(reach / self._mmpp_min)) + 3
        if self._draw is None:
            self._draw = np.zeros((y1 - y0, x1 - x0), np.uint8)
        m = self._draw
        m[:] = 0
        cv2.polylines(m, [np.round((px - [x0, y0]) * 16).astype(np.int32)], False, 1,
                      2 * half_px + 1, cv2.LINE_8, 4)
        idx = self._index[np.flatnonzero(m.ravel())]
        return idx[idx >= 0]


def make_stage(look: Look, test: str, clamp_side: str, curves_lab, thickness_mm: float,
               clamp_mm: float, rng, parallax: float = 1.0, tilt_deg: float = 0.0,
               pitch_mm: float = 1.0, hull: bool = False) -> Stage:
    """Place clamp + strip in the frame, build the camera, render the paper once.

    ``curves_lab``: list of (n, 2) mid-lines (all frames) used for the layout
    and the region of interest.
    """
    jaw = float(rng.uniform(7.0, 13.0))
    back = float(rng.uniform(4.0, 8.0))
    block = (-(clamp_mm + back), 0.0, -jaw, jaw)
    sign = -1.0 if clamp_side == "right" else 1.0
    lay0 = Layout(test, sign, math.radians(tilt_deg), np.zeros(2), 0.0, block)
    pts = np.vstack(list(curves_lab) + [lay0.block_corners_lab()])
    wpts = lay0.lab_to_world(pts)
    lo, hi = wpts.min(axis=0) - 3.0, wpts.max(axis=0) + 3.0
    w, h = look.size
    mmpp = look.mm_per_px
    span = hi - lo
    need = max(span[0] / (0.8 * w), span[1] / (0.8 * h))
    if need > mmpp:                       # zoom out until the assembly fits
        mmpp = need
    fov = np.array([w, h]) * mmpp
    slack = np.maximum(fov - span, 0) * 0.35
    centre = (lo + hi) / 2 + rng.uniform(-1, 1, 2) * slack
    look_at = np.array([50.0, 50.0]) + rng.uniform(-3, 3, 2)
    origin = look_at - centre             # the clamp edge on the paper
    D = look.distance_mm
    cam = make_camera(look.size, mmpp, look_at, D, look.roll_deg, look.tilt_deg, look.k1, look.k2)
    plane_z = D * (1 - 1 / parallax)
    lay = Layout(test, sign, math.radians(tilt_deg), origin, plane_z, block)
    yy, xx = np.mgrid[0:h, 0:w]
    pix = np.stack([xx, yy], axis=-1).astype(float)
    uv = cam.cast(pix, 0.0)
    paper = paper_image(look, uv, pitch_mm, rng)
    illum = illumination(look)
    # region of interest: everything of the strip plane, projected, plus a margin
    pad = 3.0 + thickness_mm
    ring = np.vstack([pts + [dx, dy] for dx in (-pad, pad) for dy in (-pad, pad)])
    wr = lay.lab_to_world(ring)
    px = cam.project(np.column_stack([wr, np.full(len(wr), plane_z)]))
    x0, y0 = np.floor(px.min(axis=0)).astype(int) - 4
    x1, y1 = np.ceil(px.max(axis=0)).astype(int) + 5
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
    mask = _work_mask(cam, lay, curves_lab, (x0, y0, x1, y1), thickness_mm, mmpp, hull)
    sub = pix[y0:y1, x0:x1].reshape(-1, 2)[mask]
    lab = lay.world_to_lab(cam.cast(sub, plane_z))
    sigma = cam.mm_per_px(plane_z) * math.sqrt(look.psf_px ** 2 + 1 / 12)
    ccov, ccol = clamp_layer(look, lay.clamp_local(lab), block, sigma, rng)
    look = _replace_scale(look, mmpp)
    return Stage(look, cam, lay, paper, illum, (y0, y1, x0, x1), mask, lab, ccov, ccol, sigma,
                 thickness_mm / 2)


def _work_mask(cam, lay, curves_lab, box, thickness_mm, mmpp, hull):
    """Pixels of the ROI that may see the strip or the clamp (bool, flattened ROI)."""
    x0, y0, x1, y1 = box
    m = np.zeros((y1 - y0, x1 - x0), np.uint8)
    z = lay.plane_z

    def px(xy):
        p = cam.project(np.column_stack([lay.lab_to_world(xy), np.full(len(xy), z)]))
        return np.round((p - [x0, y0]) * 16).astype(np.int32)

    width = int(np.ceil((thickness_mm + 3.0) / mmpp)) + 6
    if hull:
        pts = px(np.vstack(list(curves_lab)))
        cv2.fillConvexPoly(m, cv2.convexHull(pts), 1, cv2.LINE_8, 4)
    for c in curves_lab:
        cv2.polylines(m, [px(c)], False, 1, width, cv2.LINE_8, 4)
    cv2.fillConvexPoly(m, cv2.convexHull(px(lay.block_corners_lab())), 1, cv2.LINE_8, 4)
    m = cv2.dilate(m, np.ones((7, 7), np.uint8))
    return m.ravel().astype(bool)


def _replace_scale(look: Look, mmpp: float) -> Look:
    import dataclasses
    return dataclasses.replace(look, mm_per_px=mmpp)


# ---------------------------------------------------------------- sensor + media
class Sensor:
    """Shot + read noise from a pre-drawn standard normal field (random crops per frame).

    Variance = read^2 + gain * I (DN^2); the static paper's noise sigma is
    computed once, the ROI's every frame.
    """

    def __init__(self, look: Look, rng, paper: np.ndarray, roi=None):
        w, h = look.size
        self.look, self.rng, self.roi = look, rng, roi
        self._tmp = None
        self.pool = rng.standard_normal((h + 61, w + 61, 3), dtype=np.float32)
        self.sd = self._sd(paper)

    def _sd(self, lin):
        return np.sqrt(np.float32(self.look.read_noise ** 2)
                       + np.float32(self.look.shot_gain) * np.maximum(lin, 0)).astype(np.float32)

    def __call__(self, lin: np.ndarray) -> np.ndarray:
        h, w = lin.shape[:2]
        if self.roi is not None:
            y0, y1, x0, x1 = self.roi
            self.sd[y0:y1, x0:x1] = self._sd(lin[y0:y1, x0:x1])
        else:
            self.sd = self._sd(lin)
        oy, ox = (int(v) for v in self.rng.integers(0, 61, 2))
        if self._tmp is None or self._tmp.shape != lin.shape:
            self._tmp = np.empty(lin.shape, np.float32)
        noisy = cv2.multiply(self.sd, self.pool[oy:oy + h, ox:ox + w], dst=self._tmp)
        cv2.add(noisy, lin.astype(np.float32, copy=False), dst=noisy)
        cv2.max(noisy, 0.0, dst=noisy)
        return cv2.convertScaleAbs(noisy)


def encode_photo(img: np.ndarray, look: Look, path=None) -> tuple:
    """(decoded image, written path or None): PNG lossless, JPEG at the look's quality."""
    ext = ".jpg" if look.codec == "jpg" else ".png"
    params = [cv2.IMWRITE_JPEG_QUALITY, look.jpeg_quality] if ext == ".jpg" else []
    ok, buf = cv2.imencode(ext, img, params)
    if not ok:
        raise RuntimeError("image encoding failed")
    out = None
    if path is not None:
        out = Path(path).with_suffix(ext)
        out.write_bytes(buf.tobytes())
    return cv2.imdecode(buf, cv2.IMREAD_COLOR), out


class VideoOut:
    """cv2.VideoWriter with the look's codec; the suffix follows the codec."""

    def __init__(self, path, look: Look, fps: float):
        from .looks import available_codecs
        codecs = available_codecs()
        cc = look.codec if look.codec in codecs else "mp4v"
        self.path = Path(path).with_suffix(codecs.get(cc, ".mp4"))
        self.codec = cc
        self.w = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*cc), fps, look.size)
        if not self.w.isOpened():
            raise RuntimeError(f"cannot open a {cc} writer for {self.path}")

    def write(self, img):
        self.w.write(img)

    def close(self):
        self.w.release()


def write_truth(truth: dict, media_path) -> Path:
    p = Path(str(media_path) + ".truth.json")
    p.write_text(json.dumps(truth, indent=1, default=_json_default))
    return p


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(type(o))
