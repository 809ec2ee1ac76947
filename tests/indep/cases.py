"""Randomised cases: look + specimen + modulus + effect (+ damping for decays), all from one rng."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .effects import EFFECTS, Effect, random_effect
from .looks import Look, random_look
from .specimens import random_modulus, random_specimen

__all__ = ["Case", "random_case"]


@dataclass(frozen=True)
class Case:
    """One scene to render: ``test`` sag/decay, ``video`` (sag), decay damping and release."""

    test: str
    spec: dict
    E: float
    look: Look
    effect: Effect | None
    seed: int
    video: bool = False
    zeta: float | None = None
    release_mm: float | None = None

    def to_dict(self) -> dict:
        return {"test": self.test, "spec": self.spec, "E": self.E, "look": self.look.to_dict(),
                "effect": self.effect.to_dict() if self.effect else None, "seed": self.seed,
                "video": self.video, "zeta": self.zeta, "release_mm": self.release_mm}


def random_case(rng: np.random.Generator, effect: str | None, test: str | None = None,
                **look_kw) -> Case:
    """A random case with ``effect`` (None: clean; its test is then ``test``)."""
    test = EFFECTS[effect][1] if effect is not None else (test or "sag")
    video = test == "decay" or effect == "creep"
    look = random_look(rng, video=video, **look_kw)
    material = "Ecoflex 30" if look.strip == "white_translucent" else "Mold Star 30"
    E = random_modulus(rng, material)
    spec = random_specimen(rng, test, material, E)
    eff = random_effect(rng, effect) if effect is not None else None
    zeta = float(rng.uniform(0.005, 0.03)) if test == "decay" else None
    release = float(rng.uniform(0.06, 0.10) * (spec["geometry"]["length_mm"]
                                               - spec["geometry"]["clamp_mm"])) \
        if test == "decay" else None
    return Case(test, spec, E, look, eff, int(rng.integers(2 ** 31)), video, zeta, release)
