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


def box_mesh(r, z, solids: dict):
    """Structured triangles on the grid ``r`` x ``z`` (m) with solid boxes.

    ``solids`` maps a subdomain name to (r0, r1, z0, z1), m; the other elements
    are ``fluid``. Boundaries: axis (r = 0), wall (r = r[-1]), bottom, top.
    """
    import numpy as np
    from skfem import MeshTri

    from matcal.fsi.meshing import TaggedMesh

    m = MeshTri.init_tensor(np.asarray(r, float), np.asarray(z, float))
    c = m.p[:, m.t].mean(axis=1)
    sub, used = {}, np.zeros(m.nelements, bool)
    for name, (r0, r1, z0, z1) in solids.items():
        inside = (c[0] > r0) & (c[0] < r1) & (c[1] > z0) & (c[1] < z1)
        sub[name], used = np.flatnonzero(inside), used | inside
    sub["fluid"] = np.flatnonzero(~used)
    m = m.with_subdomains(sub).with_boundaries({
        "axis": lambda x: np.isclose(x[0], r[0]), "wall": lambda x: np.isclose(x[0], r[-1]),
        "bottom": lambda x: np.isclose(x[1], z[0]), "top": lambda x: np.isclose(x[1], z[-1])})
    return TaggedMesh(m)


def write_decay_trace(path, zeta: float = 0.02, f_hz: float = 2.4, duration_s: float = 4.0,
                      fs_hz: float = 200.0, amplitude_mm: float = 10.0, seed: int = 0):
    """A CSV tip trace ``t_s,x_mm`` of a free decay with known damping ratio (mm, s)."""
    import numpy as np

    t = np.arange(0.0, duration_s, 1.0 / fs_hz)
    w = 2 * np.pi * f_hz
    x = amplitude_mm * np.exp(-zeta * w * t) * np.cos(w * np.sqrt(1 - zeta ** 2) * t)
    x = x + np.random.default_rng(seed).normal(0.0, 0.01, t.size)
    Path(path).write_text("t_s,x_mm\n" + "\n".join(f"{a:.6f},{b:.6f}" for a, b in zip(t, x)))
    return Path(path)
