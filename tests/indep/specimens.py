"""Random specimens in the contract's TOML keys (loadable by ``matcal.specimen``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["MATERIALS", "random_specimen", "specimen_toml", "write_specimen", "random_modulus"]

#: name -> (density kg/m^3, Poisson, E range Pa)
MATERIALS = {
    "Mold Star 30": (1120.0, 0.49, (0.6e6, 1.4e6)),
    "Ecoflex 30": (1070.0, 0.49, (50e3, 100e3)),
}


def random_modulus(rng, material: str) -> float:
    lo, hi = MATERIALS[material][2]
    return float(rng.uniform(lo, hi))


def random_specimen(rng, test: str, material: str, E: float) -> dict:
    """A specimen dict (contract keys); the sag overhang gives a heavy-elastica
    number w L^3 / D between 3 and 18, the decay a free length of 75-105 mm
    (Mold Star) or 50-75 mm (Ecoflex)."""
    rho, nu, _ = MATERIALS[material]
    h = float(rng.uniform(1.6, 3.0))
    width = float(rng.uniform(max(5.2 * h, 15.0), 40.0))
    clamp = float(rng.uniform(10.0, 22.0))
    if test == "sag":
        D = E * (h * 1e-3) ** 3 / (12 * (1 - nu * nu))
        w = rho * 9.81 * h * 1e-3
        L = 1e3 * (float(rng.uniform(3.0, 18.0)) * D / w) ** (1 / 3)
        L = float(np.clip(L, 20.0, 110.0))
        side = ["left", "right"][int(rng.integers(2))]
    else:
        L = float(rng.uniform(75.0, 105.0) if material == "Mold Star 30"
                  else rng.uniform(50.0, 75.0))
        side = "top"
    r = lambda v: round(v, 2)  # noqa: E731
    return {"name": f"indep-{material.split()[0].lower()}-{test}",
            "material": {"name": material, "density_kg_m3": rho, "poisson": nu},
            "geometry": {"length_mm": r(L + clamp), "width_mm": r(width), "thickness_mm": r(h),
                         "thickness_tol_mm": 0.05, "clamp_mm": r(clamp)},
            "setup": {"test": test, "grid_pitch_mm": 1.0, "clamp_side": side}}


def specimen_toml(d: dict) -> str:
    """TOML text of a specimen dict (flat sections of numbers and strings)."""
    def val(v):
        return f'"{v}"' if isinstance(v, str) else repr(float(v))
    lines = [f"name = {val(d['name'])}"]
    for sec in ("material", "geometry", "setup"):
        lines.append(f"[{sec}]")
        lines += [f"{k} = {val(v)}" for k, v in d[sec].items()]
    return "\n".join(lines) + "\n"


def write_specimen(d: dict, path) -> Path:
    p = Path(path)
    p.write_text(specimen_toml(d))
    return p
