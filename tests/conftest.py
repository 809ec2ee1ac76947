"""Shared builders for the tests."""
from __future__ import annotations

from pathlib import Path

import pytest

from matcal.specimen import Specimen, load_specimen

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "data"
SPECIMENS = DATA / "specimens"


def make_specimen(test: str = "sag", **overrides) -> Specimen:
    """A Mold Star 30-like specimen; ``overrides`` are ``section={key: value}``."""
    base = {
        "name": f"test-{test}",
        "material": {"name": "Mold Star 30", "density_kg_m3": 1120.0, "poisson": 0.49},
        "geometry": {"length_mm": 105.0, "width_mm": 38.0, "thickness_mm": 2.1,
                     "thickness_tol_mm": 0.05,
                     "clamp_mm": 16.7 if test == "sag" else 10.0},
        "setup": {"test": test, "grid_pitch_mm": 1.0,
                  "clamp_side": "left" if test == "sag" else "top"},
    }
    for sec, vals in overrides.items():
        if isinstance(vals, dict):
            base[sec].update(vals)
        else:
            base[sec] = vals
    return Specimen.from_dict(base)


@pytest.fixture
def sag_specimen() -> Specimen:
    return load_specimen(SPECIMENS / "moldstar30_sag.toml")


@pytest.fixture
def decay_specimen() -> Specimen:
    return load_specimen(SPECIMENS / "moldstar30_decay95.toml")


@pytest.fixture
def specimen_factory():
    return make_specimen
