"""Periodic state of a Turek-Hron FSI2/FSI3 run, from its progress log.

``python benchmarks/fsi.py fsi3 ... 2> LOG`` prints one line per time step
(time, tip displacement of point A in mm, drag and lift in N/m). FSI2/FSI3
take hours here, so the analysis is kept separate from the run: it reads
the log, takes the last ``--window`` seconds, and reports for each quantity
the Turek & Hron (2006) figures — mean = (max + min)/2 and
amplitude = (max - min)/2 of every oscillation period in the window
(averaged over the periods, with their spread), and the frequency (from the
mean-crossing times, cross-checked by the zero-padded spectrum peak) — next
to the published values.

    python benchmarks/fsi_periodic.py LOG --case FSI3 [--window 1.5] [--t-end T] [--periods] [--plot PNG]

``--t-end`` analyses the window ending at T instead of the end of the log;
``--periods`` lists the amplitude of every period (a continuation's drift);
``--plot`` draws tip displacement, drag and lift over the whole log (both
force evaluations when logged) with the window and the reference band
mean +- amplitude.
"""
from __future__ import annotations

import argparse
import re

import numpy as np

LINE = re.compile(r"t=\s*([-\d.]+) s.*?A=\(([-+\d.eE]+), ([-+\d.eE]+)\) mm\s+drag=([-+\d.eE]+) lift=([-+\d.eE]+)"
                  r"(?:\s+surface drag=([-+\d.eE]+) lift=([-+\d.eE]+))?")


def read_log(path: str) -> dict:
    """Columns t (s), ux, uy (m), drag, lift (N/m) of a progress log (+ drag_surface, lift_surface
    when logged). A run resumed from a checkpoint appends to the log: steps logged again after
    a restart replace the earlier ones."""
    rows = []
    for m in map(LINE.search, open(path)):
        if not m:
            continue
        r = tuple(np.nan if g is None else float(g) for g in m.groups())
        while rows and rows[-1][0] >= r[0] - 1e-9:
            rows.pop()
        rows.append(r)
    if not rows:
        raise SystemExit(f"{path}: no progress lines found")
    a = np.array(rows)
    d = dict(t=a[:, 0], ux=a[:, 1] * 1e-3, uy=a[:, 2] * 1e-3, drag=a[:, 3], lift=a[:, 4])
    if not np.isnan(a[:, 5:]).any():
        d["drag_surface"], d["lift_surface"] = a[:, 5], a[:, 6]
    return d


