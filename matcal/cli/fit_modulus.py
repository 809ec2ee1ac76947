"""``matcal fit-modulus MEDIA --specimen S.toml [--out DIR]``: E from a sag photo or video.

Pipeline: frames -> graph-paper camera model (first frame) -> strip
centerline per frame -> joint normal-distance fit of E against the
finite-element strip -> diagnosis (unless ``--no-diagnose``) -> calibration
record + HTML report + PNGs, staged so that a failure leaves nothing behind.
"""
from __future__ import annotations

import logging
import sys
import time
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["register", "run", "fit_media"]

log = logging.getLogger(__name__)

#: the smallest noise floor the diagnosis believes: systematic sub-pixel edge error
#: of compressed video (0.1 px); residual structure below it is not reported.
RESOLUTION_PX = 0.1
#: accuracy of the strip's ends along the strip (tip face, clamp edge), px: an order worse
#: than its edges across the strip; weights the tangential end terms of the fit.
END_PX = 1.0


def register(sub) -> None:
    p = sub.add_parser("fit-modulus", help="Young's modulus from a sag photo or video",
                       description="Fit E to the sag of a horizontal cantilever filmed in front "
                                   "of graph paper (photo, or video: frames fitted jointly), "
                                   "diagnose missing effects, write calibration.json + report.")
    p.add_argument("media", metavar="MEDIA", help="sag photo, video, or image sequence")
    p.add_argument("--specimen", metavar="S.toml", required=True, help="specimen file (test = sag)")
    p.add_argument("--out", metavar="DIR", default=".", help="output directory (default .)")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.add_argument("--no-diagnose", action="store_true", help="skip the effect diagnosis")
    p.add_argument("--frames", type=int, default=8, metavar="N",
                   help="video: frames measured, evenly spread (default 8)")
    p.add_argument("--model", choices=("solid", "rod"), default="solid",
                   help="forward model: finite-element strip (default) or rod elastica")
    p.set_defaults(func=run)


def _progress(msg: str) -> None:
    sys.stderr.write(f"matcal fit-modulus: {msg}\n")
    sys.stderr.flush()


def _measure(media: str, spec, n_frames: int, times: dict):
    """Camera model from the first frame, centerlines of up to ``n_frames`` frames."""
    from ..video.grid import calibrate_grid
    from ..video.io import open_media
    from ..video.strip import measure_strip

    t0 = time.perf_counter()
    reader = open_media(media)
    total = max(int(reader.n_frames), 1)
    want = set(np.unique(np.linspace(0, total - 1, max(1, min(n_frames, total))).round().astype(int)))
    cam, meas, frame0, decode = None, [], None, 0.0
    for fr in reader:
        if fr.index not in want:
            continue
        decode += time.perf_counter() - t0
        if cam is None:
            _progress("calibrating the camera on the graph paper ...")
            t1 = time.perf_counter()
            cam = calibrate_grid(fr.image, pitch_mm=spec.setup.grid_pitch_mm)
            times["grid"] = time.perf_counter() - t1
            frame0 = fr.image
        t1 = time.perf_counter()
        m = measure_strip(fr.image, cam, spec)
        times["strip"] = times.get("strip", 0.0) + time.perf_counter() - t1
        meas.append((fr.t_s, m))
        if len(meas) > 1:
            _progress(f"measured frame {len(meas)}/{len(want)}")
        t0 = time.perf_counter()
        if len(meas) == len(want):
            break
    times["decode"] = decode
    if not meas:
        raise InputError(f"{media}: no frame could be read")
    return cam, meas, frame0, reader.kind


