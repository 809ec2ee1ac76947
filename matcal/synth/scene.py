"""Where the lab frame, the clamp and the strip sit on the graph paper.

The lab frame (docs/internals.md) is gravity-aligned with its origin at the
clamp edge on the strip's mid-line. A :class:`Scene` maps it to the paper
frame of :mod:`matcal.synth.camera`::

    paper_uv = origin_paper_mm + Rot(-gravity_tilt) @ M @ lab_xy

``M`` mirrors x for a right-hand sag clamp. ``gravity_tilt_deg`` > 0 means the
graph paper is turned counter-clockwise (as the camera sees it) relative to the
true vertical, so in the image the strip and clamp appear turned clockwise
relative to the grid. The strip and the clamp lie in the plane
``strip_depth_mm`` in front of the paper.

:class:`RenderOptions` is how the scene looks: colours (BGR, 0-255), line
widths, light, noise, blur, encoding; :meth:`RenderOptions.clean` gives a
noise-free, evenly lit look for exact geometric tests.

Drawing primitives: the paper is drawn by inverse mapping (every pixel
traced back through the lens onto the paper, printed lines evaluated there
analytically, PSF then pixel integration); the strip and clamp are lab-frame
polygons mapped to the strip plane and through the lens, filled at
``strip_supersample`` x resolution in staggered passes and area-averaged.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from ..errors import InputError
from .camera import SynthCamera

__all__ = ["Scene", "default_scene", "clamp_polygon_lab", "strip_outline_lab",
           "RenderOptions", "strip_look", "render_paper", "light_field", "apply_optics"]


@dataclass(frozen=True)
class Scene:
    """Placement of the experiment on the paper.

    Parameters
    ----------
    origin_paper_mm : (2,) tuple, mm
        Paper position of the lab origin (clamp edge, strip mid-line).
    orientation : str
        ``"sag-left"``, ``"sag-right"`` or ``"decay-top"``.
    gravity_tilt_deg : float
        Paper rotation relative to true vertical (see module doc).
    strip_depth_mm : float
        Height of the strip/clamp plane in front of the paper (>= 0).
    clamp_jaw_mm : float
        How far the clamp block extends beyond each face of the strip.
    clamp_extra_mm : float
        How far the block extends behind the clamped length.
    """

    origin_paper_mm: tuple = (20.37, 95.62)
    orientation: str = "sag-left"
    gravity_tilt_deg: float = 0.0
    strip_depth_mm: float = 0.0
    clamp_jaw_mm: float = 8.0
    clamp_extra_mm: float = 6.0

    def __post_init__(self):
        if self.orientation not in ("sag-left", "sag-right", "decay-top"):
            raise InputError(f"scene orientation must be sag-left|sag-right|decay-top, "
                             f"got {self.orientation!r}")
        if not self.strip_depth_mm >= 0:
            raise InputError(f"strip_depth_mm must be >= 0, got {self.strip_depth_mm}")
        if abs(self.gravity_tilt_deg) > 30:
            raise InputError(f"gravity_tilt must be within +-30 deg, got {self.gravity_tilt_deg}")
        object.__setattr__(self, "origin_paper_mm", tuple(float(v) for v in self.origin_paper_mm))

    def replace(self, **kw) -> "Scene":
        return replace(self, **kw)

    @property
    def lab_to_paper(self) -> np.ndarray:
        """Affine map lab mm -> paper mm, (2, 3): ``[A | b]``."""
        a = np.deg2rad(-self.gravity_tilt_deg)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        mirror = np.diag([-1.0, 1.0]) if self.orientation == "sag-right" else np.eye(2)
        return np.column_stack([rot @ mirror, np.asarray(self.origin_paper_mm)])

    def to_paper(self, xy_lab_mm) -> np.ndarray:
        """Lab-frame points (..., 2) mm -> paper frame (..., 2) mm."""
        A = self.lab_to_paper
        return np.asarray(xy_lab_mm, float) @ A[:, :2].T + A[:, 2]

    def to_lab(self, uv_paper_mm) -> np.ndarray:
        """Paper-frame points (..., 2) mm -> lab frame (..., 2) mm."""
        A = self.lab_to_paper
        return (np.asarray(uv_paper_mm, float) - A[:, 2]) @ np.linalg.inv(A[:, :2]).T

    def to_dict(self) -> dict:
        return {"origin_paper_mm": list(self.origin_paper_mm), "orientation": self.orientation,
                "gravity_tilt_deg": self.gravity_tilt_deg, "strip_depth_mm": self.strip_depth_mm,
                "clamp_jaw_mm": self.clamp_jaw_mm, "clamp_extra_mm": self.clamp_extra_mm,
                "lab_to_paper": self.lab_to_paper.tolist()}


def default_scene(spec, **kw) -> Scene:
    """The scene a specimen's setup implies (orientation from ``setup.clamp_side``)."""
    if spec.setup.test == "decay":
        orient = "decay-top"
        origin = (0.37, 0.62)
    else:
        orient = "sag-left" if spec.setup.clamp_side == "left" else "sag-right"
        origin = (0.37, 0.62) if orient == "sag-left" else (0.63, 0.62)
    kw.setdefault("orientation", orient)
    kw.setdefault("origin_paper_mm", origin)
    return Scene(**kw)


