"""The decay loop on measured data: the backbone effect on the LMS record, the ladisk bar.

    python benchmarks/backbone_real.py           # LMS: loop before/after, parameters,
                                                 #   docs/img/lms_loop_backbone.png
    python benchmarks/backbone_real.py --ladisk  # ladisk bar modes 1-4 vs the authors' LSCF

Figures are printed, never asserted (the asserted checks: tests/test_diagnose_backbone.py,
tests/test_fit_trace.py).
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
REAL = REPO.parent / "shared" / "reference" / "real"


def lms(figure: Path | None = REPO / "docs" / "img" / "lms_loop_backbone.png") -> None:
    from matcal.diagnose import diagnose_decay
    from matcal.fit.trace import analyse_trace, read_trace

    tr = read_trace(REAL / "lms_decay.csv")
    an = analyse_trace(tr.t_s, tr.x, band=(143.9, 163.9), kind=tr.kind, unit=tr.unit)
    t0 = time.perf_counter()
    d = diagnose_decay(an.t_s, an.signal, f0_hz=an.frequency_hz, zeta0=an.damping_ratio,
                       unit=an.unit)
    print(f"diagnosis {time.perf_counter() - t0:.1f} s on {an.t_s.size} samples")
    print(d.summary())
    for tr_ in d.trials:
        if "rms" in tr_:
            print(f"  round {tr_['round']} {tr_['name']:<17} dBIC {tr_['delta_bic']:9.1f} "
                  f"rms {tr_['rms']:.4g} accepted {tr_.get('accepted')}")
    print("before:", {k: f"{v:.6g}" for k, v in d.before.params.items()})
    print("after: ", {k: f"{v:.6g}" for k, v in d.after.params.items()})
    if figure is not None:
        _figure(an, d, figure)


def _model_backbone(p: dict, amp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    u = amp / p["amplitude_mm"]
    f = p["frequency_hz"] * (1 + p["backbone_shift"] * u ** p["backbone_exponent"])
    z = p["damping_ratio"] + p["backbone_damping"] * u ** p["backbone_exponent"]
    return f, z


def _figure(an, d, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bb, p = an.backbone, d.after.params
    a = np.geomspace(bb.amplitude.min(), p["amplitude_mm"], 200)
    f, z = _model_backbone(p, a)
    w = 2 * math.pi * d.before.params["frequency_hz"]
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].semilogx(bb.amplitude, bb.frequency_hz, ".", ms=3, color="0.6", label="measured backbone")
    ax[0].semilogx(a, f, "C0", label="backbone effect (fitted to the trace)")
    ax[0].axhline(d.before.params["frequency_hz"], color="C3", ls="--", label="plain fit")
    ax[0].set_xlabel("amplitude (signal units)")
    ax[0].set_ylabel("frequency (Hz)")
    ax[1].semilogx(bb.amplitude, bb.damping_ratio, ".", ms=3, color="0.6", label="measured backbone")
    ax[1].semilogx(a, z, "C0", label="backbone effect")
    ax[1].axhline(d.before.params["damping_ratio"], color="C3", ls="--", label="plain fit")
    mu = next((t for t in d.trials if t["name"] == "coulomb_friction" and "value" in t), None)
    if mu is not None:      # what Coulomb friction would need: zeta_eq = 2 mu / (pi w^2 A)
        ax[1].semilogx(a, 2 * mu["value"] / (math.pi * w * w * a),
                       "C1:", label="Coulomb friction's zeta_eq (its fitted level)")
    ax[1].set_ylim(0, 0.006)
    ax[1].set_xlabel("amplitude (signal units)")
    ax[1].set_ylabel("damping ratio")
    for x in ax:
        x.legend(fontsize=8)
    fig.suptitle("LMS record, band 143.9-163.9 Hz: the loop's backbone effect")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


LADISK = [((670.0, 720.0), 695.0, "0.0046-0.0047"), ((1850.0, 1950.0), 1897.6, "0.0031"),
          ((2700.0, 2850.0), 2777.3, "0.0024"), ((3600.0, 3750.0), 3671.2, "0.0020")]


def ladisk() -> None:
    from matcal.fit.trace import analyse_trace, read_trace

    for src in (REAL / "ladisk" / "accel_decay.csv", REPO / "data" / "traces" / "ladisk_bar_accel.csv"):
        tr = read_trace(src)
        print(src.name)
        for band, f_ref, z_ref in LADISK:
            an = analyse_trace(tr.t_s, tr.x, band=band)
            print(f"  {band[0]:g}:{band[1]:g} Hz  f_n {an.natural_frequency_hz:9.3f} Hz "
                  f"({100 * (an.natural_frequency_hz / f_ref - 1):+.3f} % of {f_ref})  "
                  f"zeta {an.damping_ratio:.5f} +- {an.damping_ratio_stderr:.1g} (LSCF {z_ref}); "
                  f"backbone A {an.backbone.amplitude.max():.3g}..{an.backbone.amplitude.min():.3g}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ladisk", action="store_true")
    a = ap.parse_args()
    ladisk() if a.ladisk else lms()
