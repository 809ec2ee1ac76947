"""Confusion matrix of matcal's diagnosis on independent scenes: cases, runner, summary.

``case_list(n, seed)`` draws ``n`` cases per vocabulary effect, ``n`` clean
sag and ``n`` clean decay cases and ``max(2, n // 3)`` of each out-of-vocabulary
effect, each from its own seeded generator (the list does not depend on how
many workers run it). ``run_case`` renders one case, writes its specimen
TOML, runs matcal's pipeline (``indep.pipeline``) and records the answer;
``indep.scoring`` gives each row its verdict and turns the rows into the
matrix and the rates (``summarise``, ``format_summary`` re-exported here).
"""
from __future__ import annotations

import math
import shutil
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np

from .cases import random_case
from .effects import EFFECTS, OUT_OF_VOCABULARY
from .scoring import VOCABULARY, format_summary, summarise

__all__ = ["VOCABULARY", "case_list", "pick_cases", "run_case", "summarise", "physically_admissible",
           "format_summary", "look_alike_pairs"]
#: decay and sag-video lengths of the benchmark scenes
DECAY_S, DECAY_FPS, CREEP_S, CREEP_FPS = 5.0, 60.0, 4.0, 15.0


def case_list(n: int, seed: int = 0, oov: int | None = None) -> list:
    """[(case_id, injected, test, seed)]: n per vocabulary effect, n clean sag + n clean decay."""
    oov = max(2, n // 3) if oov is None else oov
    groups = [(e, EFFECTS[e][1], n) for e in VOCABULARY]
    groups += [("clean", "sag", n), ("clean", "decay", n)]
    groups += [(e, EFFECTS[e][1], oov) for e in OUT_OF_VOCABULARY]
    out = []
    for gi, (name, test, count) in enumerate(groups):
        for k in range(count):
            out.append((f"{name}-{test}-{k:03d}", name, test, 1_000_003 * seed + 7919 * gi + k))
    return out


def pick_cases(injected: str, keep, n: int, seed: int = 7, per_effect: int = 30) -> list:
    """The first ``n`` cases of ``case_list(per_effect, seed)`` injecting ``injected`` whose
    drawn case (``random_case`` with the supported looks) satisfies ``keep(case) -> bool``."""
    out = []
    for case in case_list(per_effect, seed=seed):
        cid, inj, test, s = case
        if inj != injected:
            continue
        if keep(random_case(np.random.default_rng(s), inj, test, supported=True)):
            out.append(case)
        if len(out) == n:
            break
    return out


def physically_admissible(name: str, value: float, length_mm: float | None = None) -> bool:
    """This generator's own admissibility of a named effect's value (matcal's units).

    parallax >= 1 (a strip in front of the paper can only be magnified), <= 1.1;
    clamp_rotation <= 0 deg (a sag root gives way downwards, the moment's
    direction, in the lab frame) and > -20 deg; |gravity_tilt| <= 5 deg;
    |initial_curvature| * L <= 1 rad; creep, air_drag, coulomb_friction,
    second_mode >= 0.
    """
    if value is None or not math.isfinite(value):
        return False
    if name == "parallax":
        return 1.0 <= value <= 1.1
    if name == "clamp_rotation":
        return -20.0 < value <= 0.0
    if name == "gravity_tilt":
        return abs(value) <= 5.0
    if name == "initial_curvature":
        return abs(value) * (length_mm or 100.0) <= 1.0
    if name in ("creep", "air_drag", "coulomb_friction", "second_mode"):
        return value >= 0.0
    return True


def _out_of_range(effects, length_mm) -> list:
    bad = []
    for e in effects:
        rng_ = e.get("range")
        v = e.get("value")
        own = physically_admissible(e["name"], v, length_mm)
        lo, hi = (-math.inf, math.inf) if rng_ is None else \
            (-math.inf if rng_[0] is None else rng_[0], math.inf if rng_[1] is None else rng_[1])
        rec = v is None or lo <= v <= hi
        if not (own and rec):
            bad.append({"name": e["name"], "value": v, "range": rng_,
                        "physically_admissible": own, "inside_record_range": rec})
    return bad


def run_case(case, workdir=None, keep_media: bool = False, supported: bool = True,
             decay_s: float = DECAY_S, **look_kw) -> dict:
    """Render one case, run matcal's pipeline on it, score the answer (a flat dict).

    ``look_kw`` fixes look choices (e.g. ``size=(1280, 720)``) for quick subsets.
    """
    from matcal.specimen import load_specimen

    from .pipeline import fit_decay, fit_sag, outcome
    from .render import render_decay, render_sag
    from .specimens import write_specimen

    cid, injected, test, seed = case
    rng = np.random.default_rng(seed)
    c = random_case(rng, None if injected == "clean" else injected, test, supported=supported,
                    **look_kw)
    tmp = Path(tempfile.mkdtemp(prefix=f"{cid}-", dir=workdir))
    row = {"id": cid, "injected": injected, "test": c.test, "seed": seed, "E": c.E,
           "effect_value": c.effect.value if c.effect else None,
           "effect_unit": c.effect.unit if c.effect else None,
           "strip": c.look.strip, "clamp": c.look.clamp, "size": "x".join(map(str, c.look.size)),
           "codec": c.look.codec, "k1": c.look.k1, "roll_deg": c.look.roll_deg,
           "grid_ink": c.look.grid_ink, "material": c.spec["material"]["name"],
           "free_length_mm": c.spec["geometry"]["length_mm"] - c.spec["geometry"]["clamp_mm"]}
    t0, c0 = time.perf_counter(), time.process_time()
    row["stage"] = "render"
    try:
        spec = load_specimen(write_specimen(c.spec, tmp / "specimen.toml"))
        if c.test == "sag":
            _, truth = render_sag(spec, c.E, c.look, effect=c.effect, seed=c.seed,
                                  path=tmp / "sag", duration_s=CREEP_S if c.video else None,
                                  fps=CREEP_FPS)
            row["render_s"], row["stage"] = time.perf_counter() - t0, "matcal"
            row["render_cpu_s"] = time.process_time() - c0
            r = fit_sag(truth["media"], spec)
            row.update({"E_before_err": r["E_before"] / c.E - 1 if r["E_before"] else None,
                        "E_after_err": r["E_after"] / c.E - 1})
        else:
            truth = render_decay(spec, c.E, c.look, tmp / "decay", effect=c.effect,
                                 seed=c.seed, zeta=c.zeta, release_mm=c.release_mm,
                                 duration_s=decay_s, fps=DECAY_FPS)
            row["render_s"], row["stage"] = time.perf_counter() - t0, "matcal"
            row["render_cpu_s"] = time.process_time() - c0
            row["zeta_true"] = truth["zeta"][0]
            row["f1_hz"], row["f2_hz"] = truth["f_hz"]
            r = fit_decay(truth["media"], spec, c.E)
            z = truth["zeta"][0]
            row.update({"zeta_before_err": r["zeta_before"] / z - 1 if r["zeta_before"] else None,
                        "zeta_after_err": r["zeta_after"] / z - 1 if r["zeta_after"] else None,
                        "frames_lost": r["frames_lost"], "frames": r["frames"]})
        row.update({"outcome": outcome(r), "named": [e["name"] for e in r["effects"]],
                    "effects": r["effects"], "ambiguous": r["ambiguous"],
                    "below_noise_floor": r["below_noise_floor"],
                    "record_out_of_range": r["record_out_of_range"],
                    "unexplained": r["unexplained"], "rms_before_mm": r["rms_before_mm"],
                    "rms_after_mm": r["rms_after_mm"], "noise_floor_mm": r["noise_floor_mm"],
                    "out_of_range": _out_of_range(r["effects"], row["free_length_mm"]),
                    "matcal_s": r["seconds"], "error": None, "error_kind": None,
                    "detection_limits": r.get("detection_limits") or {}})
        if r["ambiguous"] and c.test == "sag":
            row["look_alike_pairs"] = look_alike_pairs(spec, c.E)
    except Exception as exc:            # a measurement failure is a result too
        row.update({"outcome": "failed", "named": [], "effects": [], "out_of_range": [],
                    "error": f"{type(exc).__name__}: {exc}".splitlines()[0][:300],
                    "error_kind": type(exc).__name__,
                    "trace": traceback.format_exc(limit=3)[-600:]})
    row["seconds"] = time.perf_counter() - t0
    # CPU seconds of this process and its threads: what the case costs on an idle machine
    row["cpu_s"] = time.process_time() - c0
    if not keep_media:
        shutil.rmtree(tmp, ignore_errors=True)
    return row


def look_alike_pairs(spec, E: float) -> list:
    """Pairs of sag effects one photo of this strip cannot tell apart, by matcal's own
    identifiability matrix (``matcal.fit.identify.look_alikes`` at E, its default noise
    and typical magnitudes; separation below the loop's decisive margin of 10)."""
    from matcal.fit.identify import look_alikes
    return [[a, b] for a, b, _, _ in look_alikes(spec, E).pairs()]
