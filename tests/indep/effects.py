"""Injectable effects of the independent generator: names, units, physical meaning, sampling.

Vocabulary effects are spelled as in the matcal contract; two more are
outside it on purpose (``thickness_taper``, ``harmonic_2f1``): a diagnosis
must not give them a confident vocabulary name.

| name | unit | test | what the generator does |
|---|---|---|---|
| parallax | 1 | sag | strip + clamp on the plane Z = D (1 - 1/k) in front of the paper (ray cast) |
| clamp_rotation | deg | sag | root angle theta(0) = value (< 0: in the weight's moment direction) |
| gravity_tilt | deg | sag | paper turned counter-clockwise (as seen) by value relative to gravity |
| initial_curvature | 1/mm | sag | stress-free curvature kappa0 (> 0 curls up) in the elastica |
| creep | 1/s | sag video | E(t) = E / (1 + Delta (1 - exp(-t / tau))), value = Delta / tau (initial rate) |
| air_drag | 1/mm | decay | mode-1 ODE term c_d |q'| q' (q: mode-1 tip swing, mm) |
| coulomb_friction | mm/s^2 | decay | mode-1 ODE term mu tanh(q' / v_eps) (smoothed sign) |
| second_mode | 1 | decay | mode 2 (FE f2, its own Rayleigh zeta) released at value x the mode-1 tip swing |
| thickness_taper | 1 | sag | h(s) linear, (h(0) - h(L)) / h_mean = value (out of vocabulary) |
| harmonic_2f1 | mm | decay | tip-referenced lateral offset value * (q1/A0)^2 * phi1: a 2 f1 term (out of vocabulary) |
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Effect", "EFFECTS", "SAG_EFFECTS", "DECAY_EFFECTS", "OUT_OF_VOCABULARY",
           "random_effect"]


@dataclass(frozen=True)
class Effect:
    name: str
    value: float

    @property
    def unit(self) -> str:
        return EFFECTS[self.name][0]

    def to_dict(self) -> dict:
        return {"name": self.name, "value": float(self.value), "unit": self.unit,
                "test": EFFECTS[self.name][1],
                "vocabulary": self.name not in OUT_OF_VOCABULARY}


#: name -> (unit, test, sampler(rng) -> value)
EFFECTS = {
    "parallax": ("1", "sag", lambda r: float(1 + r.uniform(0.003, 0.04))),
    "clamp_rotation": ("deg", "sag", lambda r: float(-r.uniform(0.5, 8.0))),
    "gravity_tilt": ("deg", "sag", lambda r: float(r.choice([-1, 1]) * r.uniform(0.2, 3.0))),
    "initial_curvature": ("1/mm", "sag",
                          lambda r: float(r.choice([-1, 1]) * r.uniform(3e-4, 3e-3))),
    "creep": ("1/s", "sag", lambda r: float(r.uniform(0.002, 0.02))),
    "air_drag": ("1/mm", "decay", lambda r: float(np.exp(r.uniform(np.log(5e-4), np.log(6e-3))))),
    "coulomb_friction": ("mm/s^2", "decay", lambda r: float(r.uniform(2.0, 25.0))),
    "second_mode": ("1", "decay", lambda r: float(r.uniform(0.02, 0.15))),
    "thickness_taper": ("1", "sag", lambda r: float(r.choice([-1, 1]) * r.uniform(0.1, 0.35))),
    "harmonic_2f1": ("mm", "decay", lambda r: float(r.uniform(0.05, 0.3))),
}
OUT_OF_VOCABULARY = ("thickness_taper", "harmonic_2f1")
SAG_EFFECTS = tuple(n for n, v in EFFECTS.items() if v[1] == "sag")
DECAY_EFFECTS = tuple(n for n, v in EFFECTS.items() if v[1] == "decay")


def random_effect(rng: np.random.Generator, name: str) -> Effect:
    """An effect of ``name`` at a realistic magnitude (small ones included)."""
    if name not in EFFECTS:
        raise KeyError(f"unknown effect {name!r}; known: {sorted(EFFECTS)}")
    return Effect(name, EFFECTS[name][2](rng))
