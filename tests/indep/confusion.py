"""Confusion matrix of matcal's diagnosis on independent scenes: cases, runner, summary.

``case_list(n, seed)`` draws ``n`` cases per vocabulary effect, ``n`` clean
sag and ``n`` clean decay cases and ``max(2, n // 3)`` of each out-of-vocabulary
effect, each from its own seeded generator (the list does not depend on how
many workers run it). ``run_case`` renders one case, writes its specimen
TOML, runs matcal's pipeline (``indep.pipeline``) and scores the answer;
``summarise`` turns the rows into the matrix and the rates.
"""
from __future__ import annotations

import json
import math
import shutil
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np

from .cases import random_case
from .effects import EFFECTS, OUT_OF_VOCABULARY

__all__ = ["VOCABULARY", "case_list", "run_case", "summarise", "physically_admissible",
           "format_summary"]

VOCABULARY = tuple(n for n in EFFECTS if n not in OUT_OF_VOCABULARY)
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
    t0 = time.perf_counter()
    try:
        spec = load_specimen(write_specimen(c.spec, tmp / "specimen.toml"))
        if c.test == "sag":
            _, truth = render_sag(spec, c.E, c.look, effect=c.effect, seed=c.seed,
                                  path=tmp / "sag", duration_s=CREEP_S if c.video else None,
                                  fps=CREEP_FPS)
            row["render_s"] = time.perf_counter() - t0
            r = fit_sag(truth["media"], spec)
            row.update({"E_before_err": r["E_before"] / c.E - 1 if r["E_before"] else None,
                        "E_after_err": r["E_after"] / c.E - 1})
        else:
            truth = render_decay(spec, c.E, c.look, tmp / "decay", effect=c.effect,
                                 seed=c.seed, zeta=c.zeta, release_mm=c.release_mm,
                                 duration_s=decay_s, fps=DECAY_FPS)
            row["render_s"] = time.perf_counter() - t0
            row["zeta_true"] = truth["zeta"][0]
            row["f1_hz"], row["f2_hz"] = truth["f_hz"]
            r = fit_decay(truth["media"], spec, c.E)
            z = truth["zeta"][0]
            row.update({"zeta_before_err": r["zeta_before"] / z - 1 if r["zeta_before"] else None,
                        "zeta_after_err": r["zeta_after"] / z - 1 if r["zeta_after"] else None,
                        "frames_lost": r["frames_lost"], "frames": r["frames"]})
        row.update({"outcome": outcome(r), "named": [e["name"] for e in r["effects"]],
                    "effects": r["effects"], "ambiguous": r["ambiguous"],
                    "unexplained": r["unexplained"], "rms_before_mm": r["rms_before_mm"],
                    "rms_after_mm": r["rms_after_mm"], "noise_floor_mm": r["noise_floor_mm"],
                    "out_of_range": _out_of_range(r["effects"], row["free_length_mm"]),
                    "error": None})
    except Exception as exc:            # a measurement failure is a result too
        row.update({"outcome": "failed", "named": [], "effects": [], "out_of_range": [],
                    "error": f"{type(exc).__name__}: {exc}".splitlines()[0][:300],
                    "trace": traceback.format_exc(limit=3)[-600:]})
    row["seconds"] = time.perf_counter() - t0
    if not keep_media:
        shutil.rmtree(tmp, ignore_errors=True)
    return row


def _right(row) -> bool:
    inj = row["injected"]
    if row["outcome"] == inj:
        return True
    amb = row.get("ambiguous")
    return bool(amb) and not row["named"] and inj in json.dumps(amb)