def clamp_polygon_lab(spec, scene: Scene) -> np.ndarray:
    """Clamp block outline in the lab frame, (4, 2) mm; its free face is the clamp edge."""
    g = spec.geometry
    half = g.thickness_mm / 2.0 + scene.clamp_jaw_mm
    back = g.clamp_mm + scene.clamp_extra_mm
    if scene.orientation == "decay-top":
        return np.array([[-half, 0.0], [half, 0.0], [half, back], [-half, back]])
    return np.array([[-back, -half], [0.0, -half], [0.0, half], [-back, half]])


def strip_outline_lab(centerline_mm: np.ndarray, thickness_mm: float, clamp_mm: float,
                      orientation: str, inset_mm: float = 0.0) -> np.ndarray:
    """Closed outline of the strip band (clamped part included), (m, 2) lab mm.

    The band is ``thickness_mm`` wide around the mid-line, with a square tip
    end; the clamped part continues straight behind the clamp edge.
    ``inset_mm`` shrinks the band on every side (used for edge rims).
    """
    c = np.asarray(centerline_mm, float)
    if c.ndim != 2 or c.shape[1] != 2 or len(c) < 2:
        raise InputError("centerline_mm must be an (n, 2) array with n >= 2")
    back = np.array([0.0, 1.0]) if orientation == "decay-top" else np.array([-1.0, 0.0])
    root = c[0] + back * clamp_mm
    pts = np.vstack([root, c])
    d = np.gradient(pts, axis=0)
    d[0] = pts[1] - pts[0]
    t = d / np.linalg.norm(d, axis=1, keepdims=True)
    n = np.column_stack([-t[:, 1], t[:, 0]])
    hw = thickness_mm / 2.0 - inset_mm
    if inset_mm:
        tip = pts[-1] - t[-1] * inset_mm
        pts = np.vstack([pts[:-1], tip])
    left, right = pts + hw * n, pts - hw * n
    return np.vstack([left, right[::-1]])


# ---------------------------------------------------------------- look

_OPAQUE_BLUE = (170.0, 90.0, 30.0)
_TRANSLUCENT_WHITE = (250.0, 250.0, 248.0)


