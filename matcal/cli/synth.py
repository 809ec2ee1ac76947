"""``matcal synth sag|decay``: render a synthetic experiment with its ground truth.

Shapes come from matcal.solid (``solve_static`` for a sag; ``modal_analysis`` +
:mod:`matcal.synth.motion` for a decay); the picture from :mod:`matcal.synth`.
Writes FILE and ``FILE.truth.json``; never overwrites without ``--force``.
"""
from __future__ import annotations

import argparse
import logging

import numpy as np

from ..errors import InputError

__all__ = ["register"]

log = logging.getLogger(__name__)


def _injectable():
    from ..synth.effects import EFFECTS
    return tuple(EFFECTS)


def register(sub) -> None:
    p = sub.add_parser("synth", help="render a synthetic sag photo/video or decay video",
                       description=__doc__.splitlines()[0])
    p.add_argument("test", choices=("sag", "decay"), help="which experiment")
    p.add_argument("specimen", help="specimen TOML (its setup.test must match)")
    p.add_argument("--E", type=float, required=True, metavar="PA", help="Young's modulus, Pa")
    p.add_argument("--effect", action="append", default=[], metavar="NAME=VALUE",
                   help="inject an effect (repeatable): " + ", ".join(_injectable()))
    p.add_argument("--seed", type=int, default=0, help="noise/texture seed")
    p.add_argument("--noise", type=float, default=None, metavar="SIGMA",
                   help="read-noise sigma, DN (0: no sensor noise at all)")
    p.add_argument("--tilt-deg", type=float, nargs="+", default=[0.0], metavar="DEG",
                   help="camera tilt about the image x (and y) axis, deg")
    p.add_argument("--roll-deg", type=float, default=0.0, help="camera roll, deg")
    p.add_argument("--k1", type=float, default=0.0, help="radial distortion k1")
    p.add_argument("--k2", type=float, default=0.0, help="radial distortion k2")
    p.add_argument("--mm-per-px", type=float, default=None,
                   help="scale at the paper (default: frame the specimen)")
    p.add_argument("--size", default="1280x720", metavar="WxH", help="image size, px")
    p.add_argument("--distance-mm", type=float, default=400.0, help="camera to paper, mm")
    p.add_argument("--strip-depth-mm", type=float, default=None,
                   help="strip/clamp plane this far in front of the paper, mm "
                        "(the physical form of --effect parallax=FACTOR)")
    p.add_argument("--look", choices=("opaque", "translucent"), default=None,
                   help="strip look (default from the material name)")
    p.add_argument("--shutter-s", type=float, default=None, help="exposure time, s")
    p.add_argument("--rolling-shutter-s", type=float, default=None, metavar="S",
                   help="rolling-shutter read-out time, top to bottom row, s (decay)")
    p.add_argument("--flicker", type=float, default=None, metavar="A",
                   help="relative light flicker amplitude (0-1)")
    p.add_argument("--flicker-hz", type=float, default=None, help="flicker frequency, Hz (100)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="video length, s (sag video default 1, decay default 3)")
    p.add_argument("--fps", type=float, default=None, help="frames/s (sag 30, decay 60)")
    p.add_argument("--release-mm", type=float, default=11.5,
                   help="decay: mode-1 tip swing at release, mm")
    p.add_argument("--zeta", type=float, default=None,
                   help="decay: modal damping ratio (default 0.0138)")
    p.add_argument("--rayleigh", type=float, nargs=2, default=None, metavar=("ALPHA", "BETA"),
                   help="decay: Rayleigh alpha (1/s), beta (s) instead of --zeta")
    p.add_argument("--modes", type=int, default=2, help="decay: modes superposed")
    p.add_argument("--out", required=True, metavar="FILE",
                   help=".png/.jpg (sag), .mp4/.mkv/.avi, or a directory name (PNG frames)")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.set_defaults(func=run, out_kind="media")


def _camera(args, spec, scene):
    from ..synth import SynthCamera
    from ..synth.render import default_camera

    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        raise InputError(f"--size must be WxH, got {args.size!r}") from None
    if len(args.tilt_deg) > 2:
        raise InputError("--tilt-deg takes one or two angles")
    tx, ty = (list(args.tilt_deg) + [0.0])[:2]
    kw = dict(tilt_x_deg=tx, tilt_y_deg=ty, roll_deg=args.roll_deg, k1=args.k1, k2=args.k2)
    cam = default_camera(spec, scene, width_px=w, height_px=h, distance_mm=args.distance_mm, **kw)
    if args.mm_per_px is not None:
        cam = SynthCamera.from_scale(args.mm_per_px, distance_mm=args.distance_mm, width_px=w,
                                     height_px=h, look_at_mm=cam.look_at_mm, **kw)
    return cam


def _options(args):
    from ..synth import RenderOptions

    kw = {"strip": args.look}
    if args.noise is not None:
        if args.noise < 0:
            raise InputError(f"--noise must be >= 0, got {args.noise}")
        kw["read_noise"] = args.noise
        if args.noise == 0:
            kw["shot_noise"] = 0.0
    for name in ("shutter_s", "rolling_shutter_s", "flicker", "flicker_hz"):
        if getattr(args, name) is not None:
            kw[name] = getattr(args, name)
    return RenderOptions(**kw)


def _creep_shapes(spec, args, eff):
    """Per-frame sag shapes of a creeping strip (compliance 1 + creep*t), from the solid."""
    from ..synth.effects import creep_centerlines

    fps, duration = args.fps or 30.0, args.duration or 1.0
    if not (fps > 0 and duration > 0):
        raise InputError("--fps and --duration must be > 0")
    if str(args.out).lower().endswith((".png", ".jpg", ".jpeg")):
        raise InputError("effect creep needs a video output (.mp4/.mkv/.avi or a directory)")
    t = np.arange(max(1, int(round(duration * fps)))) / fps
    return creep_centerlines(spec, args.E, eff["creep"], t, effects=eff)


def run(args) -> int:
    from ..atomic import check_writable
    from ..specimen import load_specimen
    from ..synth import parse_effects, render_decay, render_sag, truth_path
    from ..synth.effects import sag_centerline
    from ..synth.motion import decay_from_solid
    from ..synth.render import prepare_scene

    spec = load_specimen(args.specimen)
    if spec.setup.test != args.test:
        raise InputError(f"{args.specimen}: setup.test is {spec.setup.test!r}, not {args.test!r}")
    if not (np.isfinite(args.E) and args.E > 0):
        raise InputError(f"--E must be > 0 Pa, got {args.E}")
    check_writable(args.out, args.force)
    check_writable(truth_path(args.out), args.force)
    eff = parse_effects(args.effect)
    _, scene, _ = prepare_scene(spec, None, eff, None)
    if args.strip_depth_mm is not None:
        if "parallax" in eff:
            raise InputError("give --strip-depth-mm or --effect parallax=..., not both")
        scene = scene.replace(strip_depth_mm=args.strip_depth_mm)
    cam = _camera(args, spec, scene)
    opts = _options(args)
    if args.test == "sag":
        if "creep" in eff:
            centerline = _creep_shapes(spec, args, eff)
        else:
            centerline, _ = sag_centerline(spec, args.E, eff)
        tr = render_sag(spec, centerline, args.out, camera=cam, effects=eff, seed=args.seed,
                        options=opts, scene=scene, fps=args.fps or 30.0, duration_s=args.duration or 1.0,
                        force=args.force)
    else:
        tr = _decay(args, spec, eff, cam, opts, scene, decay_from_solid, render_decay)
    n = tr.data["frames"]["count"]
    print(f"wrote {args.out} ({n} frame{'s' if n != 1 else ''}) and {tr.truth_path}")
    return 0


def _decay(args, spec, eff, cam, opts, scene, decay_from_solid, render_decay):
    if "creep" in eff:
        raise InputError("effect creep lives in a sag video, not in a decay")
    if args.zeta is not None and args.rayleigh is not None:
        raise InputError("give --zeta or --rayleigh, not both")
    if args.modes < 1 or (args.modes < 2 and "second_mode" in eff):
        raise InputError("--modes must be >= 1 (>= 2 with second_mode)")
    if "clamp_rotation" in eff:
        raise InputError("effect clamp_rotation is only synthesised for a sag test")
    kappa0 = eff.get("initial_curvature", 0.0) * 1e3          # 1/mm -> 1/m
    fps = args.fps or 60.0
    if not fps > 0:
        raise InputError(f"--fps must be > 0, got {fps}")
    n_frames = max(1, int(round((args.duration or 3.0) * fps)))
    dt = 1.0 / 2000.0
    motion_s = (n_frames - 1) / fps + 0.5 * opts.shutter_s + 2 * dt
    zeta = None if args.rayleigh else (0.0138 if args.zeta is None else args.zeta)
    mot = decay_from_solid(spec, args.E, args.release_mm, motion_s, zeta=zeta, dt_s=dt,
                           rayleigh=tuple(args.rayleigh) if args.rayleigh else None,
                           n_modes=args.modes, effects=eff, kappa0_per_m=kappa0)
    return render_decay(spec, mot.t_s, mot.centerlines_mm, args.out, fps=fps,
                        camera=cam, effects=eff, seed=args.seed, options=opts, scene=scene,
                        force=args.force,
                        extra_truth={"motion": mot.info})