def fit_media(media, spec, *, n_frames=8, model="solid", diagnose=True, times=None):
    """Measure and fit; returns (camera, measurements, frame0, problem, plain SagFit, Diagnosis|None).

    ``times`` (dict) receives the seconds spent in decode / grid / strip / fit / diagnose.
    """
    from ..diagnose import diagnose_sag
    from ..fit.modulus import Centerline, SagProblem

    times = {} if times is None else times
    if spec.setup.test != "sag":
        raise InputError(f"fit-modulus needs a sag specimen (setup.test = \"sag\"), "
                         f"got {spec.setup.test!r}")
    cam, raw, frame0, kind = _measure(str(media), spec, n_frames, times)
    rel = cam.mm_per_px_std / cam.mm_per_px if cam.mm_per_px > 0 else 0.0
    ms = [Centerline(m.s_mm, m.centerline_mm, m.confidence,
                     t_s=float(t) if kind in ("video", "sequence") and len(raw) > 1 else None,
                     scale_rel_std=float(rel)) for t, m in raw]
    _progress(f"fitting E to {len(ms)} centerline(s) ...")
    t1 = time.perf_counter()
    prob = SagProblem(ms, spec, model=model, end_weight=RESOLUTION_PX / END_PX)
    plain = prob.fit()
    times["fit"] = time.perf_counter() - t1
    times["fit_solves"] = prob.nsolve
    diag = None
    if diagnose:
        _progress("diagnosing the residual ...")
        t1 = time.perf_counter()
        diag = diagnose_sag(ms, spec, problem=prob, min_floor=RESOLUTION_PX * cam.mm_per_px)
        times["diagnose"] = time.perf_counter() - t1
    return cam, raw, frame0, prob, plain, diag


def run(args) -> int:
    from ..atomic import OutputDir
    from ..record import build_record, camera_block, fit_lab_to_paper, sag_series, write_record
    from ..report import FIGURE_NAMES, REPORT_NAME, write_report
    from ..specimen import load_specimen

    spec = load_specimen(args.specimen)
    media = Path(args.media)
    if not media.exists() and not any(ch in str(media) for ch in "*?["):
        raise InputError(f"media not found: {media}")
    if args.frames < 1:
        raise InputError(f"--frames must be >= 1, got {args.frames}")
    out = Path(args.out)
    created = not out.exists()
    od = OutputDir(out, force=args.force)
    od.claim("calibration.json", REPORT_NAME, "frame.png", *FIGURE_NAMES)
    times = {}
    try:
        cam, raw, frame0, prob, plain, diag = fit_media(
            media, spec, n_frames=args.frames, model=args.model,
            diagnose=not args.no_diagnose, times=times)
        final = diag.after.state if diag is not None else plain
        res = final.result
        m0 = raw[0][1]
        lab_to_paper = fit_lab_to_paper(m0.centerline_mm, cam.px_to_mm(m0.centerline_px))
        floor = diag.structure_after.noise_floor if diag is not None else None
        effects = [e.name for e in diag.effects] if diag is not None else []
        fit_block = {"residual_rms_mm": res.rms, "n_points": final.n_points,
                     "n_frames": len(raw), "forward_model": prob.forward.name,
                     "warnings": [str(w) for w in res.warnings
                                  if not str(w).startswith("offset_")]}  # relative stderr of a
        #   nuisance whose value is ~0 says nothing; its absolute stderr is in parameters
        if floor is not None:
            fit_block["noise_mm"] = floor
        rec = build_record(
            spec, "sag",
            model={"kinematics": "large-deformation", "plane": spec.plane,
                   "material": "neo-hookean" if args.model == "solid" else "linear-rod",
                   "damping": None, "effects": effects},
            parameters=res, fit=fit_block,
            measurement={"scale_mm_per_px": cam.mm_per_px, "period_s": None,
                         "damping_ratio": None, "scale_mm_per_px_std": cam.mm_per_px_std},
            diagnosis=diag, inputs=[media] if media.is_file() else [],
            command=" ".join(getattr(args, "argv", ["matcal", "fit-modulus", str(media)])),
            series=sag_series(final, prob.meas[0].centerline_mm,
                              before=diag.before.state if diag is not None else None,
                              noise_mm=floor),
            extras={"camera": camera_block(cam, lab_to_paper=lab_to_paper),
                    "frame_image": "frame.png", "timing_s": dict(times)})
        _progress("writing the record and the report ...")
        with od:
            write_record(rec, od.path / "calibration.json", force=True)
            write_report(rec, od.path, frame_image=frame0, force=True)
    except BaseException:
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        raise
    E = res.params["E"]
    print(f"E = {E.value:.5g} Pa ± {E.stderr:.2g} (95 % CI {E.ci95[0]:.5g} .. {E.ci95[1]:.5g}); "
          f"record {out / 'calibration.json'}")
    return 0