@dataclass(frozen=True)
class RenderOptions:
    """Appearance and sensor settings (everything that is not geometry or physics).

    Parameters
    ----------
    supersample : int
        Sub-samples per pixel side for the paper (analytic line coverage per sample).
    strip_supersample : int
        Sub-samples per pixel side for the strip and clamp polygons.
    paper_bgr, minor_bgr, major_bgr : 3-tuple
        Paper and ink colours (ink acts as a transmission filter on the paper).
    minor_width_mm, major_width_mm : float
        Printed line widths; ``major_every`` minor pitches between major lines.
    clamp_bgr : 3-tuple
        Clamp block colour; ``clamp_shading`` darkens it towards the far side.
    strip : str or None
        ``"opaque"`` / ``"translucent"``; None picks from the material name
        (``"ecoflex"`` -> translucent, else opaque).
    strip_bgr : 3-tuple or None
        Strip colour (default blue for opaque, white for translucent).
    strip_alpha : float or None
        Opacity (default 1.0 opaque, 0.55 translucent).
    rim_mm, rim_darkening : float
        Translucent strips: width and relative darkening of the refracting edge rim.
    optics_blur_px : float
        Gaussian sigma of the lens point-spread function, px (applied to the
        whole picture; it keeps line centroids unbiased under pixel sampling).
    shading : float
        Relative brightness variation along an opaque strip (slight shading).
    vignetting : float
        Relative light fall-off at the image corners.
    light_gradient : float
        Relative light change across the image (from the upper left).
    texture : float
        Relative amplitude of the paper texture (smooth random field).
    read_noise : float
        Read-noise sigma, DN.
    shot_noise : float
        Shot-noise variance per DN of signal (variance = read^2 + shot * I).
    jpeg_quality : int
        Quality for ``.jpg`` output.
    shutter_s : float
        Exposure time (motion blur is integrated over it).
    blur_subframes : int or None
        Sub-frames per exposure; None: enough to move the tip < 0.5 px per
        sub-frame (at most 32).
    codec : str or None
        FourCC for video files; None: ``mp4v`` for .mp4, ``FFV1`` for .mkv/.avi.
    rolling_shutter_s : float
        Read-out time from the top to the bottom row (0: global shutter). Row
        ``y`` of frame ``i`` is exposed around ``t_i + (y/(H-1) - 1/2) R``.
    flicker, flicker_hz : float
        Relative amplitude and frequency of the light's flicker (mains lamps:
        100 or 120 Hz), averaged over each row's exposure.
    """

    supersample: int = 3
    strip_supersample: int = 8
    paper_bgr: tuple = (226.0, 232.0, 236.0)
    minor_bgr: tuple = (150.0, 205.0, 165.0)
    major_bgr: tuple = (70.0, 150.0, 80.0)
    minor_width_mm: float = 0.12
    major_width_mm: float = 0.35
    major_every: int = 10
    clamp_bgr: tuple = (38.0, 36.0, 34.0)
    clamp_shading: float = 0.15
    strip: str | None = None
    strip_bgr: tuple | None = None
    strip_alpha: float | None = None
    rim_mm: float = 0.15
    rim_darkening: float = 0.25
    optics_blur_px: float = 0.6
    shading: float = 0.06
    vignetting: float = 0.18
    light_gradient: float = 0.10
    texture: float = 0.015
    read_noise: float = 1.5
    shot_noise: float = 0.04
    jpeg_quality: int = 92
    shutter_s: float = 1.0 / 120.0
    blur_subframes: int | None = None
    codec: str | None = None
    rolling_shutter_s: float = 0.0
    flicker: float = 0.0
    flicker_hz: float = 100.0

    def __post_init__(self):
        if self.supersample < 1 or self.strip_supersample < 1:
            raise InputError("supersample factors must be >= 1")
        if self.strip not in (None, "opaque", "translucent"):
            raise InputError(f"strip look must be 'opaque' or 'translucent', got {self.strip!r}")
        if self.read_noise < 0 or self.shot_noise < 0:
            raise InputError("noise levels must be >= 0")
        if self.optics_blur_px < 0:
            raise InputError(f"optics_blur_px must be >= 0, got {self.optics_blur_px}")
        if self.rolling_shutter_s < 0 or not 0 <= self.flicker < 1 or self.flicker_hz <= 0:
            raise InputError("rolling_shutter_s must be >= 0, flicker in [0, 1), flicker_hz > 0")
        if self.shutter_s < 0:
            raise InputError(f"shutter_s must be >= 0, got {self.shutter_s}")

    @classmethod
    def clean(cls, **kw) -> "RenderOptions":
        """No noise, no texture, even light: for exact geometric checks."""
        base = dict(vignetting=0.0, light_gradient=0.0, texture=0.0, read_noise=0.0,
                    shot_noise=0.0, shading=0.0, shutter_s=0.0,
                    optics_blur_px=0.0, clamp_shading=0.0)
        base.update(kw)
        return cls(**base)

    def replace(self, **kw) -> "RenderOptions":
        return replace(self, **kw)

    def to_dict(self) -> dict:
        return asdict(self)


def strip_look(opts: RenderOptions, material_name: str) -> tuple[str, tuple, float]:
    """(kind, bgr, alpha) of the strip for a material name and options."""
    kind = opts.strip
    if kind is None:
        kind = "translucent" if "ecoflex" in material_name.lower() else "opaque"
    if kind == "translucent":
        bgr = opts.strip_bgr or _TRANSLUCENT_WHITE
        alpha = 0.55 if opts.strip_alpha is None else opts.strip_alpha
    else:
        bgr = opts.strip_bgr or _OPAQUE_BLUE
        alpha = 1.0 if opts.strip_alpha is None else opts.strip_alpha
    if not 0 < alpha <= 1:
        raise InputError(f"strip_alpha must be in (0, 1], got {alpha}")
    return kind, tuple(float(c) for c in bgr), float(alpha)


