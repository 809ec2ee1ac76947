"""Domain randomisation: what the scene looks like (paper, grid, clamp, strip, light, sensor).

A :class:`Look` is a frozen bag of appearance parameters; :func:`random_look`
draws one. The drawing functions here turn paper coordinates and lab-frame
distances into colours; the geometry (where each pixel lands) is the
camera's business (``camera.py``), the strip's coverage ``raster.py``'s.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import cv2
import numpy as np
from scipy.special import ndtr

__all__ = ["Look", "random_look", "CLAMP_LOOKS", "STRIP_COLOURS", "GRID_INKS", "available_codecs",
           "paper_image", "clamp_layer"]

#: clamp blocks: body BGR, split-line BGR, screws drawn, texture kind
CLAMP_LOOKS = {
    "anodised": {"body": (38, 36, 40), "split": (12, 12, 14), "screws": True, "texture": "matte"},
    "aluminium": {"body": (158, 160, 166), "split": (70, 70, 74), "screws": True,
                  "texture": "brushed"},
    "printed_white": {"body": (226, 230, 232), "split": (150, 152, 156), "screws": False,
                      "texture": "layers"},
}
#: strip colours (BGR) and opacity; "white_translucent" shows the grid through it
STRIP_COLOURS = {
    "blue": ((175, 95, 35), 1.0), "red": ((40, 45, 185), 1.0), "black": ((28, 28, 30), 1.0),
    "white_translucent": ((236, 238, 238), 0.5),
}
#: grid inks as BGR transmission of a fully inked pixel (minor, major)
GRID_INKS = {
    "green": ((0.55, 0.78, 0.45), (0.25, 0.55, 0.18)),
    "blue": ((0.85, 0.65, 0.45), (0.70, 0.35, 0.15)),
    "red": ((0.55, 0.55, 0.85), (0.25, 0.25, 0.75)),
    "orange": ((0.45, 0.70, 0.92), (0.15, 0.45, 0.85)),
}

_CODECS: dict | None = None


def available_codecs() -> dict:
    """Video codecs this OpenCV build can write: {fourcc: suffix} (probed once)."""
    global _CODECS
    if _CODECS is None:
        import os
        import tempfile
        out = {}
        with tempfile.TemporaryDirectory() as d:
            for cc, suf in (("mp4v", ".mp4"), ("MJPG", ".avi"), ("avc1", ".mp4")):
                p = os.path.join(d, "probe" + suf)
                w = cv2.VideoWriter(p, cv2.VideoWriter_fourcc(*cc), 30, (64, 48))
                ok = w.isOpened()
                if ok:
                    w.write(np.zeros((48, 64, 3), np.uint8))
                w.release()
                if ok and os.path.getsize(p) > 0:
                    out[cc] = suf
        _CODECS = out
    return dict(_CODECS)


@dataclass(frozen=True)
class Look:
    """Appearance of one scene (all randomised by :func:`random_look`)."""

    size: tuple = (1280, 720)
    mm_per_px: float = 0.15
    distance_mm: float = 400.0
    roll_deg: float = 0.0
    tilt_deg: tuple = (0.0, 0.0)
    k1: float = 0.0
    k2: float = 0.0
    paper_bgr: tuple = (232, 238, 240)
    paper_texture: float = 0.015          # relative rms of the smooth paper texture
    grid_ink: str = "green"
    ink_strength: float = 1.0              # scales (1 - transmission)
    minor_mm: float = 0.12
    major_mm: float = 0.35
    grid_offset_mm: tuple = (0.0, 0.0)
    clamp: str = "anodised"
    clamp_split_mm: float = 0.5
    strip: str = "blue"
    light_gradient: tuple = (0.0, 0.0)     # relative brightness change across the frame (x, y)
    vignetting: float = 0.1                # relative darkening at the corners
    psf_px: float = 0.6
    read_noise: float = 1.5                # DN
    shot_gain: float = 0.04                # DN per DN
    codec: str = "png"                     # photos: png / jpg; videos: a fourcc
    jpeg_quality: int = 92
    shutter_s: float = 1 / 120
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)


#: strip colour -> grid inks of (nearly) the same hue (the strip's contrast lies along the ink)
SAME_HUE = {"blue": ("blue",), "red": ("red", "orange")}


def random_look(rng: np.random.Generator, video: bool = False, strip: str | None = None,
                clamp: str | None = None, size=None, supported: bool = False) -> Look:
    """Draw a look; ``strip``/``clamp``/``size`` fix those choices when given.

    ``supported=True`` keeps to what matcal's filming guide (docs/measurement.md)
    asks for: a dark matte clamp, a strip colour unlike the grid ink's, no black
    strip against the dark clamp, no translucent strip in a video.
    """
    if supported:
        clamp = clamp or "anodised"
        if strip is None:
            pool = ["blue", "red"] + ([] if video else ["white_translucent"])
            strip = pool[int(rng.integers(len(pool)))]
    size = tuple(size) if size is not None else \
        [(1280, 720), (1920, 1080)][int(rng.integers(2))]
    mmpp = float(rng.uniform(0.11, 0.17)) * 1280.0 / size[0]
    if video:
        codecs = list(available_codecs())
        codec = codecs[int(rng.integers(len(codecs)))]
    else:
        codec = ["png", "jpg"][int(rng.integers(2))]
    k1 = float(rng.uniform(-0.06, 0.0))
    return Look(
        size=size, mm_per_px=mmpp, distance_mm=float(rng.uniform(300, 600)),
        roll_deg=float(rng.uniform(-1, 1)), tilt_deg=tuple(rng.uniform(-2, 2, 2).tolist()),
        k1=k1, k2=float(rng.uniform(-0.5, 0.5) * abs(k1)),
        paper_bgr=tuple(int(v) for v in rng.integers(205, 248, 3)),
        paper_texture=float(rng.uniform(0.005, 0.03)),
        grid_ink=_ink(rng, strip if supported else None),
        ink_strength=float(rng.uniform(0.6, 1.0)),
        minor_mm=float(rng.uniform(0.08, 0.2)), major_mm=float(rng.uniform(0.25, 0.5)),
        grid_offset_mm=tuple(rng.uniform(0, 10, 2).tolist()),
        clamp=clamp or list(CLAMP_LOOKS)[int(rng.integers(len(CLAMP_LOOKS)))],
        clamp_split_mm=float(rng.uniform(0.3, 1.2)),
        strip=strip or list(STRIP_COLOURS)[int(rng.integers(len(STRIP_COLOURS)))],
        light_gradient=tuple(rng.uniform(-0.15, 0.15, 2).tolist()),
        vignetting=float(rng.uniform(0.0, 0.25)), psf_px=float(rng.uniform(0.45, 0.9)),
        read_noise=float(rng.uniform(0.8, 3.0)), shot_gain=float(rng.uniform(0.01, 0.06)),
        codec=codec, jpeg_quality=int(rng.integers(85, 97)),
        shutter_s=float(rng.choice([1 / 250, 1 / 120])) if video else 1 / 120)


def _ink(rng, strip):
    inks = [k for k in GRID_INKS if k not in SAME_HUE.get(strip, ())]
    return inks[int(rng.integers(len(inks)))]


# ---------------------------------------------------------------- paper
def _line_cover(d, width, sigma):
    """Coverage of a line of ``width`` at signed distance ``d`` (Gaussian PSF sigma), 0-1."""
    return ndtr((d + width / 2) / sigma) - ndtr((d - width / 2) / sigma)


def _nearest(u, pitch):
    return u - pitch * np.round(u / pitch)


def paper_image(look: Look, uv: np.ndarray, pitch_mm: float, rng) -> np.ndarray:
    """Linear-light BGR float image (h, w, 3) of the graph paper.

    ``uv`` (h, w, 2): paper mm of every observed pixel (ray cast). Lines are
    analytic functions of the paper coordinates: the coverage of a line of
    the ink width blurred by the lens PSF and the pixel footprint.
    """
    h, w = uv.shape[:2]
    sig = look.mm_per_px * np.sqrt(look.psf_px ** 2 + 1.0 / 12.0)
    u = (uv[..., 0] - look.grid_offset_mm[0]).astype(np.float32)
    v = (uv[..., 1] - look.grid_offset_mm[1]).astype(np.float32)
    minor_t, major_t = (np.array(t, np.float32) for t in GRID_INKS[look.grid_ink])
    trans = np.ones((h, w, 3), np.float32)
    for pitch, width, ink in ((pitch_mm, look.minor_mm, minor_t),
                              (10 * pitch_mm, look.major_mm, major_t)):
        # the coverage depends on the distance to the nearest line only: tabulate it
        dd = np.linspace(-pitch / 2, pitch / 2, 4001)
        tab = (look.ink_strength * _line_cover(dd, width, sig)).astype(np.float32)
        for coord in (u, v):
            c = np.interp(_nearest(coord, pitch), dd, tab).astype(np.float32)
            trans *= 1 - c[..., None] * (1 - ink)
    tex = rng.normal(0, 1, (h // 8 + 2, w // 8 + 2)).astype(np.float32)
    tex = cv2.GaussianBlur(cv2.resize(tex, (w, h), interpolation=cv2.INTER_CUBIC), (0, 0), 3)
    tex *= look.paper_texture / max(float(tex.std()), 1e-9)
    paper = np.array(look.paper_bgr, np.float32) * (1 + tex[..., None])
    return (paper * trans * illumination(look)[..., None]).astype(np.float32)


def illumination(look: Look) -> np.ndarray:
    """Relative light (h, w): linear gradient times a radial vignette."""
    w, h = look.size
    x = ((np.arange(w) - (w - 1) / 2) / (w / 2)).astype(np.float32)
    y = ((np.arange(h) - (h - 1) / 2) / (h / 2)).astype(np.float32)
    X, Y = np.meshgrid(x, y)
    r2 = (X ** 2 * w ** 2 + Y ** 2 * h ** 2) / (w ** 2 + h ** 2)
    return (1 + look.light_gradient[0] * X / 2 + look.light_gradient[1] * Y / 2) \
        * (1 - look.vignetting * r2)


# ---------------------------------------------------------------- clamp
def clamp_layer(look: Look, xy_lab: np.ndarray, block, sigma_mm: float, rng):
    """(coverage (n,), colour (n, 3)) of the clamp block at lab points ``xy_lab`` (n, 2).

    ``block`` = (x0, x1, y0, y1) lab mm; the split line runs along y = 0
    (the plane the strip is held in), screws sit in both jaws.
    """
    spec = CLAMP_LOOKS[look.clamp]
    x, y = xy_lab[:, 0], xy_lab[:, 1]
    x0, x1, y0, y1 = block
    cov = (ndtr((x - x0) / sigma_mm) - ndtr((x - x1) / sigma_mm)) \
        * (ndtr((y - y0) / sigma_mm) - ndtr((y - y1) / sigma_mm))
    body = np.array(spec["body"], float)
    col = np.tile(body, (len(x), 1))
    if spec["texture"] == "brushed":       # streaks along the block's long axis
        ph = np.sin(2 * np.pi * y / 0.37) * 0.5 + np.sin(2 * np.pi * y / 1.13 + 1.0) * 0.5
        col *= (1 + 0.04 * ph)[:, None]
        col *= (1 + 0.12 * ndtr((x - x1 + 0.8) / 0.3))[:, None]      # chamfer highlight
    elif spec["texture"] == "layers":      # printing layers
        col *= (1 - 0.03 * (0.5 + 0.5 * np.cos(2 * np.pi * y / 0.2)))[:, None]
    else:
        col *= (1 + 0.05 * (x - x0) / max(x1 - x0, 1e-9))[:, None]
    split = _line_cover(y, look.clamp_split_mm, sigma_mm)
    col = col * (1 - split[:, None]) + np.array(spec["split"], float) * split[:, None]
    if spec["screws"]:
        r = 0.22 * min(y1, -y0, x1 - x0)
        for cy in (y1 / 2, y0 / 2):
            for cx in (x0 + 0.3 * (x1 - x0), x0 + 0.7 * (x1 - x0)):
                d = np.hypot(x - cx, y - cy)
                head = ndtr((r - d) / sigma_mm)
                hexs = ndtr((0.45 * r - d) / sigma_mm)
                col = col * (1 - 0.35 * head[:, None]) * (1 - 0.6 * hexs[:, None]) \
                    + 60 * head[:, None] * (spec["texture"] != "matte")
    return cov, col
