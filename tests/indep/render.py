"""render_sag / render_decay: one scene from specimen, modulus, look and effect, with its truth."""
from __future__ import annotations

import math
import time

import numpy as np

from .effects import Effect
from .looks import Look
from .physics import CREEP_TAU_S, DecayMotion, creep_modulus, sag_shape
from .raster import Curve
from .scene import Sensor, VideoOut, encode_photo, make_stage, write_truth

__all__ = ["render_sag", "render_decay", "as_specimen"]


def as_specimen(spec):
    """A matcal Specimen from a Specimen, a dict of contract keys, or a TOML path."""
    from matcal.specimen import Specimen, load_specimen
    if isinstance(spec, Specimen):
        return spec
    if isinstance(spec, dict):
        return Specimen.from_dict(spec)
    return load_specimen(spec)


def _effect(effect):
    if effect is None or isinstance(effect, Effect):
        return effect
    name, value = effect
    return Effect(str(name), float(value))


def _truth_common(spec, E, look, stage, effect, seed, kind):
    cam = stage.camera
    return {"schema": "indep.truth/1", "kind": kind, "seed": seed, "E_Pa": float(E),
            "specimen": spec.to_dict(), "plane": spec.plane,
            "effect": effect.to_dict() if effect is not None else None,
            "look": stage.look.to_dict(), "camera": cam.to_dict(),
            "mm_per_px_paper": cam.mm_per_px(0.0),
            "mm_per_px_strip": cam.mm_per_px(stage.layout.plane_z),
            "layout": {"clamp_edge_uv_mm": stage.layout.origin_uv.tolist(),
                       "strip_plane_z_mm": stage.layout.plane_z,
                       "gravity_tilt_deg": math.degrees(stage.layout.tilt_rad),
                       "clamp_block_local_mm": list(stage.layout.block),
                       "clamp_side": spec.setup.clamp_side},
            "clamp_edge_px": cam.project(np.array([[*stage.layout.origin_uv,
                                                    stage.layout.plane_z]]))[0].tolist()}


def render_sag(spec, E: float, look: Look, effect=None, seed: int = 0, path=None,
               duration_s: float | None = None, fps: float = 15.0, physics: str = "elastica"):
    """Render a sag photo (or, with ``duration_s``, a static/creeping sag video).

    Parameters
    ----------
    spec : Specimen | dict | path
        Sag specimen (contract keys).
    E : float
        Young's modulus, Pa (plane-strain convention of the contract).
    look : Look
    effect : Effect | (name, value) | None
    path : str | Path, optional
        Where to write the media (suffix replaced by the look's codec); a
        ``<media>.truth.json`` is written beside it.
    duration_s, fps : video length and rate (a creep effect needs a video).
    physics : "elastica" (own heavy elastica) or "fe" (``matcal.solid``).

    Returns
    -------
    image : (h, w, 3) uint8 ndarray
        Frame 0 as decoded from its encoding (photos) or as rendered (videos).
    truth : dict
        E, specimen, effect, look, camera, layout, ``s_mm``, ``centerline_mm``
        (frame 0, lab frame), ``tip_mm`` and, for videos, per-frame tips.
    """
    t_start = time.perf_counter()
    spec, effect = as_specimen(spec), _effect(effect)
    rng = np.random.default_rng(seed)
    if effect is not None and effect.name == "creep" and not duration_s:
        raise ValueError("a creep effect needs a video (duration_s)")
    times = [0.0] if not duration_s else list(np.arange(int(round(duration_s * fps))) / fps)
    key_t = times if effect is None or effect.name != "creep" else \
        list(np.linspace(0.0, times[-1], min(len(times), 9)))
    shapes = [sag_shape(spec, E, effect, t, physics) for t in
              (key_t if effect is not None and effect.name == "creep" else [0.0])]
    inside = spec.geometry.clamp_mm + 2.0
    curves = [Curve.with_root(s, xy, inside) for s, xy in shapes]
    par = effect.value if effect is not None and effect.name == "parallax" else 1.0
    tilt = effect.value if effect is not None and effect.name == "gravity_tilt" else 0.0
    stage = make_stage(look, "sag", spec.setup.clamp_side, [c.c for c in curves],
                       spec.geometry.thickness_mm, spec.geometry.clamp_mm, rng,
                       parallax=par, tilt_deg=tilt, pitch_mm=spec.setup.grid_pitch_mm)
    sensor = Sensor(stage.look, rng, stage.paper, stage.roi)
    truth = _truth_common(spec, E, look, stage, effect, seed, "sag")
    s_mm, xy0 = shapes[0]
    truth.update({"s_mm": s_mm, "centerline_mm": xy0, "tip_mm": xy0[-1]})
    if not duration_s:
        lin, _ = stage.frame(curves[0])
        img, out = encode_photo(sensor(lin), stage.look, path)
        truth["media"] = str(out) if out else None
        truth["render_s"] = time.perf_counter() - t_start
        if out:
            write_truth(truth, out)
        return img, truth
    vid = VideoOut(path, stage.look, fps) if path is not None else None
    first, s0, tips = None, None, []
    for t in times:
        cv = curves[0] if len(curves) == 1 else _interp_curve(curves, key_t, t)
        lin, s0 = stage.frame(cv, s0)
        img = sensor(lin)
        tips.append(cv.c[-1])
        first = img if first is None else first
        if vid is not None:
            vid.write(img)
    if vid is not None:
        vid.close()
        truth["media"] = str(vid.path)
        truth["codec"] = vid.codec
    truth.update({"t_s": times, "tip_mm_per_frame": np.array(tips), "fps": fps,
                  "creep_law": f"E(t) = E / (1 + rate*tau*(1 - exp(-t/tau))), tau = "
                               f"{CREEP_TAU_S} s",
                  "E_end_Pa": creep_modulus(E, effect.value, times[-1])
                  if effect is not None and effect.name == "creep" else E})
    truth["render_s"] = time.perf_counter() - t_start
    if vid is not None:
        write_truth(truth, vid.path)
    return first, truth


