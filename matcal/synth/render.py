"""Render synthetic sag photos/videos and decay videos with a ground-truth sidecar.

The drawing primitives (paper by inverse mapping, strip/clamp polygon
coverage, light, lens PSF) live in :mod:`matcal.synth.scene`; this module
composes them into frames: the static paper once, then per frame the strip
coverage averaged over the exposure sub-frames (motion blur), the clamp,
light, shot + read noise, 8-bit rounding and the container's encoding.

Frames are generated and written one at a time. Each call writes the media
and ``<media>.truth.json`` (see docs/synth.md for the keys).
"""
from __future__ import annotations

import json
import logging
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..atomic import atomic_write_text, check_writable
from ..errors import InputError
from .camera import SynthCamera
from .effects import apply_creep, effects_of_kind, effects_to_truth, parse_effects
from .scene import (RenderOptions, Scene, _box, _cover, _dense, _polygon_px, apply_optics,
                    clamp_polygon_lab, default_scene, light_field, render_paper, strip_look,
                    strip_outline_lab)

__all__ = ["Truth", "render_sag", "render_decay", "truth_path", "load_truth",
           "default_camera", "prepare_scene", "render_paper", "apply_optics"]

log = logging.getLogger(__name__)

TRUTH_SCHEMA = "matcal.synth.truth/1"
_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
_VIDEO_CODECS = {".mp4": "mp4v", ".mkv": "FFV1", ".avi": "FFV1", ".mov": "mp4v"}


def truth_path(media_path) -> Path:
    """Sidecar path of a rendered media file: ``<media>.truth.json``."""
    p = Path(media_path)
    return p.with_name(p.name + ".truth.json")


@dataclass(frozen=True)
class Truth:
    """What was rendered (also written as JSON next to the media).

    Attributes
    ----------
    media_path, truth_path : Path
    kind : str ("sag" | "decay")
    t_s : (nf,) ndarray, s -- frame timestamps (exposure centres), 0 for the first
    centerlines_mm : (nf, n, 2) ndarray, lab frame mm
    centerlines_px : (nf, n, 2) ndarray, px (image, distorted)
    tip_mm, tip_px : (nf, 2) ndarray
    data : dict -- the full JSON content
    """

    media_path: Path
    truth_path: Path
    kind: str
    t_s: np.ndarray
    centerlines_mm: np.ndarray
    centerlines_px: np.ndarray
    tip_mm: np.ndarray
    tip_px: np.ndarray
    data: dict = field(repr=False)

    @property
    def camera(self) -> SynthCamera:
        return SynthCamera.from_dict(self.data["camera"])

    @property
    def scene(self) -> Scene:
        d = dict(self.data["scene"])
        d.pop("lab_to_paper")
        return Scene(**d)


def load_truth(path) -> Truth:
    """Read a truth sidecar (the ``.truth.json`` itself or the media path)."""
    p = Path(path)
    if not p.name.endswith(".truth.json"):
        p = truth_path(p)
    if not p.is_file():
        raise InputError(f"truth file not found: {p}")
    d = json.loads(p.read_text())
    return Truth(media_path=p.with_name(d["media"]), truth_path=p, kind=d["kind"],
                 t_s=np.asarray(d["frames"]["t_s"]),
                 centerlines_mm=np.asarray(d["centerlines_mm"]),
                 centerlines_px=np.asarray(d["centerlines_px"]),
                 tip_mm=np.asarray(d["tip_mm"]), tip_px=np.asarray(d["tip_px"]), data=d)


# ---------------------------------------------------------------- framing
def _extent_lab(spec, orientation: str) -> np.ndarray:
    """Lab-frame box [xmin, xmax, ymin, ymax] mm the picture must show."""
    g = spec.geometry
    L, c, m = g.free_length_mm, g.clamp_mm, 8.0
    if orientation == "decay-top":
        return np.array([-0.45 * L - m, 0.45 * L + m, -L - m, c + m])
    return np.array([-c - m, L + m, -L - m, 0.25 * L + m])


