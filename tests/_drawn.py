"""Minimal drawn scenes for the video tests: graph paper, a clamp block, a strip.

Drawn here with OpenCV polygons (4x supersampled, area-averaged), not with
``matcal.synth``: the tracker must not lean on one renderer's habits. The
camera is an affine map (``px_per_mm``, no distortion); the grid's phase is
free. Truth (image px): the strip's mid-line, its root on the clamp face
(the lab origin) and its tip.

Clamp looks:
``dark``  -- anodised near-black block, two screws, darker split line;
``alu``   -- bare aluminium (mid grey, brushed), dark split line, shadowed chamfer;
``white`` -- 3D-printed white (brighter than the paper, layer lines), grey split line.
The split line is the jaws' parting line, along the face normal, ending
where the strip leaves the block.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SS = 4                                   # supersampling factor

LOOKS = ("dark", "alu", "white")


@dataclass(frozen=True)
class Drawn:
    image: np.ndarray          # (h, w, 3) uint8 BGR
    centerline_px: np.ndarray  # (n, 2) mid-line, root first
    origin_px: np.ndarray      # (2,) root on the clamp face
    tip_px: np.ndarray         # (2,)
    mm_per_px: float


def centerline(root_px, normal, length_px, root_deg, bend_deg, n=400):
    """Mid-line leaving ``root_px`` along ``normal`` rotated by ``root_deg``; the
    direction turns by ``bend_deg`` towards image +y over the length ((s/L)^1.4)."""
    s = np.linspace(0.0, length_px, n)
    a0 = np.arctan2(normal[1], normal[0]) + np.deg2rad(root_deg)
    down = np.pi / 2
    turn = np.sign(np.sin(down - a0)) * np.deg2rad(bend_deg) * (s / length_px) ** 1.4
    a = a0 + turn
    ds = np.diff(s, prepend=0.0)
    xy = np.column_stack([np.cumsum(np.cos(a) * ds), np.cumsum(np.sin(a) * ds)])
    return root_px + xy - xy[0]


def _poly(cl, half_w):
    d = np.gradient(cl, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    nrm = np.column_stack([-d[:, 1], d[:, 0]])
    return np.vstack([cl + half_w * nrm, (cl - half_w * nrm)[::-1]])


def _fill(mask_shape, pts, value=1.0):
    import cv2
    m = np.zeros(mask_shape, np.float32)
    p = np.round(np.asarray(pts) * SS * 16).astype(np.int32)
    cv2.fillPoly(m, [p], value, lineType=cv2.LINE_AA, shift=4)
    return m


def _lines(shape, ppm, phase_px, grid_bgr, major_bgr, rng):
    """Paper with 1 mm minor and 10 mm major lines (supersampled)."""
    H, W = shape
    img = np.empty((H, W, 3), np.float32)
    img[:] = (228.0, 236.0, 240.0)
    img *= 1.0 + 0.04 * np.linspace(-1, 1, W)[None, :, None]      # light gradient
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32) / SS
    for axis, coord in ((0, xx), (1, yy)):
        u = (coord - phase_px[axis]) / ppm                           # mm
        k = np.round(u)
        dist = np.abs(u - k) * ppm                                   # px to nearest line
        major = (np.mod(k, 10) == 0)
        wid = np.where(major, 0.30, 0.12) * ppm / 2
        cov = np.clip(wid + 0.5 / SS - dist, 0, 1.0 / SS) * SS
        col = np.where(major[..., None], np.asarray(major_bgr, np.float32),
                       np.asarray(grid_bgr, np.float32))
        img = img * (1 - cov[..., None]) + col * cov[..., None]
    return img


def _clamp(img, look, box, split_x, face_y, ppm, rng):
    """Paint the clamp block (top side) in place, supersampled coordinates."""
    x0, x1 = box
    H, W = img.shape[:2]
    y1 = int(face_y * SS)
    blk = img[:y1, int(x0 * SS):int(x1 * SS)]
    h, w = blk.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32) / SS
    if look == "dark":
        base = 42.0 + 6.0 * rng.standard_normal((1, w)).repeat(h, 0) * 0.3
        blk[:] = base[..., None] * np.array([1.0, 0.98, 0.95])
        for cx in (0.25 * (x1 - x0), 0.75 * (x1 - x0)):
            r = np.hypot(xx - cx, yy - 0.45 * face_y)
            ring = (r < 1.6 * ppm) & (r > 1.2 * ppm)
            blk[ring] = 115.0
            blk[r < 0.7 * ppm] = 20.0
        split, split_col, chamfer = 0.25, 12.0, None
    elif look == "alu":
        brushed = 4.0 * rng.standard_normal((h, 1)).repeat(w, 1)
        blk[:] = (168.0 + 10.0 * yy / face_y + brushed)[..., None] * np.array([1.0, 1.01, 1.02])
        split, split_col, chamfer = 0.25, 45.0, 95.0
    else:
        layers = 5.0 * (np.mod(yy * SS, 0.2 * ppm * SS) < 0.1 * ppm * SS)
        blk[:] = (250.0 - layers)[..., None]
        split, split_col, chamfer = 0.2, 150.0, None
    sx = (split_x - x0) * SS
    cols = np.abs(np.arange(w) / 1.0 - sx) < split * ppm * SS / 2
    blk[:, cols] = split_col
    if chamfer is not None:
        blk[-int(0.4 * ppm * SS):] = chamfer
    if look == "white":                       # soft shadow on the paper below the face
        yb = np.arange(y1, min(H, y1 + int(1.2 * ppm * SS)))
        sh = 1.0 - 0.10 * np.exp(-(yb - y1) / (0.4 * ppm * SS))
        img[yb, int(x0 * SS):int(x1 * SS)] *= sh[:, None, None]


def draw_decay_frame(look="dark", root_deg=0.0, bend_deg=None, size=(480, 400), ppm=5.0,
                     length_mm=50.0, thickness_mm=2.1, strip_bgr=(150.0, 60.0, 30.0),
                     strip_alpha=1.0, rim=0.0, phase_px=(3.3, 1.7), root_x=None,
                     block_x=None, face_y=40.0, noise=1.5, blur_px=0.6, seed=0):
    """A top clamp and a strip hanging from it (``size`` = (w, h) px).

    ``root_deg`` rotates the strip's root away from the face normal (image
    +y); the strip bends back towards gravity by ``bend_deg`` (default
    ``|root_deg| / 2``: a hanging strip's own curvature) over its length.
    ``rim`` darkens the edges (translucent look: refraction) by that fraction.
    The 24 mm wide block is centred on ``block_x`` (default: the root, where
    the split line is).
    """
    import cv2
    rng = np.random.default_rng(seed)
    W, H = size
    root_x = W / 2 + 0.37 * ppm if root_x is None else root_x
    img = _lines((H * SS, W * SS), ppm, phase_px, (150.0, 190.0, 140.0), (90.0, 150.0, 70.0), rng)
    bw = 24.0 * ppm
    bx = root_x if block_x is None else block_x
    _clamp(img, look, (bx - bw / 2, bx + bw / 2), root_x, face_y, ppm, rng)
    bend = 0.5 * abs(root_deg) if bend_deg is None else bend_deg
    cl = centerline(np.array([root_x, face_y]), np.array([0.0, 1.0]), length_mm * ppm,
                    root_deg, bend)
    poly = _poly(cl, thickness_mm * ppm / 2) * 1.0
    # the strip starts inside the clamp (hidden): extend it back into the block
    back = face_y - 3.0 * ppm
    m = _fill(img.shape[:2], np.vstack([poly, [[poly[-1][0], back], [poly[0][0], back]]]))
    m[: int(face_y * SS)] = 0.0
    col = np.asarray(strip_bgr, np.float32)
    a = strip_alpha * m[..., None]
    img = img * (1 - a) + col * a
    if rim > 0:
        mb = cv2.GaussianBlur(m, (0, 0), 0.06 * ppm * SS)
        edge = np.hypot(cv2.Sobel(mb, cv2.CV_32F, 1, 0), cv2.Sobel(mb, cv2.CV_32F, 0, 1))
        edge = edge / max(float(np.percentile(edge[edge > 0], 99)), 1e-6)
        img *= 1.0 - rim * np.clip(edge, 0, 1)[..., None]
    small = cv2.resize(img, (W, H), interpolation=cv2.INTER_AREA)
    if blur_px > 0:
        small = cv2.GaussianBlur(small, (0, 0), blur_px)
    small = small + noise * rng.standard_normal(small.shape)
    out = np.clip(np.round(small), 0, 255).astype(np.uint8)
    shift = -0.5 + 0.5 / SS                  # drawing coordinates -> pixel-centre px
    c = cl + shift
    face = face_y - 0.5 / SS + shift         # the block's last row edge, px
    d = c[1] - c[0]
    origin = c[0] + d * (face - c[0, 1]) / d[1]
    return Drawn(image=out, centerline_px=c, origin_px=origin, tip_px=c[-1], mm_per_px=1.0 / ppm)
