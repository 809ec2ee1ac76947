"""fit-modulus benchmarks: end-to-end time (photo, video) with shares, ci95 coverage, nuisances.

    python benchmarks/fit_modulus.py                 # photo + video timing, coverage
    python benchmarks/fit_modulus.py --photo         # 1280x720 photo end to end
    python benchmarks/fit_modulus.py --video         # 10 s 60 fps 1280x720 video end to end
    python benchmarks/fit_modulus.py --coverage      # ci95 coverage over 60 noise seeds
    python benchmarks/fit_modulus.py --nuisances     # E error through the renderer with nuisances
    python benchmarks/fit_modulus.py --creep         # a creep video: what the diagnosis finds

Synthetic media are rendered once into ``$MATCAL_BENCH_DIR`` (default
/tmp/matcal-bench; delete it after the solid model changes: the renders are
made from the solid's shape). Prints figures and ratios; asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
SAG = ROOT / "data" / "specimens" / "moldstar30_sag.toml"
BENCH = Path(os.environ.get("MATCAL_BENCH_DIR", "/tmp/matcal-bench"))


def _render(name, *extra, E=1.0e6):
    from matcal.cli import main
    BENCH.mkdir(parents=True, exist_ok=True)
    p = BENCH / name
    if not p.exists():
        t0 = time.perf_counter()
        main(["synth", "sag", str(SAG), "--E", str(E), "--out", str(p), "--force", *extra])
        print(f"(rendered {name} in {time.perf_counter() - t0:.1f} s)")
    return p


def _run(media, n_frames=8):
    """fit-modulus end to end (pipeline + record + report written): (0, wall s, record)."""
    from matcal.pipeline import calibrate_modulus, write_calibration
    out = Path(tempfile.mkdtemp(prefix="fm-", dir=BENCH))
    t0 = time.perf_counter()
    res = calibrate_modulus(media, SAG, n_frames=n_frames)
    write_calibration(res.record, out, frame_image=res.frame_image, force=True)
    wall = time.perf_counter() - t0
    rec = json.loads((out / "calibration.json").read_text())
    return 0, wall, rec


def _shares(label, wall, rec, E_true):
    t = rec["timing_s"]
    known = {k: t.get(k, 0.0) for k in ("decode", "grid", "strip", "fit", "diagnose")}
    other = wall - sum(known.values())
    parts = ", ".join(f"{k} {v:.2f} s ({100 * v / wall:.0f} %)" for k, v in known.items())
    E = rec["parameters"]["E"]["value"]
    print(f"{label}: {wall:.2f} s end to end -- {parts}, record+report+other {other:.2f} s "
          f"({100 * other / wall:.0f} %); FE solves in the plain fit {t.get('fit_solves')}; "
          f"E = {E:.6g} Pa ({100 * (E / E_true - 1):+.3f} %), effects "
          f"{[e['name'] for e in rec['diagnosis']['effects']]}")
    if t.get("fit"):
        print(f"   diagnosis / plain fit = {t.get('diagnose', 0.0) / t['fit']:.2f}")


def photo():
    p = _render("sag_1280x720.png")
    rc, wall, rec = _run(p)
    _shares("photo 1280x720", wall, rec, 1.0e6)


def video():
    p = _render("sag_10s_60fps.mp4", "--duration", "10", "--fps", "60")
    rc, wall, rec = _run(p)
    _shares("video 10 s, 60 fps, 1280x720 (8 frames fitted jointly)", wall, rec, 1.0e6)


def creep():
    """A sag video with the renderer's creep (tangent angles x (1 + 0.01 t)), 6 frames jointly."""
    p = _render("creep_4s_10fps.mp4", "--size", "640x360", "--duration", "4", "--fps", "10",
                "--effect", "creep=0.01")
    rc, wall, rec = _run(p, n_frames=6)
    d = rec["diagnosis"]
    t = rec["timing_s"]
    eff = "; ".join(f"{e['name']} {e['value']:.4g} +- {e['stderr']:.2g} {e['unit']} (dBIC "
                    f"{e['delta_bic']:.0f}, {e.get('confidence')})" for e in d["effects"])
    print(f"creep video: E naive {d['before']['parameters']['E']:.6g} Pa, after "
          f"{rec['parameters']['E']['value']:.6g} Pa; found {eff or 'none'}; rms "
          f"{d['before']['residual_rms_mm']:.4f} -> {d['after']['residual_rms_mm']:.4f} mm "
          f"(floor {d.get('noise_floor_mm')}); unexplained {d['unexplained_structure']}; fit "
          f"{t['fit']:.2f} s, diagnosis {t.get('diagnose', 0):.2f} s")


def coverage(n=60):
    from matcal.fit.modulus import Centerline, fit_modulus
    from test_fit_modulus import _ar1, make_specimen, truth_sag

    spec = make_specimen("sag", geometry={"thickness_tol_mm": 0.0})
    s, xy = truth_sag(spec, 1.0e6)
    idx = np.arange(0, len(s), 2)
    for rho in (0.0, 0.6, 0.9):
        hits, z = 0, []
        for seed in range(n):
            rng = np.random.default_rng(100 + seed)
            pts = xy[idx] + _ar1(rng, len(idx), rho, 0.1)
            res = fit_modulus(Centerline(s[idx], pts, np.ones(len(idx))), spec, model="rod",
                              density_rel_std=0.0)
            lo, hi = res.params["E"].ci95
            hits += lo <= 1.0e6 <= hi
            z.append((res.value("E") - 1.0e6) / res.params["E"].stderr)
        print(f"ci95 coverage, 0.1 mm noise, lag-1 correlation {rho}: {hits}/{n} = "
              f"{100 * hits / n:.0f} %; std of (E - E_true)/stderr = {np.std(z):.2f}")


def nuisances():
    cases = [("clean", []), ("sensor noise 4 DN", ["--noise", "4"]),
             ("camera tilt 3 deg", ["--tilt-deg", "3"]), ("lens k1 0.05", ["--k1", "0.05"]),
             ("roll 1.5 deg", ["--roll-deg", "1.5"]), ("jpeg", [])]
    for label, extra in cases:
        name = "nuis_" + label.replace(" ", "_") + (".jpg" if label == "jpeg" else ".png")
        p = _render(name, "--size", "640x360", *extra)
        rc, wall, rec = _run(p)
        E = rec["parameters"]["E"]["value"]
        print(f"{label:>18}: E error {100 * (E / 1e6 - 1):+.3f} %, rms "
              f"{rec['fit']['residual_rms_mm']:.4f} mm, effects "
              f"{[e['name'] for e in rec['diagnosis']['effects']]} ({wall:.1f} s)")


def main():
    ap = argparse.ArgumentParser()
    for k in ("photo", "video", "coverage", "nuisances", "creep"):
        ap.add_argument(f"--{k}", action="store_true")
    a = ap.parse_args()
    every = not (a.photo or a.video or a.coverage or a.nuisances or a.creep)
    if a.photo or every:
        photo()
    if a.video or every:
        video()
    if a.coverage or every:
        coverage()
    if a.nuisances:
        nuisances()
    if a.creep:
        creep()



if __name__ == "__main__":
    main()