def default_camera(spec, scene: Scene | None = None, width_px: int = 1280,
                   height_px: int = 720, distance_mm: float = 400.0, **kw) -> SynthCamera:
    """A camera framing the specimen (clamp to tip with margins), untilted by default.

    The scale is chosen so the lab box of the test fits, rounded up to
    0.005 mm/px; extra keywords (tilts, k1, k2, ...) go to :class:`SynthCamera`.
    """
    scene = scene or default_scene(spec)
    box = _extent_lab(spec, scene.orientation)
    corners = np.array([[box[0], box[2]], [box[1], box[2]], [box[1], box[3]], [box[0], box[3]]])
    uv = scene.to_paper(corners)
    span = uv.max(axis=0) - uv.min(axis=0)
    mmpp = np.ceil(max(span[0] / width_px, span[1] / height_px) / 0.005) * 0.005
    look = tuple(0.5 * (uv.max(axis=0) + uv.min(axis=0)))
    return SynthCamera.from_scale(mmpp, distance_mm=distance_mm, width_px=width_px,
                                  height_px=height_px, look_at_mm=look, **kw)


def prepare_scene(spec, camera: SynthCamera | None, effects, scene: Scene | None):
    """Parse effects and apply the image ones to the scene -> (camera, scene, effects)."""
    eff = parse_effects(effects)
    scene = scene or default_scene(spec)
    img = effects_of_kind(eff, "image")
    if "gravity_tilt" in img:
        scene = scene.replace(gravity_tilt_deg=img["gravity_tilt"])
    camera = camera or default_camera(spec, scene)
    if "parallax" in img:
        scene = scene.replace(strip_depth_mm=camera.depth_for_parallax(img["parallax"]))
    return camera, scene, eff


class _Composer:
    """Static background + per-frame strip compositing + noise + light."""

    def __init__(self, spec, camera, scene, opts, seed):
        self.spec, self.camera, self.scene, self.opts = spec, camera, scene, opts
        self.kind, self.bgr, self.alpha = strip_look(opts, spec.material.name)
        rng = np.random.default_rng([seed, 0])
        self.paper = render_paper(camera, spec.setup.grid_pitch_mm, opts)
        self.gain = light_field(camera, opts, rng)
        clamp = _polygon_px(camera, scene, clamp_polygon_lab(spec, scene))
        self.clamp_box = _box([clamp], camera)
        self.clamp_cov = apply_optics(_cover([clamp], self.clamp_box, opts.strip_supersample), opts)
        self.seed = seed

    def strip_polys(self, centerline):
        g = self.spec.geometry
        c = _dense(centerline)
        outer = strip_outline_lab(c, g.thickness_mm, g.clamp_mm, self.scene.orientation)
        polys = [_polygon_px(self.camera, self.scene, outer)]
        if self.kind == "translucent" and self.opts.rim_mm > 0:
            inner = strip_outline_lab(c, g.thickness_mm, g.clamp_mm, self.scene.orientation,
                                      inset_mm=self.opts.rim_mm)
            polys.append(_polygon_px(self.camera, self.scene, inner))
        return polys

    def frame(self, sub_centerlines: list, index: int, t_s: float = 0.0,
              row_weights: np.ndarray | None = None) -> np.ndarray:
        """Render one frame -> uint8 BGR.

        ``sub_centerlines`` are the shapes at the exposure's sub-frame times
        (averaged: motion blur), or, with ``row_weights`` (H, K), the K
        rolling-shutter time slices each image row mixes with those weights.
        """
        polys = [self.strip_polys(c) for c in sub_centerlines]
        box = _box([p for ps in polys for p in ps], self.camera)
        x0, y0, w, h = box
        img = self.paper.copy()
        if w > 0 and h > 0:
            cov = apply_optics(self._coverage(polys, 0, box, row_weights), self.opts)
            rim = 0.0
            if len(polys[0]) > 1:
                inner = self._coverage(polys, 1, box, row_weights)
                rim = cov - apply_optics(inner, self.opts)
            self._composite(img[y0:y0 + h, x0:x0 + w], cov, rim, box)
        cx0, cy0, cw, ch = self.clamp_box
        if cw > 0 and ch > 0:
            sub = img[cy0:cy0 + ch, cx0:cx0 + cw]
            a = self.clamp_cov[..., None]
            shade = np.linspace(1.0, 1.0 - self.opts.clamp_shading, ch, dtype=np.float32)[:, None, None]
            sub[:] = sub * (1 - a) + a * np.asarray(self.opts.clamp_bgr, np.float32) * shade
        img *= self.gain[..., None]
        if self.opts.flicker > 0:
            img *= self._flicker(t_s)[:, None, None]
        return self._sensor(img, index)

    def _coverage(self, polys, which, box, row_weights):
        ss = self.opts.strip_supersample
        if row_weights is None:
            return _cover(None, box, ss, [ps[which:which + 1] for ps in polys])
        x0, y0, w, h = box
        W = row_weights[y0:y0 + h]
        cov = np.zeros((h, w), np.float32)
        for k, ps in enumerate(polys):
            if np.any(W[:, k] > 0):
                cov += W[:, k:k + 1].astype(np.float32) * _cover(ps[which:which + 1], box, ss,
                                                                   phase=k)
        return cov

    def _flicker(self, t_s: float) -> np.ndarray:
        """Light level of each row, averaged over its exposure, (H,)."""
        o, H = self.opts, self.camera.height_px
        rows = t_s + (np.arange(H) / (H - 1) - 0.5) * o.rolling_shutter_s
        om = 2 * np.pi * o.flicker_hz
        avg = np.sinc(o.flicker_hz * o.shutter_s)          # np.sinc(x) = sin(pi x)/(pi x)
        return (1.0 + o.flicker * avg * np.sin(om * rows)).astype(np.float32)

    def _composite(self, sub, cov, rim, box):
        x0, y0, w, h = box
        col = np.broadcast_to(np.asarray(self.bgr, np.float32), sub.shape).copy()
        if self.kind == "opaque" and self.opts.shading > 0:
            yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
            col *= (1.0 - self.opts.shading * np.sin(0.011 * (xx + x0) + 0.007 * (yy + y0)))[..., None]
        a = (self.alpha * cov)[..., None]
        sub[:] = sub * (1 - a) + col * a
        if not np.isscalar(rim):
            sub *= (1.0 - self.opts.rim_darkening * np.clip(rim, 0, 1))[..., None]

    def _sensor(self, img, index):
        """Shot + read noise (in place, float32), 8-bit rounding."""
        o = self.opts
        if o.read_noise > 0 or o.shot_noise > 0:
            rng = np.random.default_rng([self.seed, 1, index])
            sigma = np.maximum(img, 0.0)
            sigma *= o.shot_noise
            sigma += o.read_noise ** 2
            np.sqrt(sigma, out=sigma)
            sigma *= rng.standard_normal(img.shape, dtype=np.float32)
            img += sigma
        np.rint(img, out=img)
        np.clip(img, 0, 255, out=img)
        return img.astype(np.uint8)