def _interp_curve(curves, key_t, t):
    """Linear interpolation in time between the key shapes (same s grid)."""
    k = int(np.clip(np.searchsorted(key_t, t) - 1, 0, len(key_t) - 2))
    f = (t - key_t[k]) / (key_t[k + 1] - key_t[k])
    c = (1 - f) * curves[k].c + f * curves[k + 1].c
    return Curve(curves[k].s, c, curves[k].s_end)


def render_decay(spec, E: float, look: Look, path, effect=None, seed: int = 0,
                 zeta: float | None = 0.01, rayleigh=None, release_mm: float = 10.0,
                 duration_s: float = 5.0, fps: float = 60.0, start_phase: float | None = None):
    """Render a decay video of the hanging strip released by a tip swing; returns the truth.

    ``zeta`` (mode-1 damping ratio, split half-half into Rayleigh alpha and
    beta) or ``rayleigh=(alpha 1/s, beta s)``; ``start_phase`` (0-1 of a
    period, random when None) is the motion time of frame 0. Motion blur:
    the box average over ``look.shutter_s`` of the moving band, in closed form.
    Truth: ``f_hz`` (FE modes 1, 2), ``zeta`` (per mode), ``alpha``/``beta``,
    ``t_s``, ``tip_mm`` (frames, 2) at the exposure centres, ``q1_mm``.
    """
    t_start = time.perf_counter()
    spec, effect = as_specimen(spec), _effect(effect)
    rng = np.random.default_rng(seed)
    mot = DecayMotion(spec, E, zeta1=zeta, rayleigh=rayleigh, release_mm=release_mm,
                      effect=effect, duration_s=duration_s + 1.0)
    T1 = 1.0 / mot.f_hz[0]
    t0 = (rng.uniform(0, 0.5) if start_phase is None else start_phase) * T1
    n = int(round(duration_s * fps))
    times = t0 + np.arange(n) / fps
    inside = spec.geometry.clamp_mm + 2.0
    s = mot.s_mm
    probe = [mot.centerline(t) for t in np.linspace(t0, t0 + T1, 9)]
    stage = make_stage(look, "decay", "top", probe, spec.geometry.thickness_mm,
                       spec.geometry.clamp_mm, rng, pitch_mm=spec.setup.grid_pitch_mm, hull=True)
    sensor = Sensor(stage.look, rng, stage.paper, stage.roi)
    vid = VideoOut(path, stage.look, fps)
    shutter, h = stage.look.shutter_s, 0.5e-3
    s0, tips = None, []
    try:
        for t in times:
            c = mot.centerline(t)
            cv = Curve.with_root(s, c, inside)
            vel = (mot.centerline(t + h) - mot.centerline(t - h)) / (2 * h)
            tan = _tangent(c)
            vn = np.interp(cv.s, s, _normal_speed(vel, tan), left=0.0) * shutter
            vt_end = float(vel[-1] @ tan[-1]) * shutter
            lin, s0 = stage.frame(cv, s0, vn, vt_end)
            vid.write(sensor(lin))
            tips.append(c[-1])
    finally:
        vid.close()
    q1, q2 = mot.q(times)
    truth = _truth_common(spec, E, look, stage, effect, seed, "decay")
    truth.update({"media": str(vid.path), "codec": vid.codec, "fps": fps,
                  "t_s": np.arange(n) / fps,
                  "motion_t0_s": t0, "tip_mm": np.array(tips), "q1_mm": q1, "q2_mm": q2,
                  "f_hz": mot.f_hz.tolist(), "zeta": mot.zeta.tolist(), "alpha": mot.alpha,
                  "beta": mot.beta, "material_share": mot.share.tolist(),
                  "release_mm": release_mm, "motion": mot.info,
                  "render_s": time.perf_counter() - t_start,
                  "time_note": "t_s is the container time i/fps; the motion time (release "
                               "at 0) is t_s + motion_t0_s"})
    write_truth(truth, vid.path)
    return truth


def _tangent(c):
    d = np.gradient(c, axis=0)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _normal_speed(vel, t):
    return t[:, 0] * vel[:, 1] - t[:, 1] * vel[:, 0]
