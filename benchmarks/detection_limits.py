"""Detection limits of the diagnosis, computed from the fit's own Jacobian (linearised).

    python benchmarks/detection_limits.py            # markdown table for docs/closing-the-loop.md

Per effect: the smallest size the loop can name in one sag photo or one decay
(decisive: dBIC < -10 and z > 3; material: the fitted parameter moves by more
than its ci95 or the explained RMS exceeds the noise), the bias of E (zeta) at
that size when it is left unnamed, and the size at which the unnamed bias
reaches 3 % in E (5 % in zeta). See matcal.diagnose.limits. Asserts nothing
(tests/test_diagnose_limits.py checks the limits against the loop itself).
"""
from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAG_SPECIMENS = (("moldstar30_sag.toml", 1.0e6), ("ecoflex30_sag.toml", 7.0e4))


def _fmt(v: float) -> str:
    return "inf" if v == float("inf") else f"{v:.3g}"


def main() -> None:
    from matcal.diagnose.limits import decay_limits, sag_limits
    from matcal.specimen import load_specimen
    print("| set-up | effect | unit | decisive from | material from | named from | "
          "bias at named limit | unnamed bias reaches target at | blind range |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, E in SAG_SPECIMENS:
        spec = load_specimen(ROOT / "data" / "specimens" / name)
        for ew in (0.1, 1.0):
            label = (f"sag {spec.material.name}, {spec.geometry.free_length_mm:.0f} mm, "
                     f"E {E / 1e6:g} MPa, 0.05 mm, 2 pts/mm, end weight {ew:g}")
            for lim in sag_limits(spec, E, end_weight=ew):
                _row(label, lim, "E")
    label = "decay 2.4 Hz, zeta 0.0138, 11.5 mm, 60 fps, 8 s, 0.05 mm, f2 = 3.92 f1"
    for lim in decay_limits(2.4, 0.0138, 11.5):
        _row(label, lim, "zeta")


def _row(label, lim, main):
    blind = (f"{_fmt(lim.size_at_target)}-{_fmt(lim.named)}" if lim.blind else "none")
    print(f"| {label} | {lim.name} | {lim.unit} | {_fmt(lim.decisive)} | {_fmt(lim.material)} | "
          f"{_fmt(lim.named)} | {main} {100 * lim.bias_at_named:.2g} % | "
          f"{_fmt(lim.size_at_target)} | {blind} |")


if __name__ == "__main__":
    main()
