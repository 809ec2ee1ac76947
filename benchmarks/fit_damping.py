"""fit-damping benchmarks and validation figures.

    python benchmarks/fit_damping.py            # end to end on an 8 s decay video, time shares
    python benchmarks/fit_damping.py --lms      # real LMS decay vs published PFF backbone
                                                #   (table + docs/img/lms_backbone.png)
    python benchmarks/fit_damping.py --lms --filter-free   # + independent raw-signal fits
    python benchmarks/fit_damping.py --thesis   # thesis cross-check (period, alpha/beta, tau)

Why the LMS backbone differs from the published PFF one at amplitude ~100 (the
PFF processing re-implemented, filter variants, known-truth records):
``benchmarks/pff_reference.py`` (docs/validation.md section 2).

The video is rendered with ``matcal synth decay`` (Mold Star 30, 95 mm free
length, E = 1 MPa, Rayleigh alpha = 0.2 1/s, beta = 1e-3 s) into a temporary
directory; rendering is not timed. Figures are printed, never asserted.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
REAL = REPO.parent / "shared" / "reference" / "real"
SPEC95 = REPO / "data" / "specimens" / "moldstar30_decay95.toml"
SPEC85 = REPO / "data" / "specimens" / "moldstar30_decay85.toml"


def end_to_end(duration_s: float = 8.0) -> None:
    from matcal.cli import main

    with tempfile.TemporaryDirectory() as tmp:
        video = Path(tmp) / "decay95.mp4"
        t0 = time.perf_counter()
        rc = main(["synth", "decay", str(SPEC95), "--E", "1e6", "--rayleigh", "0.2", "0.001",
                   "--release-mm", "11.5", "--duration", str(duration_s), "--size", "800x450",
                   "--seed", "2", "--noise", "2", "--out", str(video)])
        if rc != 0:
            sys.exit("rendering failed")
        print(f"rendered {duration_s:g} s video in {time.perf_counter() - t0:.1f} s (not timed)")
        from matcal.pipeline import calibrate_damping, write_calibration
        t0, c0 = time.perf_counter(), time.process_time()
        res = calibrate_damping([video], [SPEC95], E=1e6)
        write_calibration(res.record, Path(tmp) / "out")
        total, cpu = time.perf_counter() - t0, time.process_time() - c0
        times = dict(res.times)
        rec = json.loads((Path(tmp) / "out" / "calibration.json").read_text())
    rest = total - sum(times.values())
    print(f"fit-damping end to end: {total:.1f} s wall, {cpu:.1f} s CPU of this process "
          f"(target <= 30 s; wall time includes waiting for the 2 shared cores)")
    for k, v in sorted(times.items(), key=lambda kv: -kv[1]):
        print(f"  {k:<14} {v:7.2f} s  {100 * v / total:5.1f} %")
    print(f"  {'record+report':<14} {rest:7.2f} s  {100 * rest / total:5.1f} %")
    m = rec["measurement"]
    print(f"period {m['period_s']:.5f} s, zeta {m['damping_ratio']:.5f}, "
          f"beta {rec['parameters']['beta']['value']:.4g} s (alpha fixed: one length)")


def lms(plot: Path | None = REPO / "docs" / "img" / "lms_backbone.png") -> None:
    from matcal.fit.trace import analyse_trace, read_trace

    tr = read_trace(REAL / "lms_decay.csv")
    t0 = time.perf_counter()
    an = analyse_trace(tr.t_s, tr.x, band=(143.9, 163.9), kind=tr.kind)
    dt = time.perf_counter() - t0
    ref = json.loads((REAL / "lms_pff_results.json").read_text())["pff"]
    A, F, Z = (np.asarray(ref[k]) for k in ("Amp", "Freq", "Damp"))
    o = np.argsort(A)
    print(f"analyse_trace on {tr.t_s.size} samples: {dt:.2f} s; global fit f_d "
          f"{an.frequency_hz:.3f} Hz, zeta {an.damping_ratio:.5f}")
    print("| amplitude | f PFF (Hz) | f matcal (Hz) | diff | zeta PFF | zeta matcal | diff |")
    print("|---|---|---|---|---|---|---|")
    for amp in (100.0, 40.0, 12.0):
        fr, zr = np.interp(amp, A[o], F[o]), np.interp(amp, A[o], Z[o])
        f, z = an.backbone.at(amp)
        print(f"| {amp:g} | {fr:.3f} | {f:.3f} | {100 * (f / fr - 1):+.3f} % | {zr:.5f} | "
              f"{z:.5f} | {100 * (z / zr - 1):+.1f} % |")
    dep = an.amplitude_dependence
    print(f"amplitude dependence: slope {dep.slope:.3g} +- {dep.slope_stderr:.2g} per unit, "
          f"p = {dep.p_value:.2g}, relative change {100 * dep.relative_change:.0f} % over "
          f"{dep.n_cycles} cycles -> amplitude_dependent = {dep.amplitude_dependent}")
    if plot is not None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(1, 2, figsize=(8, 3.2), dpi=90)
        bb = an.backbone
        ax[0].plot(A, F, "-", color="0.3", label="PFF (Jin et al. 2020)")
        ax[0].plot(bb.amplitude, bb.frequency_hz, ".", ms=2, color="C0", label="matcal")
        ax[1].plot(A, Z, "-", color="0.3")
        ax[1].plot(bb.amplitude, bb.damping_ratio, ".", ms=2, color="C0")
        for a in ax:
            a.set_xscale("log")
            a.set_xlabel("amplitude (signal unit)")
            a.grid(alpha=0.3)
        ax[0].set_ylabel("frequency (Hz)")
        ax[1].set_ylabel("damping ratio")
        ax[1].set_ylim(0, 0.005)
        ax[0].legend(fontsize=8)
        fig.tight_layout()
        plot.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(plot)
        plt.close(fig)
        print(f"wrote {plot}")


def filter_free(windows=((0.2, 0.32), (0.55, 0.67), (1.19, 1.31))) -> None:
    """Independent check without any band-pass: eight damped sinusoids fitted to the
    raw LMS signal in short windows (variable projection), vs the matcal backbone."""
    from matcal.fit.result import Parameter, least_squares_fit
    from matcal.fit.trace import analyse_trace, read_trace

    tr = read_trace(REAL / "lms_decay.csv")
    an = analyse_trace(tr.t_s, tr.x, band=(143.9, 163.9), kind=tr.kind)
    from scipy.signal import find_peaks
    print("| window (s) | amplitude | f raw fit (Hz) | f matcal | zeta raw fit | zeta matcal |")
    print("|---|---|---|---|---|---|")
    for lo, hi in windows:
        w = (tr.t_s >= lo) & (tr.t_s < hi)
        x, tau = tr.x[w], tr.t_s[w] - tr.t_s[w].mean()
        n = 16 * x.size                      # start: the 8 largest peaks of this window
        spec = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(x.size), n))
        fgrid = np.fft.rfftfreq(n, (tr.t_s[-1] - tr.t_s[0]) / (tr.t_s.size - 1))
        pk, _ = find_peaks(spec, distance=int(30 / fgrid[1]))
        freqs = sorted(fgrid[pk[np.argsort(spec[pk])[::-1][:8]]])

        def basis(p):
            cols = [np.ones_like(tau)]
            for k in range(len(freqs)):
                e = np.exp(-p[2 * k + 1] * 2 * np.pi * p[2 * k] * tau)
                cols += [e * np.cos(2 * np.pi * p[2 * k] * tau),
                         e * np.sin(2 * np.pi * p[2 * k] * tau)]
            return np.column_stack(cols)

        def resid(p):
            B = basis(p)
            return B @ np.linalg.lstsq(B, x, rcond=None)[0] - x

        params = []
        for k, f in enumerate(freqs):
            params += [Parameter(f"f{k}", f, min=f - 15, max=f + 15),
                       Parameter(f"z{k}", 0.003, min=-0.05, max=0.2)]
        res = least_squares_fit(resid, params, raise_on_failure=False)
        c = np.linalg.lstsq(basis([res.value(p.name) for p in params]), x, rcond=None)[0]
        k = int(np.argmin([abs(res.value(f"f{i}") - 151.0) for i in range(len(freqs))]))
        amp = math.hypot(c[1 + 2 * k], c[2 + 2 * k])
        f, z = an.backbone.at(amp)
        print(f"| {lo}-{hi} | {amp:.1f} | {res.value(f'f{k}'):.3f} | {float(f):.3f} | "
              f"{res.value(f'z{k}'):.5f} | {float(z):.5f} |")


def thesis() -> None:
    from matcal.fit.damping import ModalPoint, fit_material_damping
    from matcal.solid import StripModel, modal_analysis
    from matcal.solid.damping import KelvinVoigt, Rayleigh, modal_damping_ratio
    from matcal.specimen import load_specimen

    E, T, zeta = 1.0e6, 0.425, 0.013809
    rows = {}
    for name, path in (("95", SPEC95), ("85", SPEC85)):
        model = StripModel.from_specimen(load_specimen(path))
        pre = modal_analysis(model, E, n_modes=1, prestress=True)
        bend = modal_analysis(model, E, n_modes=1, prestress=False)
        rows[name] = (pre, bend)
        print(f"{name} mm: prestressed T = {pre.periods_s[0]:.4f} s (material share "
              f"{pre.material_share[0]:.3f}), bending-only T = {bend.periods_s[0]:.4f} s")
    from scipy.optimize import brentq
    m95 = StripModel.from_specimen(load_specimen(SPEC95))
    E_T = brentq(lambda e: modal_analysis(m95, e, n_modes=1).periods_s[0] - T, 0.5e6, 1.2e6,
                 xtol=1e3)
    print(f"E that gives the measured T = {T} s (95 mm, prestressed): {E_T:.4g} Pa")
    pre = rows["95"][0]
    w = 2 * math.pi / T / math.sqrt(1 - zeta ** 2)
    s = float(pre.material_share[0])
    pt = ModalPoint("thesis 95 mm", 95.0, zeta, 1e-5, w, float(pre.omega[0]), s)
    for single in ("beta", "alpha"):
        r = fit_material_damping([None], None, E, "rayleigh", points=[pt], single=single)
        print(f"measured zeta {zeta} at T = {T} s -> {single} alone = {r.value(single):.4g}")
    kv = fit_material_damping([None], None, E, "kelvin-voigt", points=[pt])
    print(f"Kelvin-Voigt tau = {kv.value('tau'):.4g} s (material share {s:.3f}); "
          f"with s = 1 (bending-only view) tau = {2 * zeta / w:.4g} s")
    thesis_pair = Rayleigh(0.2, 0.001)
    print(f"thesis pair alpha 0.2, beta 0.001: their formula zeta = "
          f"{0.2 / (2 * w) + 0.001 * w / 2:.5f}; ours (share {s:.3f}) zeta = "
          f"{float(modal_damping_ratio(thesis_pair, w, s)):.5f}")
    print(f"thesis tau 0.0064 s under ours: zeta = "
          f"{float(modal_damping_ratio(KelvinVoigt(0.0064), w, s)):.5f}; with s = 1: "
          f"{float(modal_damping_ratio(KelvinVoigt(0.0064), w, 1.0)):.5f}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lms", action="store_true")
    ap.add_argument("--thesis", action="store_true")
    ap.add_argument("--filter-free", action="store_true",
                    help="with --lms: independent raw-signal fits in three windows")
    ap.add_argument("--duration", type=float, default=8.0)
    a = ap.parse_args()
    if a.lms:
        lms()
        if a.filter_free:
            filter_free()
    elif a.thesis:
        thesis()
    else:
        end_to_end(a.duration)