def summarise(rows) -> dict:
    """Matrix {injected: {answer: count}}, rates and error statistics."""
    mat: dict = {}
    for r in rows:
        key = r["injected"] if r["injected"] != "clean" else f"clean-{r['test']}"
        mat.setdefault(key, {})
        mat[key][r["outcome"]] = mat[key].get(r["outcome"], 0) + 1
    ok = [r for r in rows if r["outcome"] != "failed"]
    clean = [r for r in ok if r["injected"] == "clean"]
    vocab = [r for r in ok if r["injected"] in VOCABULARY]
    oov = [r for r in ok if r["injected"] in OUT_OF_VOCABULARY]

    def q(vals):
        v = np.abs(np.array([x for x in vals if x is not None and math.isfinite(x)]))
        if not len(v):
            return None
        return {"n": int(len(v)), "median": float(np.median(v)),
                "p90": float(np.percentile(v, 90)), "max": float(v.max())}

    def within(vals, tol):
        v = [abs(x) <= tol for x in vals if x is not None and math.isfinite(x)]
        return (int(sum(v)), len(v))

    out = {"matrix": mat, "n_cases": len(rows), "n_failed": len(rows) - len(ok),
           "failures": _failure_kinds(rows),
           "false_alarms": (sum(bool(r["named"]) for r in clean), len(clean)),
           "false_alarms_high": (sum(_high(r) for r in clean), len(clean)),
           "clean_unexplained": (sum(bool(r["unexplained"]) for r in clean), len(clean)),
           "named_right": (sum(_right(r) for r in vocab), len(vocab)),
           "oov_named": (sum(bool(r["named"]) for r in oov), len(oov)),
           "oov_named_high": (sum(_high(r) for r in oov), len(oov)),
           "wrong_name_high": (sum(_high(r) and not _right(r) for r in vocab), len(vocab)),
           "out_of_range": sum(len(r["out_of_range"]) for r in ok),
           "out_of_range_cases": [(r["id"], r["out_of_range"]) for r in ok if r["out_of_range"]],
           "named_total": sum(len(r["named"]) for r in ok)}
    for part, sel in (("clean", clean), ("all", ok)):
        for k in ("E_before_err", "E_after_err", "zeta_before_err", "zeta_after_err"):
            out[f"{part}_{k}"] = q([r.get(k) for r in sel])
    out["clean_E_after_within_3pct"] = within([r.get("E_after_err") for r in clean
                                               if r["test"] == "sag"], 0.03)
    out["clean_zeta_after_within_5pct"] = within([r.get("zeta_after_err") for r in clean
                                                  if r["test"] == "decay"], 0.05)
    out["effect_E_after_within_3pct"] = within([r.get("E_after_err") for r in vocab
                                                if r["test"] == "sag"], 0.03)
    out["effect_zeta_after_within_5pct"] = within([r.get("zeta_after_err") for r in vocab
                                                   if r["test"] == "decay"], 0.05)
    return out


def _high(row) -> bool:
    """Some effect named with high confidence."""
    return any(e.get("confidence", "high") == "high" for e in row["effects"])


def _failure_kinds(rows) -> dict:
    kinds: dict = {}
    for r in rows:
        if r["outcome"] == "failed":
            msg = r["error"].split(":")[0] + ": " + " ".join(r["error"].split(":", 1)[-1]
                                                              .split()[:6])
            kinds[msg] = kinds.get(msg, 0) + 1
    return kinds


def format_summary(s: dict) -> str:
    """Markdown: the matrix and the headline rates."""
    answers = sorted({a for row in s["matrix"].values() for a in row},
                     key=lambda a: (a in ("ambiguous", "unexplained", "none", "failed"), a))
    lines = ["| injected \\ answer | " + " | ".join(answers) + " |",
             "|---|" + "---|" * len(answers)]
    for inj in sorted(s["matrix"]):
        row = s["matrix"][inj]
        lines.append(f"| {inj} | " + " | ".join(str(row.get(a, "")) for a in answers) + " |")

    def frac(p):
        return f"{p[0]}/{p[1]}" + (f" ({100 * p[0] / p[1]:.0f} %)" if p[1] else "")

    lines += ["", f"cases {s['n_cases']}, measurement failed {s['n_failed']}",
              f"injected vocabulary effects named right (or honestly ambiguous): "
              f"{frac(s['named_right'])}",
              f"false alarms on clean cases (any named effect): {frac(s['false_alarms'])}, "
              f"with high confidence {frac(s['false_alarms_high'])}",
              f"vocabulary cases given a wrong name with high confidence: "
              f"{frac(s['wrong_name_high'])}",
              f"clean cases flagged unexplained structure: {frac(s['clean_unexplained'])}",
              f"out-of-vocabulary cases given a vocabulary name: {frac(s['oov_named'])}, "
              f"with high confidence {frac(s['oov_named_high'])}",
              f"named effects with out-of-range values: {s['out_of_range']} of "
              f"{s['named_total']} named",
              f"clean sag E within 3 % after the loop: {frac(s['clean_E_after_within_3pct'])}",
              f"clean decay zeta within 5 % after the loop: "
              f"{frac(s['clean_zeta_after_within_5pct'])}",
              f"effect sag cases E within 3 % after the loop: "
              f"{frac(s['effect_E_after_within_3pct'])}",
              f"effect decay cases zeta within 5 % after the loop: "
              f"{frac(s['effect_zeta_after_within_5pct'])}"]
    for k in ("E_before_err", "E_after_err", "zeta_before_err", "zeta_after_err"):
        v = s.get(f"all_{k}")
        if v:
            lines.append(f"|{k}| over all measured cases: median {100 * v['median']:.2f} %, "
                         f"90th pct {100 * v['p90']:.2f} %, max {100 * v['max']:.1f} % (n={v['n']})")
    if s["failures"]:
        lines.append("measurement failures: " + "; ".join(f"{k} x{v}"
                                                          for k, v in s["failures"].items()))
    return "\n".join(lines)