# ---------------------------------------------------------------- media
class _Writer:
    """Writes frames one at a time to an image, a video or a PNG directory; atomic."""

    def __init__(self, out_path: Path, fps: float, opts: RenderOptions, size, n_expected: int):
        self.out, self.fps, self.opts, self.size = out_path, fps, opts, size
        suf = out_path.suffix.lower()
        if suf in _IMAGE_SUFFIXES:
            if n_expected != 1:
                raise InputError(f"{out_path}: an image holds one frame; use .mp4/.mkv/.avi "
                                 "or a directory for a video")
            self.kind = "image"
        elif suf in _VIDEO_CODECS:
            self.kind = "video"
        elif suf == "":
            self.kind = "frames"
        else:
            raise InputError(f"{out_path}: unknown media type {suf!r} (use .png/.jpg, "
                             ".mp4/.mkv/.avi, or a directory name for PNG frames)")
        out_path.parent.mkdir(parents=True, exist_ok=True)
        self.n = 0
        self._vw = None
        if self.kind == "frames":
            self.tmp = Path(tempfile.mkdtemp(prefix=f".{out_path.name}.", dir=out_path.parent))
        else:
            fd, tmp = tempfile.mkstemp(prefix=f".{out_path.stem}.", suffix=suf, dir=out_path.parent)
            os.close(fd)
            self.tmp = Path(tmp)

    def write(self, frame: np.ndarray) -> None:
        import cv2

        if self.kind == "image":
            params = ([cv2.IMWRITE_JPEG_QUALITY, int(self.opts.jpeg_quality)]
                      if self.out.suffix.lower() in (".jpg", ".jpeg") else [])
            if not cv2.imwrite(str(self.tmp), frame, params):
                raise InputError(f"{self.out}: could not write the image")
        elif self.kind == "frames":
            cv2.imwrite(str(self.tmp / f"frame_{self.n:05d}.png"), frame)
        else:
            if self._vw is None:
                code = self.opts.codec or _VIDEO_CODECS[self.out.suffix.lower()]
                self._vw = cv2.VideoWriter(str(self.tmp), cv2.VideoWriter_fourcc(*code),
                                           float(self.fps), self.size)
                if not self._vw.isOpened():
                    raise InputError(f"{self.out}: OpenCV cannot encode {code!r} video here")
            self._vw.write(frame)
        self.n += 1

    def commit(self, force: bool) -> None:
        import shutil

        if self._vw is not None:
            self._vw.release()
        check_writable(self.out, force)
        if self.out.exists() and (self.out.is_dir() != (self.kind == "frames")):
            raise InputError(f"refusing to replace {self.out}: it is a "
                             f"{'directory' if self.out.is_dir() else 'file'}")
        if self.kind == "frames" and self.out.exists():
            _check_frame_dir(self.out)
            shutil.rmtree(self.out)
        os.replace(self.tmp, self.out)

    def abort(self) -> None:
        import shutil

        if self._vw is not None:
            self._vw.release()
        if self.tmp.is_dir():
            shutil.rmtree(self.tmp, ignore_errors=True)
        elif self.tmp.exists():
            self.tmp.unlink()