# ---------------------------------------------------------------- paper
def _line_profile(width: float, sigma: float, blur: float):
    """Coverage of a printed line vs distance ``d`` from its centre line, mm -> 0..1.

    ``width`` convolved with the lens PSF (Gaussian ``sigma`` mm) when
    ``sigma > 0``, else a box ramp of ``blur`` mm (sub-sample anti-aliasing).
    Tabulated once; evaluated by interpolation.
    """
    from scipy.special import erf

    reach = 0.5 * width + (6.0 * sigma if sigma > 0 else blur)
    d = np.linspace(0.0, reach, 4001)
    if sigma > 0:
        k = 1.0 / (np.sqrt(2.0) * sigma)
        c = 0.5 * (erf((0.5 * width - d) * k) + erf((0.5 * width + d) * k))
    else:
        c = np.clip((0.5 * width - d) / blur + 0.5, 0.0, 1.0)
    return lambda x, pitch: np.interp(np.abs(x - pitch * np.round(x / pitch)), d, c, right=0.0)


def render_paper(camera: SynthCamera, pitch_mm: float, opts: RenderOptions) -> np.ndarray:
    """Graph paper as the camera sees it (no light/noise), (H, W, 3) float32 BGR.

    Each printed line is its width convolved with the lens PSF, sampled at
    sub-samples and area-averaged (pixel integration), in that physical order.
    Paper coordinates are traced exactly at every pixel centre; the
    ``supersample**2`` sub-samples of a pixel use the local Jacobian of that
    map (its curvature over one pixel is below 1e-6 mm for these cameras).
    """
    W, H, ss = camera.width_px, camera.height_px, opts.supersample
    paper = np.asarray(opts.paper_bgr, np.float32)
    t_minor = 1.0 - np.asarray(opts.minor_bgr, np.float32) / paper
    t_major = 1.0 - np.asarray(opts.major_bgr, np.float32) / paper
    major = pitch_mm * opts.major_every
    mmpp = camera.mm_per_px()
    sigma = opts.optics_blur_px * mmpp
    prof_M = _line_profile(opts.major_width_mm, sigma, mmpp / ss)
    prof_m = _line_profile(opts.minor_width_mm, sigma, mmpp / ss)
    y, x = np.mgrid[0:H, 0:W].astype(float)
    uv = camera.unproject(np.stack([x, y], axis=-1))
    du_dx = np.gradient(uv, axis=1)
    du_dy = np.gradient(uv, axis=0)
    acc = np.zeros((H, W, 3), np.float32)
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    for ox in offs:
        for oy in offs:
            q = uv + ox * du_dx + oy * du_dy
            t = np.ones((H, W, 3), np.float32)
            for k in range(2):
                cM = prof_M(q[..., k], major).astype(np.float32)
                cm = prof_m(q[..., k], pitch_mm).astype(np.float32)
                is_major = np.abs(np.round(q[..., k] / pitch_mm)) % opts.major_every == 0
                cm[is_major] = 0.0
                t *= (1.0 - cM[..., None] * t_major) * (1.0 - cm[..., None] * t_minor)
            acc += t
    return acc * (paper / (ss * ss))


def apply_optics(cov: np.ndarray, opts: RenderOptions) -> np.ndarray:
    """Lens PSF (Gaussian, ``opts.optics_blur_px``) on a coverage map (strip, clamp)."""
    import cv2

    if opts.optics_blur_px <= 0:
        return cov
    return cv2.GaussianBlur(cov, (0, 0), opts.optics_blur_px, borderType=cv2.BORDER_REPLICATE)


def light_field(camera: SynthCamera, opts: RenderOptions, rng) -> np.ndarray:
    """Illumination x paper texture gain, (H, W) float32 (1 = nominal)."""
    import cv2

    W, H = camera.width_px, camera.height_px
    y, x = np.mgrid[0:H, 0:W].astype(np.float32)
    xr, yr = x / (W - 1) - 0.5, y / (H - 1) - 0.5
    g = 1.0 - opts.vignetting * (xr * xr + yr * yr) / 0.5
    g *= 1.0 - opts.light_gradient * (0.6 * xr + 0.4 * yr)
    if opts.texture > 0:
        tex = rng.standard_normal((H, W)).astype(np.float32)
        tex = cv2.GaussianBlur(tex, (0, 0), 1.2) * 3.0 + cv2.GaussianBlur(
            rng.standard_normal((H, W)).astype(np.float32), (0, 0), 12.0) * 20.0
        g *= 1.0 + opts.texture * tex / max(tex.std(), 1e-6)
    return g.astype(np.float32)


# ---------------------------------------------------------------- polygons
def _polygon_px(camera, scene, poly_lab):
    return camera.project(scene.to_paper(poly_lab), h_mm=scene.strip_depth_mm)


#: cv2.fillPoly fills sub-pixels whose centres lie up to about half a sub-pixel
#: outside an edge; polygons are inset by this much first (see tests).
_FILL_BIAS_SUBPX = 0.5


