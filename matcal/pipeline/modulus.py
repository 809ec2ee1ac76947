"""Sag photo or video -> calibration record holding E (the ``fit-modulus`` pipeline).

Frames -> graph-paper camera model (first frame) -> strip centerline per
frame -> joint normal-distance fit of E against the finite-element strip ->
diagnosis (optional) -> an in-memory calibration record. Nothing is written
here: :func:`matcal.pipeline.write_calibration` writes a result.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
# the tracker's systematic edge error across / along the strip, px: a property of the
# tracker (matcal.video.accuracy), importable from here too
from ..video.accuracy import END_PX, RESOLUTION_PX
from .progress import say

__all__ = ["ModulusResult", "calibrate_modulus", "fit_media", "clamp_face_angle", "RESOLUTION_PX",
           "END_PX", "FACE_ANGLE_STD_DEG"]

log = logging.getLogger(__name__)

#: 1-sigma accuracy of the clamp face's angle against the grid, deg. Measured: the
#: tracker's face line against the independent generator's block on 28 clean sag
#: scenes (720p/1080p, PNG/JPEG, opaque and translucent strips) is off by 0.09 deg
#: rms, 0.37 deg at most; a real block's machined face is straighter than that.
FACE_ANGLE_STD_DEG = 0.15


@dataclass(frozen=True)
class ModulusResult:
    """What :func:`calibrate_modulus` found (nothing written yet).

    Attributes
    ----------
    record : dict            the calibration record (validated when written)
    frame_image : (h, w, 3) uint8 ndarray   first measured frame (BGR), for the overlay
    fit : FitResult          the final fit (after the diagnosis' extensions)
    diagnosis : Diagnosis or None
    times : dict             seconds spent in decode / grid / strip / fit / diagnose
    """

    record: dict
    frame_image: np.ndarray
    fit: object
    diagnosis: object = None
    times: dict = field(default_factory=dict)


def _say(progress, msg: str) -> None:
    say(progress, msg, log)


def _measure(media: str, spec, n_frames: int, times: dict, progress=None,
             reuse_scene: bool = True):
    """Camera model from the first frame, centerlines of up to ``n_frames`` frames.

    The camera stands still, and so do the clamp and the paper: like the
    camera model, the paper view and the clamp face of the first frame serve
    every later frame (``reuse_scene``; False: each frame finds its own).
    The paper model is found again in every frame: it is estimated around
    the strip, which creeps away from where the first frame saw it.
    """
    from ..video.grid import calibrate_grid
    from ..video.io import open_media
    from ..video.strip import measure_strip, strip_scene

    t0 = time.perf_counter()
    reader = open_media(media)
    total = max(int(reader.n_frames), 1)
    want = set(np.unique(np.linspace(0, total - 1, max(1, min(n_frames, total))).round().astype(int)))
    cam, meas, frame0, decode, scene = None, [], None, 0.0, None
    for fr in reader:
        if fr.index not in want:
            continue
        decode += time.perf_counter() - t0
        if cam is None:
            _say(progress, "calibrating the camera on the graph paper ...")
            t1 = time.perf_counter()
            cam = calibrate_grid(fr.image, pitch_mm=spec.setup.grid_pitch_mm)
            times["grid"] = time.perf_counter() - t1
            frame0 = fr.image
        t1 = time.perf_counter()
        if scene is None and reuse_scene and len(want) > 1:
            scene = strip_scene(fr.image, cam, spec, paper=False)
        m = measure_strip(fr.image, cam, spec, scene=scene)
        times["strip"] = times.get("strip", 0.0) + time.perf_counter() - t1
        meas.append((fr.t_s, m))
        if len(meas) > 1:
            _say(progress, f"measured frame {len(meas)}/{len(want)}")
        t0 = time.perf_counter()
        if len(meas) == len(want):
            break
    times["decode"] = decode
    if not meas:
        raise InputError(f"{media}: no frame could be read")
    return cam, meas, frame0, reader.kind


def fit_media(media, spec, *, n_frames=8, model="solid", diagnose=True, times=None, progress=None):
    """Measure and fit; returns (camera, measurements, frame0, problem, plain SagFit, Diagnosis|None).

    ``times`` (dict) receives the seconds spent in decode / grid / strip / fit / diagnose.
    """
    from ..diagnose import diagnose_sag
    from ..fit.modulus import Centerline, SagProblem

    times = {} if times is None else times
    if spec.setup.test != "sag":
        raise InputError(f"fit-modulus needs a sag specimen (setup.test = \"sag\"), "
                         f"got {spec.setup.test!r}")
    cam, raw, frame0, kind = _measure(str(media), spec, n_frames, times, progress)
    rel = cam.mm_per_px_std / cam.mm_per_px if cam.mm_per_px > 0 else 0.0
    face_w = RESOLUTION_PX * cam.mm_per_px / np.radians(FACE_ANGLE_STD_DEG)
    ms = [Centerline(m.s_mm, m.centerline_mm, m.confidence,
                     t_s=float(t) if kind in ("video", "sequence") and len(raw) > 1 else None,
                     scale_rel_std=float(rel),
                     clamp_angle_rad=clamp_face_angle(cam, m, spec.setup.clamp_side),
                     clamp_angle_weight_mm=float(face_w)) for t, m in raw]
    _say(progress, f"fitting E to {len(ms)} centerline(s) ...")
    t1 = time.perf_counter()
    prob = SagProblem(ms, spec, model=model, end_weight=RESOLUTION_PX / END_PX)
    plain = prob.fit()
    times["fit"] = time.perf_counter() - t1
    times["fit_solves"] = prob.nsolve
    diag = None
    if diagnose:
        _say(progress, "diagnosing the residual ...")
        t1 = time.perf_counter()
        diag = diagnose_sag(ms, spec, problem=prob, min_floor=RESOLUTION_PX * cam.mm_per_px,
                            systematic=RESOLUTION_PX * cam.mm_per_px)
        diag = _with_limits(diag, spec, ms, RESOLUTION_PX / END_PX, 0.0)   # as rule (c) does
        times["diagnose"] = time.perf_counter() - t1
    return cam, raw, frame0, prob, plain, diag


def clamp_face_angle(cam, m, side: str) -> float | None:
    """Angle of the clamp block in the lab frame (rad, counter-clockwise, y up) from
    the measured face line (``m.clamp_edge_px``): 0 for a face along the grid's
    vertical. A block level with gravity in front of a tilted grid shows the tilt
    (a plumb line); a compliant clamp turns the strip's root, not the block. None
    for a top clamp or a face that was not measured."""
    from ..video.strip import lab_axes
    pts = getattr(m, "clamp_edge_px", None)
    if side not in ("left", "right") or pts is None:
        return None
    q = cam.px_to_mm(np.asarray(pts, float).reshape(2, 2)) @ lab_axes(side).T
    v = q[1] - q[0]
    if not (np.all(np.isfinite(v)) and np.hypot(*v) > 0):
        return None
    v = v if v[1] >= 0 else -v
    return float(np.arctan2(-v[0], v[1]))


def _with_limits(diag, spec, ms, end_weight, systematic):
    """``diag`` carrying its detection limits (:func:`matcal.diagnose.limits.record_sag_limits`)
    at the fitted E; unchanged (a warning logged) when they cannot be computed."""
    import dataclasses

    from ..diagnose.limits import record_sag_limits
    from ..errors import MatcalError
    try:
        lim = record_sag_limits(spec, float(diag.after.params["E"]), diag,
                                points_per_view=len(ms[0].s_mm), end_weight=end_weight,
                                systematic_mm=systematic,
                                face_weight_mm=float(ms[0].clamp_angle_weight_mm))
    except (MatcalError, np.linalg.LinAlgError, ValueError) as exc:
        log.warning("detection limits not computed: %s", exc)
        return diag
    return dataclasses.replace(diag, limits=lim)


def _specimen(specimen):
    from ..specimen import Specimen, load_specimen

    return specimen if isinstance(specimen, Specimen) else load_specimen(specimen)


def check_media(media) -> Path:
    """``media`` as a Path; InputError when it names no file (globs are left to the reader)."""
    p = Path(media)
    if not p.exists() and not any(ch in str(p) for ch in "*?["):
        raise InputError(f"media not found: {p}")
    return p


def calibrate_modulus(media, specimen, *, n_frames: int = 8, model: str = "solid",
                      diagnose: bool = True, command: str | None = None,
                      progress=None) -> ModulusResult:
    """E from a sag photo or video, as an in-memory calibration record.

    Parameters
    ----------
    media : str or Path
        Sag photo, video, image folder or glob.
    specimen : str, Path or Specimen
        The specimen (``setup.test = "sag"``).
    n_frames : int
        Video: frames measured, evenly spread.
    model : {"solid", "rod"}
        Forward model: finite-element strip or rod elastica.
    diagnose : bool
        Run the effect diagnosis.
    command : str, optional
        The command line recorded in the provenance.
    progress : callable, optional
        ``progress(message)`` for each step (default: logged).

    Raises
    ------
    InputError, MeasurementError, ConvergenceError
        One-line messages; nothing is written.
    """
    from ..record import build_record, camera_block, fit_lab_to_paper, sag_series

    spec = _specimen(specimen)
    media = check_media(media)
    if n_frames < 1:
        raise InputError(f"n_frames must be >= 1, got {n_frames}")
    times: dict = {}
    cam, raw, frame0, prob, plain, diag = fit_media(
        media, spec, n_frames=n_frames, model=model, diagnose=diagnose, times=times,
        progress=progress)
    from ..diagnose.best import sag_result

    final = diag.after.state if diag is not None else plain
    res = sag_result(diag, plain)      # the refit with the effects; E covers look-alikes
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
               "material": "neo-hookean" if model == "solid" else "linear-rod",
               "damping": None, "effects": effects},
        parameters=res, fit=fit_block,
        measurement={"scale_mm_per_px": cam.mm_per_px, "period_s": None,
                     "damping_ratio": None, "scale_mm_per_px_std": cam.mm_per_px_std},
        diagnosis=diag, inputs=[media] if media.is_file() else [],
        command=command or f"matcal fit-modulus {media}",
        series=sag_series(final, prob.meas[0].centerline_mm,
                          before=diag.before.state if diag is not None else None,
                          noise_mm=floor),
        extras={"camera": camera_block(cam, lab_to_paper=lab_to_paper),
                "frame_image": "frame.png", "timing_s": dict(times)})
    return ModulusResult(rec, frame0, res, diag, times)
