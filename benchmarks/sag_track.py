"""Accuracy of matcal's sag-photo tracker against the independent generator's truth.

    python benchmarks/sag_track.py --strip white_translucent [--cache out/sagtrack]
    python benchmarks/sag_track.py --ids clean-sag-018,clean-sag-000 [--cache DIR]
    python benchmarks/sag_track.py --videos --ids creep-sag-008 [--cache DIR]

Renders the sag cases of the independent confusion matrix (tests/indep, seed
0, the looks of the benchmark) once into ``--cache`` (re-used on later runs,
so a tracker change is measured on the same pictures), then runs matcal's
measurement of the pipeline (``calibrate_grid`` on the first frame,
``measure_strip``) and compares the measured mid-line with the truth in
*image pixels*: the true mid-line (lab mm, strip plane) is mapped through the
generator's layout and camera, so the figure is the tracker's alone (no
camera model, no parallax, no gravity tilt enters it). Lengths are quoted in
mm at the paper scale (px x ``mm_per_px_paper``).

Per case: followed length / free length, rms of the signed normal distance
to the true mid-line, its mean (bias; > 0: measured above the truth, on the
side of lab +y, i.e. less sag), the bias over the five fifths of the free
length, the root error (measured lab origin vs the true clamp edge on the
mid-line) and the tip error (along the true tangent: > 0 beyond the true tip;
across: signed normal). ``--videos``: creep/sag videos, every frame measured
as the pipeline does (first frame's scene reused), each frame's tip error
against the true tip of that frame (lab mm) and its spread over the frames.
Writes ``--json`` (rows) when given. Asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def _cases(ids, strip, tests=("sag",)):
    from indep.cases import random_case
    from indep.confusion import case_list

    out = []
    for case in case_list(30, 0):
        cid, injected, test, seed = case
        if test not in tests or (ids and cid not in ids):
            continue
        c = random_case(np.random.default_rng(seed), None if injected == "clean" else injected,
                        test, supported=True)
        if strip and c.look.strip != strip:
            continue
        out.append((case, c))
    return out


def _render(case, c, cache: Path):
    """Media path and truth of one case, rendered into ``cache`` once."""
    from indep.confusion import CREEP_FPS, CREEP_S
    from indep.render import render_sag
    from indep.specimens import write_specimen
    from matcal.specimen import load_specimen

    d = cache / case[0]
    done = d / "done.json"
    if done.exists():
        meta = json.loads(done.read_text())
        return meta["media"], json.loads(Path(meta["truth"]).read_text()), \
            load_specimen(d / "specimen.toml")
    d.mkdir(parents=True, exist_ok=True)
    spec = load_specimen(write_specimen(c.spec, d / "specimen.toml"))
    _, truth = render_sag(spec, c.E, c.look, effect=c.effect, seed=c.seed, path=d / "sag",
                          duration_s=CREEP_S if c.video else None, fps=CREEP_FPS)
    tp = Path(truth["media"] + ".truth.json")
    done.write_text(json.dumps({"media": truth["media"], "truth": str(tp)}))
    return truth["media"], json.loads(tp.read_text()), spec


def _truth_px(truth, xy_lab):
    """True mid-line (n, 2) lab mm -> observed px (n, 2), and its px unit normals (lab +y side)."""
    from indep.camera import Camera

    cd, lay = truth["camera"], truth["layout"]
    cam = Camera(tuple(cd["size"]), cd["f_px"], np.asarray(cd["c_px"]), np.asarray(cd["R"]),
                 np.asarray(cd["C_mm"]), cd["k1"], cd["k2"])
    sign = -1.0 if lay["clamp_side"] == "right" else 1.0
    tilt = math.radians(lay["gravity_tilt_deg"])
    R = np.array([[math.cos(-tilt), -math.sin(-tilt)], [math.sin(-tilt), math.cos(-tilt)]])
    z = lay["strip_plane_z_mm"]

    def px(xy):
        uv = np.asarray(lay["clamp_edge_uv_mm"]) + (np.asarray(xy) * [sign, 1.0]) @ R.T
        return cam.project(np.column_stack([uv, np.full(len(uv), z)]))

    xy = np.asarray(xy_lab, float)
    t = np.gradient(xy, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    n_lab = np.column_stack([-t[:, 1], t[:, 0]])
    p0, p1 = px(xy), px(xy + 0.05 * n_lab)
    n_px = (p1 - p0) / np.linalg.norm(p1 - p0, axis=1, keepdims=True)
    return p0, n_px


def _dense(s, xy, ds=0.02):
    s, xy = np.asarray(s, float), np.asarray(xy, float)
    sg = np.arange(s[0], s[-1], ds)
    return sg, np.column_stack([np.interp(sg, s, xy[:, k]) for k in (0, 1)])


def compare(m, truth, xy_true=None, s_true=None) -> dict:
    """Errors of one ``StripMeasurement`` against the truth (px, and mm at the paper scale)."""
    from scipy.spatial import cKDTree

    s_true = np.asarray(truth["s_mm"] if s_true is None else s_true, float)
    xy_true = np.asarray(truth["centerline_mm"] if xy_true is None else xy_true, float)
    sg, xyg = _dense(s_true, xy_true)
    P, N = _truth_px(truth, xyg)
    k = 1.0 / truth["mm_per_px_paper"]                           # px per paper mm
    d, i = cKDTree(P).query(m.centerline_px)
    signed = np.einsum("ij,ij->i", m.centerline_px - P[i], N[i])
    L = float(s_true[-1])
    frac = sg[i] / L
    fifths = [float(np.mean(signed[(frac >= a) & (frac < a + 0.2)])) / k
              if np.any((frac >= a) & (frac < a + 0.2)) else None for a in np.arange(5) * 0.2]
    t_tip = P[-1] - P[-2]
    t_tip /= np.linalg.norm(t_tip)
    e_tip = np.asarray(m.tip_px) - P[-1]
    e_root = np.asarray(m.origin_px) - np.asarray(truth["clamp_edge_px"])
    return {"followed": float(m.s_mm[-1] / L), "rms_mm": float(np.sqrt(np.mean(signed ** 2))) / k,
            "bias_mm": float(np.mean(signed)) / k, "max_mm": float(np.max(np.abs(signed))) / k,
            "bias_fifths_mm": fifths, "root_mm": float(np.hypot(*e_root)) / k,
            "tip_along_mm": float(e_tip @ t_tip) / k,
            "tip_across_mm": float(e_tip @ np.array([-t_tip[1], t_tip[0]]) *
                                   np.sign(np.array([-t_tip[1], t_tip[0]]) @ N[-1])) / k,
            "look": m.look, "band": bool(m.band), "n": int(len(m.s_mm))}


def measure_photo(media, spec, truth) -> dict:
    from matcal.video.grid import calibrate_grid
    from matcal.video.io import open_media
    from matcal.video.strip import measure_strip

    fr = next(iter(open_media(media)))
    t0 = time.process_time()
    cam = calibrate_grid(fr.image, pitch_mm=spec.setup.grid_pitch_mm)
    m = measure_strip(fr.image, cam, spec)
    row = compare(m, truth)
    row["cpu_s"] = time.process_time() - t0
    return row


def measure_video(media, spec, truth, n_frames=8) -> list:
    """Per-frame errors of a sag video measured as ``pipeline.modulus._measure`` does:
    frame 0 against the full true mid-line (:func:`compare`), every frame's tip
    (lab mm, paper scale) against the true tip of that frame."""
    from matcal.pipeline.modulus import _measure

    _, meas, _, _ = _measure(str(media), spec, n_frames, {})
    t_true = np.asarray(truth["t_s"], float)
    tips = np.asarray(truth["tip_mm_per_frame"], float)
    rows = []
    for t, m in meas:
        k = int(np.argmin(np.abs(t_true - float(t))))
        e = np.asarray(m.tip_mm) - tips[k]
        r = {"t_s": float(t), "tip_err_x_mm": float(e[0]), "tip_err_y_mm": float(e[1]),
             "followed_mm": float(m.s_mm[-1])}
        if k == 0:
            r.update(compare(m, truth))
        rows.append(r)
    return rows


def _fmt(cid, c, r) -> str:
    if "error" in r:
        return f"{cid:26s} {c.look.codec:4s} {'x'.join(map(str, c.look.size)):9s} ERROR {r['error']}"
    f = " ".join("  -  " if v is None else f"{v:+.3f}" for v in r["bias_fifths_mm"])
    return (f"{cid:26s} {c.look.codec:4s} {'x'.join(map(str, c.look.size)):9s} "
            f"{r['look'][:5]:5s}{'B' if r['band'] else ' '} fol {r['followed']:.2f} "
            f"rms {r['rms_mm']:.4f} bias {r['bias_mm']:+.4f} [{f}] root {r['root_mm']:.3f} "
            f"tip {r['tip_along_mm']:+.3f}/{r['tip_across_mm']:+.3f} mm")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ids", default="")
    ap.add_argument("--strip", default="", help="only cases of this strip look")
    ap.add_argument("--cache", default=str(ROOT / "out" / "sagtrack"))
    ap.add_argument("--json", default="")
    ap.add_argument("--videos", action="store_true")
    a = ap.parse_args(argv)
    from matcal.errors import MatcalError

    ids = set(filter(None, a.ids.split(",")))
    cache = Path(a.cache)
    rows = []
    for case, c in _cases(ids, a.strip):
        if bool(c.video) != a.videos:
            continue
        media, truth, spec = _render(case, c, cache)
        try:
            r = (measure_video if a.videos else measure_photo)(media, spec, truth)
        except MatcalError as exc:
            r = {"error": str(exc).splitlines()[0][:120]}
        if a.videos and isinstance(r, list):
            ex, ey = (np.array([f[k] for f in r]) for k in ("tip_err_x_mm", "tip_err_y_mm"))
            print(f"{case[0]:26s} tip error per frame x {np.round(ex, 3).tolist()} "
                  f"y {np.round(ey, 3).tolist()} mm; spread (sd) x {ex.std():.4f} "
                  f"y {ey.std():.4f} mm", flush=True)
        elif a.videos:
            print(case[0], json.dumps(r))
        else:
            print(_fmt(case[0], c, r), flush=True)
        rows.append({"id": case[0], "codec": c.look.codec, "size": list(c.look.size),
                     "strip": c.look.strip, **(r if isinstance(r, dict) else {"frames": r})})
    ok = [r for r in rows if "rms_mm" in r]
    if ok and not a.videos:
        print(f"{len(rows)} cases, {len(rows) - len(ok)} failed; median rms "
              f"{np.median([r['rms_mm'] for r in ok]):.4f} mm, mean bias "
              f"{np.mean([r['bias_mm'] for r in ok]):+.4f} mm, median |tip along| "
              f"{np.median([abs(r['tip_along_mm']) for r in ok]):.3f} mm, median root "
              f"{np.median([r['root_mm'] for r in ok]):.3f} mm")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