#: sub-sample stagger of successive fill passes (a 4-rook pattern, in sub-samples,
#: mean zero): edges aligned with the pixel grid are resolved to 1/(4 ss) px
#: instead of 1/ss, at the price of a +-0.375 sub-sample smear.
_STAGGER = (np.array([[0.0, 1.0], [1.0, 3.0], [2.0, 0.0], [3.0, 2.0]]) + 0.5) / 4.0 - 0.5


def _inset_px(poly: np.ndarray, d: float) -> np.ndarray:
    """Move every edge of a closed polygon inwards by ``d`` px (mitred corners)."""
    p = np.asarray(poly, float)
    keep = np.hypot(*(np.roll(p, -1, axis=0) - p).T) > 1e-9
    p = p[keep]
    area2 = np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
    e = np.roll(p, -1, axis=0) - p
    n = np.column_stack([e[:, 1], -e[:, 0]]) / np.hypot(e[:, 0], e[:, 1])[:, None]
    n *= -np.sign(area2)                     # inward normals
    n_prev = np.roll(n, 1, axis=0)
    m = (n + n_prev) / (1.0 + np.sum(n * n_prev, axis=1))[:, None]
    return p + d * m


def _cover(polys_px: list, box, ss: int, subframes: list | None = None,
           phase: int | None = None) -> np.ndarray:
    """Area coverage (0-1) of filled pixel polygons in ``box`` = (x0, y0, w, h).

    Passes are filled with the sub-sample stagger ``_STAGGER`` (4 passes for a
    still), accumulated at the sub-sample resolution and area-averaged once.
    With ``subframes`` (a list of polygon lists), the coverage is the mean over
    them (motion blur): the sub-frames are accumulated at the sub-sample
    resolution and area-averaged once.
    """
    import cv2

    x0, y0, w, h = box
    shift = 8
    frames = subframes if subframes is not None else [polys_px]
    if phase is not None:                            # one pass with a given stagger phase
        frames = [[p + _STAGGER[phase % len(_STAGGER)] / ss for p in f] for f in frames]
    else:
        if len(frames) % len(_STAGGER):              # every stagger phase equally often
            frames = [f for f in frames for _ in _STAGGER]
        frames = [[p + _STAGGER[j % len(_STAGGER)] / ss for p in f] for j, f in enumerate(frames)]
    canvas = np.zeros((h * ss, w * ss), np.uint8)
    acc = np.zeros((h * ss, w * ss), np.uint16)
    for polys in frames:
        pts = [np.round(((_inset_px(p, _FILL_BIAS_SUBPX / ss) - [x0, y0] + 0.5) * ss - 0.5)
                        * (1 << shift)).astype(np.int32) for p in polys]
        cv2.fillPoly(canvas, pts, 1, lineType=cv2.LINE_8, shift=shift)
        allp = np.vstack(pts) >> shift           # add and clear only this pass's box
        c0, r0 = np.maximum(allp.min(axis=0) - 2, 0)
        c1, r1 = allp.max(axis=0) + 3
        region = (slice(r0, r1), slice(c0, c1))
        np.add(acc[region], canvas[region], out=acc[region])
        canvas[region] = 0
    total = acc.astype(np.float32)
    total *= 1.0 / len(frames)
    return cv2.resize(total, (w, h), interpolation=cv2.INTER_AREA)


def _box(polys_px: list, camera, pad: int = 6):
    allp = np.vstack(polys_px)
    x0 = int(np.clip(np.floor(allp[:, 0].min()) - pad, 0, camera.width_px))
    y0 = int(np.clip(np.floor(allp[:, 1].min()) - pad, 0, camera.height_px))
    x1 = int(np.clip(np.ceil(allp[:, 0].max()) + pad, 0, camera.width_px))
    y1 = int(np.clip(np.ceil(allp[:, 1].max()) + pad, 0, camera.height_px))
    return x0, y0, max(x1 - x0, 0), max(y1 - y0, 0)


def _dense(centerline: np.ndarray, step_mm: float = 0.2) -> np.ndarray:
    """Smooth (cubic spline in arc length) resampling of a centerline, keeps its points."""
    from scipy.interpolate import CubicSpline

    c = np.asarray(centerline, float)
    keep = np.concatenate([[True], np.hypot(*np.diff(c, axis=0).T) > 1e-9])
    c = c[keep]                                   # repeated points carry no direction
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(c, axis=0).T))])
    if len(c) < 4 or s[-1] <= 0:
        return c
    n = max(int(np.ceil(s[-1] / step_mm)), len(c))
    si = np.union1d(np.linspace(0, s[-1], n + 1), s)
    return CubicSpline(s, c, axis=0)(si)
