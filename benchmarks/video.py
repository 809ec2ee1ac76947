"""Speed and accuracy of matcal.video on synthetic renders (matcal.synth truth).

    python benchmarks/video.py              # speed: grid+strip and tip tracking vs bare decode
    python benchmarks/video.py --accuracy   # accuracy table (docs/measurement.md)

Speed: each figure is frames/s next to OpenCV's bare decode rate of the same
file (``cv2.VideoCapture.read`` in a loop: the floor), and their ratio.
Tracking is timed over the whole run (decode + per-frame tracking) with the
one-time grid calibration and first-frame strip measurement reported apart.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

from conftest import SPECIMENS, make_specimen  # noqa: E402
from matcal.specimen import load_specimen  # noqa: E402
from matcal.synth import RenderOptions, default_camera, render_decay, render_sag  # noqa: E402
from matcal.video import calibrate_grid, measure_strip, open_media  # noqa: E402
from matcal.video.track import TipTracker, track_tip  # noqa: E402


def sag_shape(spec, droop_deg=75.0, n=150):
    L = spec.geometry.free_length_mm
    s = np.linspace(0, L, n)
    th = -np.deg2rad(droop_deg) * (s / L) ** 1.4
    ds = np.diff(s, prepend=0.0)
    xy = np.column_stack([np.cumsum(np.cos(th) * ds), np.cumsum(np.sin(th) * ds)])
    return xy - xy[0]


def swing_shapes(spec, t, amp=6.0, period=0.425, n=80):
    L = spec.geometry.free_length_mm
    s = np.linspace(0, L, n)
    phi = 1 - np.cos(np.pi * s / (2 * L))
    ds = np.diff(s, prepend=0.0)
    out = []
    for ti in t:
        x = amp * np.cos(2 * np.pi * ti / period) * phi
        th = np.arctan(np.gradient(x, s))
        xx, yy = np.cumsum(np.sin(th) * ds), -np.cumsum(np.cos(th) * ds)
        out.append(np.column_stack([xx - xx[0], yy - yy[0]]))
    return np.array(out)


def decode_rate(path) -> float:
    import cv2
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    n, t0 = 0, time.perf_counter()
    while cap.read()[0]:
        n += 1
    cap.release()
    return n / (time.perf_counter() - t0)


def bench_sag(size, tmp: Path, n_frames=4):
    spec = make_specimen("sag")
    cam = default_camera(spec, width_px=size[0], height_px=size[1], tilt_x_deg=5, k1=-0.1)
    out = tmp / f"sag_{size[0]}.mp4"
    render_sag(spec, sag_shape(spec), out, camera=cam, fps=30.0, duration_s=n_frames / 30.0)
    dec = decode_rate(out)
    t0, n = time.perf_counter(), 0
    for fr in open_media(out):
        measure_strip(fr.image, calibrate_grid(fr.image), spec)
        n += 1
    fps = n / (time.perf_counter() - t0)
    return dec, fps


def bench_track(size, tmp: Path, duration_s=1.0, codec_suffix=".mp4"):
    spec = make_specimen("decay")
    cam = default_camera(spec, width_px=size[0], height_px=size[1])
    t = np.arange(0, duration_s + 0.05, 1 / 1200)
    out = tmp / f"decay_{size[0]}{codec_suffix}"
    render_decay(spec, t, swing_shapes(spec, t), out, fps=60.0, camera=cam)
    dec = decode_rate(out)
    reader = open_media(out)
    t0 = time.perf_counter()
    first = reader.first().image
    camera = calibrate_grid(first)
    tracker = TipTracker(first, camera, spec)
    setup_s = time.perf_counter() - t0
    t0, n = time.perf_counter(), 0
    for fr in reader:
        tracker.step(fr.image)
        n += 1
    fps = n / (time.perf_counter() - t0)
    return dec, fps, setup_s, n


def speed() -> None:
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        print("| stage | frame size | matcal frames/s | bare decode frames/s | ratio |")
        print("|---|---|---|---|---|")
        for size in ((1280, 720), (1920, 1080)):
            dec, fps = bench_sag(size, tmp)
            print(f"| grid + strip (per frame) | {size[0]}x{size[1]} | {fps:.2f} | {dec:.0f} "
                  f"| {fps / dec:.4f} |")
        for size in ((1280, 720), (1920, 1080)):
            dec, fps, setup_s, n = bench_track(size, tmp)
            print(f"| tip tracking ({n} frames, decode included; setup {setup_s:.1f} s) "
                  f"| {size[0]}x{size[1]} | {fps:.0f} | {dec:.0f} | {fps / dec:.2f} |")


# ---------------------------------------------------------------- accuracy
def _dist_to_curve(pts, curve):
    from scipy.spatial import cKDTree
    s = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(curve, axis=0).T))])
    sd = np.linspace(0, s[-1], 20000)
    dense = np.column_stack([np.interp(sd, s, curve[:, 0]), np.interp(sd, s, curve[:, 1])])
    return cKDTree(dense).query(pts)[0]


def _straightness_truth(cam, tc, size):
    w, h = size
    u0, v0 = tc.unproject(np.array([[w / 2, h / 2]]))[0]
    rms = []
    for k in range(-30, 31, 3):
        t = np.linspace(-60, 60, 400)
        for pts in (np.column_stack([np.full_like(t, round(u0) + k), v0 + t]),
                    np.column_stack([u0 + t, np.full_like(t, round(v0) + k)])):
            px = tc.project(pts)
            ok = (px[:, 0] > 0) & (px[:, 0] < w - 1) & (px[:, 1] > 0) & (px[:, 1] < h - 1)
            if ok.sum() < 50:
                continue
            q = cam.undistort_px(px[ok])
            rms.append(np.linalg.svd(q - q.mean(axis=0), compute_uv=False)[1] / np.sqrt(len(q)))
    return float(np.sqrt(np.mean(np.square(rms))))


def accuracy(seeds=(0, 1, 2)) -> None:
    import cv2
    rows = []
    cases = [("Mold Star 30 (opaque)", "moldstar30_sag.toml", 75.0),
             ("Ecoflex 30 (translucent)", "ecoflex30_sag.toml", 80.0)]
    cams = [("straight", {}), ("tilt 8/-5 deg, k1 -0.2", dict(tilt_x_deg=8, tilt_y_deg=-5, k1=-0.2))]
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for label, fname, droop in cases:
            spec = load_specimen(SPECIMENS / fname)
            for cname, ckw in cams:
                sc, st, cl, tip = [], [], [], []
                for seed in seeds:
                    cam = default_camera(spec, width_px=1280, height_px=720, **ckw)
                    out = tmp / f"a{seed}.png"
                    tr = render_sag(spec, sag_shape(spec, droop), out, camera=cam, seed=seed,
                                    force=True)
                    img = cv2.imread(str(out))
                    c = calibrate_grid(img)
                    tc = tr.camera
                    ctr = np.array([[639.5, 359.5]])
                    sc.append(abs(c.mm_per_px / tc.mm_per_px(tc.unproject(ctr)[0]) - 1))
                    st.append(_straightness_truth(c, tc, (1280, 720)))
                    m = measure_strip(img, c, spec)
                    ref = tr.centerlines_mm[0]
                    cl.append(np.sqrt(np.mean(_dist_to_curve(m.centerline_mm, ref) ** 2)))
                    tip.append(np.hypot(*(m.tip_mm - ref[-1])))
                rows.append((f"{label}, {cname}", c.mm_per_px, max(sc), max(st), max(cl), max(tip)))
        print(f"sag images 1280x720, seeds {list(seeds)}: worst case over seeds")
        print("| case | mm/px | scale error | straightness after model (px RMS, true lines) "
              "| centerline RMS (mm) | tip error (mm) |")
        print("|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r[0]} | {r[1]:.4f} | {100 * r[2]:.4f} % | {r[3]:.4f} | {r[4]:.4f} | {r[5]:.3f} |")
        print()
        _tip_accuracy(tmp)


def _tip_accuracy(tmp: Path) -> None:
    from scipy.optimize import curve_fit
    spec = make_specimen("decay")
    print("decay videos 1280x720, 60 fps, shutter 1/120 s, tip x = 6 mm cos(2 pi t / 0.425 s)")
    print("| file | tip noise x (mm RMS) | tip noise y (mm RMS) | bias x, y (mm) | period error |")
    print("|---|---|---|---|---|")
    for suffix, what in ((".avi", "FFV1 (lossless)"), (".mp4", "MPEG-4 part 2 (mp4v, lossy)")):
        t = np.arange(0, 2.05, 1 / 1200)
        out = tmp / f"acc{suffix}"
        cam = default_camera(spec, width_px=1280, height_px=720)
        tr = render_decay(spec, t, swing_shapes(spec, t), out, fps=60.0, camera=cam, force=True)
        df = track_tip(out, spec=spec)
        ex = df.x_mm.to_numpy() - tr.tip_mm[:, 0]
        ey = df.y_mm.to_numpy() - tr.tip_mm[:, 1]
        tt, x = df.t_s.to_numpy(), df.x_mm.to_numpy()
        p, _ = curve_fit(lambda t, a, T, ph, c: a * np.cos(2 * np.pi * t / T + ph) + c,
                         tt, x, p0=[6.0, 0.42, 0.0, 0.0])
        print(f"| {what} | {np.nanstd(ex):.4f} | {np.nanstd(ey):.4f} | {np.nanmean(ex):+.3f}, "
              f"{np.nanmean(ey):+.3f} | {100 * abs(p[1] / 0.425 - 1):.4f} % |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--accuracy", action="store_true", help="print the accuracy table instead")
    args = ap.parse_args()
    accuracy() if args.accuracy else speed()


if __name__ == "__main__":
    main()