def _check_frame_dir(path: Path) -> None:
    """Only a directory of matcal frames (``frame_NNNNN.png``) may be replaced."""
    import re

    other = [p.name for p in path.iterdir() if not re.fullmatch(r"frame_\d{5}\.png", p.name)]
    if other:
        raise InputError(f"refusing to replace {path}: it holds other files ({other[0]}, ...)")


def _check_outputs(out: Path, force: bool) -> None:
    """Before any work: media and truth are new, or ``force`` and replaceable."""
    check_writable(out, force)
    check_writable(truth_path(out), force)
    if out.is_dir():
        _check_frame_dir(out)


def _run_frames(composer, writer, frame_subs, force, fps=1.0, row_weights=None):
    """Render and write each frame from an iterator of sub-frame centerline lists."""
    try:
        for i, subs in enumerate(frame_subs):
            writer.write(composer.frame(subs, i, t_s=i / fps, row_weights=row_weights))
        writer.commit(force)
    except BaseException:
        writer.abort()
        raise


# ---------------------------------------------------------------- truth
def _r(a, nd=5):
    return np.round(np.asarray(a, float), nd).tolist()


def _build_truth(kind, spec, camera, scene, opts, eff, seed, out, writer_kind, fps, t_s,
                 centerlines, extra) -> Truth:
    depth = scene.strip_depth_mm
    c_paper = scene.to_paper(centerlines)
    c_px = camera.project(c_paper, h_mm=depth)
    tip = centerlines[:, -1]
    tip_px = c_px[:, -1]
    origin_uv = np.asarray(scene.origin_paper_mm)
    data = {
        "schema": TRUTH_SCHEMA, "kind": kind, "media": out.name, "media_kind": writer_kind,
        "seed": int(seed), "specimen": spec.to_dict(),
        "camera": camera.to_dict(),
        "scale": {
            "mm_per_px_paper": camera.mm_per_px(),
            "mm_per_px_strip": camera.mm_per_px(camera.unproject(camera.principal, depth), depth),
            "mm_per_px_paper_at_clamp": camera.mm_per_px(origin_uv),
            "mm_per_px_strip_at_clamp": camera.mm_per_px(origin_uv, h_mm=depth),
            "strip_depth_mm": depth, "parallax_factor": camera.parallax_factor(depth),
            "homography_strip_mm_to_px": camera.homography(depth).tolist(),
        },
        "scene": scene.to_dict(),
        "clamp": {"edge_lab_mm": [0.0, 0.0], "edge_paper_mm": list(scene.origin_paper_mm),
                  "edge_apparent_paper_mm": _r(camera.apparent_on_paper(origin_uv, depth)),
                  "edge_px": _r(camera.project(origin_uv, h_mm=depth)),
                  "block_lab_mm": _r(clamp_polygon_lab(spec, scene))},
        "grid": {"pitch_mm": spec.setup.grid_pitch_mm, "major_every": opts.major_every,
                 "minor_width_mm": opts.minor_width_mm, "major_width_mm": opts.major_width_mm,
                 "lines_at": "u, v = integer multiples of pitch_mm in the paper frame"},
        "strip": dict(zip(("look", "bgr", "alpha"), strip_look(opts, spec.material.name))),
        "frames": {"count": int(len(t_s)), "fps": float(fps), "t_s": _r(t_s, 7),
                   "shutter_s": opts.shutter_s},
        "effects": effects_to_truth(eff),
        "render": opts.to_dict(),
        "centerlines_mm": _r(centerlines), "centerlines_px": _r(c_px),
        "tip_mm": _r(tip), "tip_px": _r(tip_px),
        "tip_apparent_paper_mm": _r(camera.apparent_on_paper(scene.to_paper(tip), depth)),
        "centerline_apparent_paper_mm": _r(camera.apparent_on_paper(c_paper[0], depth)),
    }
    data.update(extra)
    tp = truth_path(out)
    return Truth(media_path=out, truth_path=tp, kind=kind, t_s=np.asarray(t_s, float),
                 centerlines_mm=centerlines, centerlines_px=c_px, tip_mm=tip, tip_px=tip_px,
                 data=data)