def crossing_times(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Upward crossings of the window mean, linearly interpolated, s."""
    y = x - 0.5 * (x.max() + x.min())
    k = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    return t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])


def periodic_figures(t: np.ndarray, x: np.ndarray) -> dict:
    """Mean, amplitude (per period, averaged) and frequency of an oscillating signal.

    Returns
    -------
    dict with mean, amp, amp_spread (max - min of the per-period amplitudes),
    f_cross (Hz, from crossings), f_fft (Hz, spectrum peak), periods (count).
    """
    tc = crossing_times(t, x)
    if len(tc) < 3:
        raise SystemExit("fewer than two full periods in the window: lengthen --window or the run")
    means, amps = [], []
    for a, b in zip(tc[:-1], tc[1:]):
        s = (t >= a) & (t < b)
        means.append(0.5 * (x[s].max() + x[s].min()))
        amps.append(0.5 * (x[s].max() - x[s].min()))
    f_cross = (len(tc) - 1) / (tc[-1] - tc[0])
    dt = float(np.median(np.diff(t)))
    pad = 16 * len(x)
    spec = np.abs(np.fft.rfft(x - x.mean(), pad))
    freqs = np.fft.rfftfreq(pad, dt)
    k = int(np.argmax(spec[1:]) + 1)
    return dict(mean=float(np.mean(means)), amp=float(np.mean(amps)), amp_spread=float(np.ptp(amps)),
                f_cross=float(f_cross), f_fft=float(freqs[k]), periods=len(tc) - 1,
                starts=tc[:-1], amps=np.array(amps))


def main(argv=None):
    from matcal.fsi.cases.turek_hron import REFERENCE

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("log")
    p.add_argument("--case", default="FSI3", choices=["FSI2", "FSI3"])
    p.add_argument("--window", type=float, default=1.5, help="analyse the last WINDOW seconds")
    p.add_argument("--t-end", type=float, default=None, help="end of the window (default: end of the log)")
    p.add_argument("--periods", action="store_true", help="also list every period's start and amplitude")
    p.add_argument("--plot", default=None, help="figure of the traces (PNG)")
    p.add_argument("--plot-from", type=float, default=0.0, help="start of the plotted time range, s")
    a = p.parse_args(argv)
    d = read_log(a.log)
    t_end = d["t"][-1] if a.t_end is None else min(a.t_end, d["t"][-1])
    s = (d["t"] >= t_end - a.window) & (d["t"] <= t_end + 1e-9)
    if a.plot:
        keep = d["t"] >= a.plot_from
        _plot({k: v[keep] for k, v in d.items()}, a.case, (t_end - a.window, t_end), a.plot)
    print(f"{a.case} log {a.log}: {len(d['t'])} steps to t = {t_end:.3f} s; window {t_end - a.window:.3f}-{t_end:.3f} s")
    ref = REFERENCE[a.case]
    for k in ("ux", "uy", "drag", "lift", "drag_surface", "lift_surface"):
        if k.split("_")[0] not in ref or k not in d:
            continue
        m0, a0, f0 = ref[k.split("_")[0]]
        r = periodic_figures(d["t"][s], d[k][s])
        print(f"  {k:12s} mean {r['mean']:+.4e} amp {r['amp']:.4e} (spread {r['amp_spread']:.1e} over "
              f"{r['periods']} periods) f {r['f_cross']:.3f} Hz (spectrum {r['f_fft']:.2f}) | reference "
              f"{m0:+.4e} +- {a0:.4e} at {f0} Hz | amplitude {(r['amp'] / a0 - 1) * 100:+.1f} %, "
              f"frequency {(r['f_cross'] / f0 - 1) * 100:+.1f} %")
        if a.periods:
            print("    per period (start s: amplitude error %): " + ", ".join(
                f"{s0:.3f}: {(x / a0 - 1) * 100:+.1f}" for s0, x in zip(r["starts"], r["amps"])))


def _plot(d: dict, case: str, window: tuple, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from matcal.fsi.cases.turek_hron import REFERENCE

    ref = REFERENCE[case]
    keys = [k for k in ("ux", "uy", "drag", "lift") if k in ref]
    fig, axs = plt.subplots(len(keys), 1, figsize=(10, 2.2 * len(keys)), sharex=True)
    for ax, k in zip(np.atleast_1d(axs), keys):
        scale, unit = (1e3, "mm") if k in ("ux", "uy") else (1.0, "N/m")
        ax.plot(d["t"], d[k] * scale, lw=0.8, label="volume-integral reaction" if k in ("drag", "lift") else None)
        if k + "_surface" in d:
            ax.plot(d["t"], d[k + "_surface"] * scale, lw=0.8, ls="--", label="surface integral σn")
        m0, a0, _ = ref[k]
        for y in (m0 - a0, m0 + a0):
            ax.axhline(y * scale, color="k", lw=0.6, ls=":")
        ax.axvspan(*window, color="0.9", zorder=0)
        ax.set_ylabel(f"{k} ({unit})")
        if k in ("drag", "lift"):
            ax.legend(fontsize=7, loc="lower left")
    np.atleast_1d(axs)[-1].set_xlabel("t (s)")
    fig.suptitle(f"Turek-Hron {case}: dotted = reference mean ± amplitude; grey = analysis window", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
