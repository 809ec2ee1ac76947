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
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from ..errors import InputError

__all__ = ["Scene", "default_scene", "clamp_polygon_lab", "strip_outline_lab",
           "RenderOptions", "strip_look"]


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

    def __post_init__(self):
        if self.supersample < 1 or self.strip_supersample < 1:
            raise InputError("supersample factors must be >= 1")
        if self.strip not in (None, "opaque", "translucent"):
            raise InputError(f"strip look must be 'opaque' or 'translucent', got {self.strip!r}")
        if self.read_noise < 0 or self.shot_noise < 0:
            raise InputError("noise levels must be >= 0")
        if self.optics_blur_px < 0:
            raise InputError(f"optics_blur_px must be >= 0, got {self.optics_blur_px}")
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
