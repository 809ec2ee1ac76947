"""Injected effects of the contract's vocabulary, as ``NAME=VALUE``.

Each effect lives in one place of a synthetic experiment:

=================== ======= ======== ==============================================
name                unit    lives in what the synthesiser does
=================== ======= ======== ==============================================
parallax            1       image    strip/clamp plane moved in front of the paper so
                                     strip lengths appear scaled by VALUE (>= 1)
gravity_tilt        deg     image    paper turned by VALUE relative to true vertical
air_drag            1/mm    motion   modal term ``c_d |q'| q'`` (q: tip mm)
coulomb_friction    mm/s^2  motion   modal term ``mu sign(q')``
second_mode         1       motion   initial mode-2 amplitude / mode-1 amplitude
creep               1/s     motion   sag video: compliance grows as ``1 + VALUE t``
initial_curvature   1/mm    shape    recorded only: pass the deformed centerline
clamp_rotation      deg     shape    recorded only: pass the deformed centerline
=================== ======= ======== ==============================================

The table is the effect registry's synth hooks
(:mod:`matcal.diagnose.registry`). ``gravity_prestress`` is part of the physics of every hanging strip, not
something to inject; asking for it is an error.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Iterable, Mapping

import numpy as np

from ..errors import InputError

__all__ = ["EffectInfo", "EFFECTS", "parse_effects", "effects_of_kind", "apply_creep",
           "effects_to_truth", "sag_centerline", "creep_centerlines"]


@dataclass(frozen=True)
class EffectInfo:
    """Unit, where the effect lives, allowed range, one-line meaning."""

    unit: str
    kind: str           # "image" | "motion" | "shape"
    lo: float
    hi: float
    meaning: str


def _from_registry() -> dict:
    from ..diagnose.registry import REGISTRY
    return {n: EffectInfo(e.synth_unit, e.synth, e.synth_range[0], e.synth_range[1],
                          e.synth_meaning) for n, e in REGISTRY.items() if e.synth}


#: injectable effects (the registry's synth hooks): unit, where it lives, range, meaning.
EFFECTS: dict[str, EffectInfo] = _from_registry()

_NUM = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S*)\s*$")


def _allowed() -> str:
    return ", ".join(EFFECTS)


def _parse_value(name: str, raw) -> float:
    info = EFFECTS[name]
    if isinstance(raw, bool):
        raise InputError(f"effect {name}: value must be a number, got {raw!r}")
    if isinstance(raw, (int, float)):
        val, unit = float(raw), ""
    else:
        m = _NUM.match(str(raw))
        if not m:
            raise InputError(f"effect {name}: cannot read value {raw!r} (a number, "
                             f"optionally followed by its unit {info.unit})")
        val, unit = float(m.group(1)), m.group(2)
        if unit.startswith("/"):            # "0.01/s" reads as 0.01 in 1/s
            unit = "1" + unit
    if unit and unit != info.unit:
        raise InputError(f"effect {name}: unit must be {info.unit}, got {unit!r}")
    if not math.isfinite(val) or not (info.lo <= val <= info.hi):
        raise InputError(f"effect {name}={val:g} out of range [{info.lo:g}, {info.hi:g}] {info.unit}")
    return val


def parse_effects(effects: Iterable[str] | Mapping | None) -> dict[str, float]:
    """Validate effects given as ``["NAME=VALUE", ...]`` or ``{NAME: VALUE}``.

    Values are numbers in the effect's unit (an explicit unit suffix, e.g.
    ``gravity_tilt=0.5deg``, must match it).

    Returns
    -------
    dict name -> float

    Raises
    ------
    InputError
        Unknown name (the message lists the allowed ones), bad value, bad unit,
        value out of range, or the same effect twice.
    """
    if effects is None:
        return {}
    items = list(effects.items()) if isinstance(effects, Mapping) else []
    if not isinstance(effects, Mapping):
        for e in effects:
            if not isinstance(e, str) or "=" not in e:
                raise InputError(f"effect must be NAME=VALUE, got {e!r}")
            k, v = e.split("=", 1)
            items.append((k.strip(), v.strip()))
    out: dict[str, float] = {}
    for name, raw in items:
        if name == "gravity_prestress":
            raise InputError("effect gravity_prestress is always in the physics of a hanging "
                             "strip and cannot be injected")
        if name not in EFFECTS:
            raise InputError(f"unknown effect {name!r} (allowed: {_allowed()})")
        if name in out:
            raise InputError(f"effect {name} given twice")
        out[name] = _parse_value(name, raw)
    return out


def effects_of_kind(effects: Mapping[str, float], kind: str) -> dict[str, float]:
    """The subset of (parsed) effects living in ``kind`` ("image", "motion", "shape")."""
    return {k: v for k, v in effects.items() if EFFECTS[k].kind == kind}


def effects_to_truth(effects: Mapping[str, float]) -> list[dict]:
    """Truth-file entries ``{"name", "value", "unit", "kind"}``."""
    return [{"name": k, "value": float(v), "unit": EFFECTS[k].unit, "kind": EFFECTS[k].kind}
            for k, v in effects.items()]


def apply_creep(centerline_mm: np.ndarray, factor: float) -> np.ndarray:
    """Grow a sag shape by ``factor`` while keeping its arc length.

    The tangent angle ``theta(s)`` of each segment (relative to the clamp
    axis, the first segment's direction) is multiplied by ``factor`` and the
    curve re-integrated from the clamp edge. This mimics a slowly softening
    modulus; the exact creep shape comes from the solid model with E(t).

    Parameters
    ----------
    centerline_mm : (n, 2) ndarray, lab frame mm (starting at the clamp edge)
    factor : float (1 = unchanged)

    Returns
    -------
    (n, 2) ndarray, mm
    """
    c = np.asarray(centerline_mm, float)
    d = np.diff(c, axis=0)
    ds = np.hypot(d[:, 0], d[:, 1])
    theta = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    theta = factor * theta
    steps = ds[:, None] * np.column_stack([np.cos(theta), np.sin(theta)])
    return np.vstack([c[:1], c[:1] + np.cumsum(steps, axis=0)])


# ---------------------------------------------------------------- shapes from the solid
def _rotate(xy, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.asarray(xy) @ np.array([[c, s], [-s, c]])


def _sag_model(spec, effects):
    from ..solid import StripModel

    kappa0 = effects.get("initial_curvature", 0.0) * 1e3          # 1/mm -> 1/m
    return StripModel.from_specimen(spec, kappa0_per_m=kappa0), np.deg2rad(
        effects.get("clamp_rotation", 0.0))


def sag_centerline(spec, E: float, effects=None, warm=None):
    """Static sag mid-line from matcal.solid with the shape effects applied.

    ``initial_curvature`` (1/mm) is the solid's stress-free curvature;
    ``clamp_rotation`` (deg) turns the clamp: solved as gravity turned by
    -angle in the clamp's frame, then rotated by +angle (exact for a rigid
    clamp held at that angle).

    Returns
    -------
    centerline_mm : (n, 2) ndarray, lab frame mm
    static : StaticResult (for warm starts)
    """
    from ..solid import solve_static

    eff = parse_effects(effects)
    model, rot = _sag_model(spec, eff)
    st = solve_static(model, E, gravity_angle_rad=-rot, warm=warm)
    return _rotate(st.centerline_mm, rot), st


def creep_centerlines(spec, E: float, rate_per_s: float, t_s, effects=None,
                      max_solves: int = 16) -> np.ndarray:
    """Sag mid-lines of a creeping strip: compliance grows as ``1 + rate t``.

    The solid is solved at E/(1 + rate t) at up to ``max_solves`` instants
    spanning ``t_s`` (warm-started), shapes linear in time between them.

    Returns
    -------
    (nt, n, 2) ndarray, lab frame mm
    """
    from ..solid import solve_static

    t = np.atleast_1d(np.asarray(t_s, float))
    eff = parse_effects(effects)
    eff.pop("creep", None)
    model, rot = _sag_model(spec, eff)
    knots = np.linspace(t[0], t[-1], min(len(t), max_solves))
    shapes, st = [], None
    for tk in knots:
        st = solve_static(model, E / (1.0 + rate_per_s * tk), gravity_angle_rad=-rot, warm=st)
        shapes.append(_rotate(st.centerline_mm, rot))
    shapes = np.asarray(shapes)
    if len(knots) == 1:
        return np.repeat(shapes, len(t), axis=0)
    flat = shapes.reshape(len(knots), -1)
    out = np.stack([np.interp(t, knots, flat[:, j]) for j in range(flat.shape[1])], axis=1)
    return out.reshape((len(t),) + shapes.shape[1:])