def _write_truth(truth: Truth, force: bool) -> None:
    atomic_write_text(truth.truth_path, json.dumps(truth.data, indent=1), force=force)


def _check_centerlines(c, what="centerline_mm"):
    c = np.asarray(c, float)
    if c.ndim != 3 or c.shape[2] != 2 or c.shape[1] < 2:
        raise InputError(f"{what} must be (n, 2) or (nt, n, 2) with n >= 2, got shape {c.shape}")
    if not np.all(np.isfinite(c)):
        raise InputError(f"{what} contains NaN or inf")
    if np.max(np.abs(c[:, 0])) > 1e-3:
        raise InputError(f"{what} must start at the clamp edge (0, 0) in the lab frame")
    return c


def _subframes(opts: RenderOptions, speed_px_s: float, fps: float) -> int:
    if opts.shutter_s <= 0:
        return 1
    n = opts.blur_subframes or int(np.clip(np.ceil(speed_px_s * opts.shutter_s / 0.5), 1, 32))
    return int(-(-n // 4) * 4)          # a multiple of 4: one sample stagger per sub-frame


def render_sag(spec, centerline_mm, out_path, camera: SynthCamera | None = None,
               effects=None, seed: int = 0, *, options: RenderOptions | None = None,
               scene: Scene | None = None, fps: float = 30.0, duration_s: float = 1.0,
               force: bool = False) -> Truth:
    """Render a sag photo (``.png``/``.jpg``) or a short sag video of a given shape.

    Parameters
    ----------
    spec : Specimen
        Geometry (thickness, clamp length), material (look) and setup.
    centerline_mm : (n, 2) or (nt, n, 2) ndarray, mm
        Mid-line in the lab frame starting at the clamp edge (0, 0). A stack
        (nt equal to the number of video frames) gives a changing shape.
    out_path : path
        ``.png``/``.jpg`` -> one image; ``.mp4``/``.mkv``/``.avi`` or a directory
        name (no suffix; PNG frames) -> a still video of ``duration_s`` at ``fps``.
    camera : SynthCamera, optional
        Default: :func:`default_camera` framing the specimen.
    effects : list of "NAME=VALUE" or dict, optional
        Image effects (``parallax``, ``gravity_tilt``), ``creep`` and
        recorded-only shape effects. Motion-only effects are an error here.
        ``creep`` means the compliance grows as ``1 + creep*t``; with one
        centerline it is approximated by scaling the tangent angles by
        ``1 + creep*t`` (exact for small deflections, arc length kept); with
        a stack of centerlines (e.g. from the solid at E/(1 + creep*t), as
        ``matcal synth`` does) it is only recorded.
    seed : int
        Seeds paper texture and sensor noise (same seed -> same pixels).
    options : RenderOptions, optional
    scene : Scene, optional
        Placement on the paper; default from ``spec.setup``.
    force : bool
        Overwrite existing outputs.

    Returns
    -------
    Truth (also written to ``<out_path>.truth.json``)
    """
    out = Path(out_path)
    _check_outputs(out, force)
    if spec.setup.test != "sag":
        raise InputError(f"render_sag needs a sag specimen, got setup.test = {spec.setup.test!r}")
    opts = options or RenderOptions()
    camera, scene, eff = prepare_scene(spec, camera, effects, scene)
    bad = [k for k in effects_of_kind(eff, "motion") if k != "creep"]
    if bad:
        raise InputError(f"effect {bad[0]} lives in a decay motion, not in a sag test")
    c = np.asarray(centerline_mm, float)
    c = _check_centerlines(c[None] if c.ndim == 2 else c)
    is_image = out.suffix.lower() in _IMAGE_SUFFIXES
    nf = 1 if is_image else max(1, int(round(duration_s * fps)))
    t_s = np.arange(nf) / fps
    if len(c) == 1:
        c = np.repeat(c, nf, axis=0)
        if "creep" in eff:
            c = np.stack([apply_creep(c[0], 1.0 + eff["creep"] * t) for t in t_s])
    if len(c) != nf:
        raise InputError(f"centerline_mm has {len(c)} shapes for {nf} frames")
    composer = _Composer(spec, camera, scene, opts, seed)
    writer = _Writer(out, fps, opts, (camera.width_px, camera.height_px), nf)
    truth = _build_truth("sag", spec, camera, scene, opts, eff, seed, out, writer.kind, fps,
                         t_s, c, {})
    _run_frames(composer, writer, ([ci] for ci in c), force, fps=fps)
    _write_truth(truth, force)
    log.info("rendered sag %s (%d frames)", out, nf)
    return truth


def _interp_shapes(t_src, c_src, t):
    """Linear interpolation of shapes in time, held constant outside the range."""
    t = np.clip(t, t_src[0], t_src[-1])
    i = np.clip(np.searchsorted(t_src, t, side="right") - 1, 0, len(t_src) - 2)
    w = ((t - t_src[i]) / (t_src[i + 1] - t_src[i]))[:, None, None]
    return (1 - w) * c_src[i] + w * c_src[i + 1]


def _rolling_slices(H: int, R: float, S: float, speed_px_s: float, nsub: int):
    """Time slices (K,) s about the frame time and row weights (H, K) of a rolling shutter.

    Row ``y`` integrates ``[c_y - S/2, c_y + S/2]`` with
    ``c_y = (y/(H-1) - 1/2) R``: each slice gets the overlap of its cell with
    that window (a tent of one slice spacing when ``S = 0``); rows sum to 1.
    """
    span = R + S
    if S > 0:
        step = S / max(nsub, 1)
    else:
        step = 0.5 / speed_px_s if speed_px_s > 0 else span / 8
    K = int(np.clip(np.ceil(span / step) + 1, 2, 96))
    taus = np.linspace(-0.5 * span, 0.5 * span, K)
    d = taus[1] - taus[0]
    cy = (np.arange(H) / (H - 1) - 0.5) * R
    if S > 0:
        lo = np.maximum(taus[None, :] - d / 2, cy[:, None] - S / 2)
        hi = np.minimum(taus[None, :] + d / 2, cy[:, None] + S / 2)
        W = np.clip(hi - lo, 0.0, None)
    else:
        W = np.clip(1.0 - np.abs(taus[None, :] - cy[:, None]) / d, 0.0, None)
    return taus, W / W.sum(axis=1, keepdims=True)


def _exposure_truth(t, c, tv, taus, row_w, tip_px, opts, nsub, H) -> dict:
    """Per-frame tip averaged over its row's exposure, and that row's time."""
    tip = [np.interp(np.clip(t[0] + tv[:, None] + taus[None, :], t[0], t[-1]), t, c[:, -1, k])
           for k in range(2)]
    if row_w is None:
        w = np.full((len(tv), len(taus)), 1.0 / len(taus))
    else:
        rows = np.clip(np.rint(tip_px[:, 1]).astype(int), 0, H - 1)
        w = row_w[rows]
    mean = np.stack([np.sum(w * tk, axis=1) for tk in tip], axis=-1)
    row_t = tv + (tip_px[:, 1] / (H - 1) - 0.5) * opts.rolling_shutter_s
    return {"motion_t0_s": float(t[0]), "blur_subframes": int(len(taus)),
            "rolling_shutter_s": opts.rolling_shutter_s,
            "tip_exposure_mean_mm": _r(mean), "tip_row_time_s": _r(row_t, 7)}


def render_decay(spec, t_s, centerlines_mm, out_path, fps: float = 60.0,
                 camera: SynthCamera | None = None, effects=None, seed: int = 0, *,
                 options: RenderOptions | None = None, scene: Scene | None = None,
                 force: bool = False, extra_truth: dict | None = None) -> Truth:
    """Render a decay video from a centerline history.

    Frame ``i`` has the video timestamp ``i/fps`` and shows the motion at
    ``t_s[0] + i/fps`` (exposure centred there, ``options.shutter_s`` long,
    averaged over sub-frames: motion blur; before ``t_s[0]`` the first shape is
    held, as a strip is held before release). Frames stop where the exposure
    would pass ``t_s[-1]``. Shapes between samples are interpolated linearly,
    so sample ``t_s`` finer than the exposure. With
    ``options.rolling_shutter_s = R`` row ``y`` is exposed around
    ``t_s[0] + i/fps + (y/(H-1) - 1/2) R`` (the truth's shapes are at the
    middle row's time; ``tip_row_time_s`` gives the tip row's).

    Parameters
    ----------
    spec : Specimen (``setup.test = "decay"``)
    t_s : (nt,) ndarray, s, increasing
    centerlines_mm : (nt, n, 2) ndarray, lab frame mm, starting at (0, 0)
    out_path : ``.mp4`` / ``.mkv`` / ``.avi`` or a directory name (PNG frames)
    fps : float
    camera, effects, seed, options, scene, force : as :func:`render_sag`
        Motion effects are recorded in the truth (they are already in the
        motion: see :mod:`matcal.synth.motion`).
    extra_truth : dict, optional
        More keys for the truth file (e.g. the modal model used).

    Returns
    -------
    Truth (also written to ``<out_path>.truth.json``)
    """
    out = Path(out_path)
    _check_outputs(out, force)
    if spec.setup.test != "decay":
        raise InputError(f"render_decay needs a decay specimen, got setup.test = {spec.setup.test!r}")
    if out.suffix.lower() in _IMAGE_SUFFIXES:
        raise InputError(f"{out}: a decay needs a video (.mp4/.mkv/.avi) or a frame directory")
    if not fps > 0:
        raise InputError(f"fps must be > 0, got {fps}")
    opts = options or RenderOptions()
    camera, scene, eff = prepare_scene(spec, camera, effects, scene)
    t = np.asarray(t_s, float)
    c = _check_centerlines(centerlines_mm, "centerlines_mm")
    if t.ndim != 1 or len(t) != len(c) or len(t) < 2 or np.any(np.diff(t) <= 0):
        raise InputError("t_s must be increasing with one time per centerline (nt >= 2)")
    half = 0.5 * (opts.shutter_s + opts.rolling_shutter_s)
    nf = int(np.floor((t[-1] - t[0] - half) * fps + 1e-9)) + 1
    if nf < 1:
        raise InputError("the motion is shorter than one frame")
    tv = np.arange(nf) / fps
    frames_c = _interp_shapes(t, c, t[0] + tv)
    tip_px = camera.project(scene.to_paper(c[:, -1]), h_mm=scene.strip_depth_mm)
    speed = np.max(np.hypot(*np.diff(tip_px, axis=0).T) / np.diff(t)) if len(t) > 1 else 0.0
    nsub = _subframes(opts, speed, fps)
    H = camera.height_px
    if opts.rolling_shutter_s > 0:
        taus, row_w = _rolling_slices(H, opts.rolling_shutter_s, opts.shutter_s, speed, nsub)
    else:
        taus = ((np.arange(nsub) + 0.5) / nsub - 0.5) * opts.shutter_s if nsub > 1 else np.zeros(1)
        row_w = None

    def subs():
        for i in range(nf):
            yield list(_interp_shapes(t, c, t[0] + tv[i] + taus))

    composer = _Composer(spec, camera, scene, opts, seed)
    writer = _Writer(out, fps, opts, (camera.width_px, camera.height_px), nf)
    truth = _build_truth("decay", spec, camera, scene, opts, eff, seed, out, writer.kind, fps,
                         tv, frames_c, {})
    truth.data.update(_exposure_truth(t, c, tv, taus, row_w, truth.tip_px, opts, nsub, H))
    truth.data.update(extra_truth or {})
    _run_frames(composer, writer, subs(), force, fps=fps, row_weights=row_w)
    _write_truth(truth, force)
    log.info("rendered decay %s (%d frames, %d sub-frames each)", out, nf, nsub)
    return truth
