"""fit -> residual -> extend -> refit: the greedy effect search.

Algorithm (:func:`run_loop`)::

    current = problem.fit(())                      # the plain model
    repeat up to max_effects times:
        rank the candidates by a score test (one linearised Gauss-Newton step
        with the effect added at its null value: predicted dBIC, no refit);
        refit the best MAX_REFITS whose predicted dBIC < threshold;
        each refit is judged by the naming rules:
          (a) decisive: dBIC < threshold (with the residual's own variance and
              with the variance fixed at the noise floor), z > z_min, and a
              separable parameter (|correlation| < 0.98 with every other);
          (b) admissible: its value inside the registry's physical range for
              this set-up (matcal.diagnose.registry);
          (c) material: it moves a main parameter (E; damping ratio,
              frequency) by more than its ci95 half-width, or the residual it
              explains, sqrt(rms0^2 - rms1^2), exceeds the noise floor; and a
              decay effect that claims a change of frequency with amplitude
              (backbone) shows it in the cycle-by-cycle frequency of the
              measured backbone (matcal.diagnose.checks);
        the decisive refits are compared with each other by BIC on one count of
        effective points (the smallest of theirs);
        verdict of the round, among the decisive and material refits:
          best needs an impossible value (no admissible one within
              AMBIGUITY_DBIC of it)  -> out_of_range, unexplained, stop;
          an admissible rival within AMBIGUITY_DBIC -> ambiguous (both listed
              with the parameter range over them; ``after`` is the better
              fit), stop;
          the best decisive refit immaterial and no material one within
              AMBIGUITY_DBIC of it -> below the noise floor, stop;
          else the best is named, current = its refit
    structure = assess_structure(current residual)  # runs + Ljung-Box vs noise floor

``n_eff`` counts the residual with the effective number of independent
points (lag-1 autocorrelation of the *extended* model's residual, and the
correlation between frames -- frames of a static scene repeat the same
measurement error, :func:`effective_frames`): when an
effect explains the structure its residual is white and ``n_eff = n``; when
it only chases correlated noise ``n_eff`` stays small and so does its
``dBIC``. The threshold ``-10`` is "very strong" evidence on the Kass-Raftery
scale.
"""
from __future__ import annotations

import logging
import math

from ..errors import MatcalError
from .outcome import SIGNAL_UNITS, Diagnosis, EffectFound, _finite  # noqa: F401 (re-exported)
from .stats import Structure, assess_structure, effective_n

__all__ = ["EffectFound", "Diagnosis", "run_loop", "effective_frames", "DBIC_THRESHOLD", "Z_MIN",
           "MAX_EFFECTS", "SIGNAL_UNITS"]

log = logging.getLogger(__name__)

DBIC_THRESHOLD = -10.0
Z_MIN = 3.0
MAX_EFFECTS = 3
#: refits per round (the score test ranks the candidates; the best few are refitted).
MAX_REFITS = 3
#: two decisive, admissible effects whose dBIC differ by less than this are look-alikes:
#: neither is named, the diagnosis lists them under ``ambiguous`` (6 = "strong" on the
#: Kass-Raftery scale).
AMBIGUITY_DBIC = 6.0
#: an effect whose parameter correlates more than this with another is not separable.
MAX_CORRELATION = 0.98


def _floor(trial, min_floor):
    import numpy as np
    from .stats import noise_floor
    r = np.concatenate(trial.segments)
    return max(noise_floor(r, segments=[len(s) for s in trial.segments]), float(min_floor or 0.0))


def _structure(trial, min_floor=0.0) -> Structure:
    import numpy as np
    r = np.concatenate(trial.segments)
    return assess_structure(r, segments=[len(s) for s in trial.segments],
                            floor=_floor(trial, min_floor))


def _neff(segments) -> float:
    """Effective number of independent residual points (lag-1 correlation, frames)."""
    return sum(effective_n(s) for s in segments) * effective_frames(segments) / len(segments)


def _dbic(segments, k, current, rss=None) -> float:
    """dBIC of a model with residual pieces ``segments`` and ``k`` parameters vs ``current``."""
    import numpy as np
    if rss is None:
        rss = float(sum(float(np.dot(s, s)) for s in segments))
    n_eff = _neff(segments)
    return n_eff * math.log(max(rss, 1e-300) / current.rss) + (k - current.k) * math.log(n_eff)


def _dbic_floor(segments, k, current, floor, rss=None) -> float:
    """dBIC with the noise variance fixed at the floor: ``-(RSS0 - RSS1)/floor^2 + dk ln n``.

    The self-variance BIC of :func:`_dbic` can find "significant" structure
    far below what the measurement resolves (a smoothed sub-pixel centerline
    has a tiny scatter); this version asks whether the effect explains more
    than the noise floor (with its resolution bound) could.
    """
    import numpy as np
    if not floor > 0:
        return -math.inf
    if rss is None:
        rss = float(sum(float(np.dot(s, s)) for s in segments))
    frac = effective_frames(segments) / len(segments)
    n_eff = sum(effective_n(s) for s in segments) * frac
    gain = (current.rss - rss) * frac / floor ** 2
    return -gain + (k - current.k) * math.log(n_eff)


def effective_frames(segments) -> float:
    """m / (1 + (m - 1) rho) for m residual pieces with mean inter-piece correlation rho.

    Frames of a static scene repeat the same measurement error; counting them
    as independent would multiply the evidence for any effect that fits that
    error. Pieces are compared on a common relative grid (each is ordered).
    """
    import numpy as np
    m = len(segments)
    if m < 2:
        return float(m)
    n = min(len(s) for s in segments)
    if n < 5:
        return float(m)
    g = np.linspace(0.0, 1.0, n)
    X = np.array([np.interp(g, np.linspace(0.0, 1.0, len(s)), s) for s in segments])
    X = X - X.mean(axis=1, keepdims=True)
    nrm = np.linalg.norm(X, axis=1)
    if np.any(nrm <= 0):
        return float(m)
    C = (X @ X.T) / np.outer(nrm, nrm)
    rho = max(float((C.sum() - m) / (m * (m - 1))), 0.0)
    return m / (1.0 + (m - 1) * rho)


def _matters(problem, current, trial, floor, ev=None, systematic: float = 0.0) -> dict:
    """Does ``trial`` change something that counts? (naming rule c)

    It must move a main fitted parameter (E; damping ratio or frequency) by
    more than that parameter's ci95 half-width in ``current``, or explain a
    residual component above the noise floor: the RMS of what it removes,
    ``sqrt(rms_before^2 - rms_after^2)``, exceeds the floor (``floor``: the
    measurement's noise, estimated on the refit's residual and bounded below
    by its resolution) -- for a problem with ``local_explained_rms`` (a decay
    trace) the RMS over the stretch of the measurement where the effect acts.

    And in either case what it explains must be resolved against the
    measurement's systematic error scale ``systematic`` (residual unit; e.g.
    the tracker's sub-pixel edge bias in mm). The ci95 half-width is
    statistical: a systematic trace error of RMS ``e`` shaped like the
    effect's own residual signature (RMS ``explained``) moves the parameter
    by ``shift * e / explained``, the same way, so a shift is resolved
    against an error of any shape only when ``explained > e``. A problem
    that knows the shapes its systematic error takes (``mimicked_rms``: the
    part of the signature those shapes can form, RMS ``m``) asks
    ``explained^2 > e m`` instead (:mod:`matcal.diagnose.trackerror`).
    """
    before, after = problem.main_parameters(current), problem.main_parameters(trial)
    shifts = {}
    for name, (v0, hw) in before.items():
        v1 = after[name][0]
        shifts[name] = {"before": v0, "after": v1, "ci95_half_width": hw,
                        "shift_over_ci95": abs(v1 - v0) / hw if hw > 0 else math.inf}
    explained = math.sqrt(max(current.rms ** 2 - trial.rms ** 2, 0.0))
    by_params = any(v["shift_over_ci95"] > 1.0 for v in shifts.values())
    # where the effect acts (a decay's second mode: its first cycles), else the whole residual
    local = problem.local_explained_rms(current, trial) if hasattr(
        problem, "local_explained_rms") else explained
    by_residual = bool(floor > 0 and local > floor)
    # only the part of the effect a systematic error of the measurement could take the
    # shape of is held against its scale (a decay trace: the tracker's error shapes,
    # matcal.diagnose.trackerror); without shapes, all of it
    mimicked = explained
    if systematic > 0 and hasattr(problem, "mimicked_rms"):
        mimicked = min(float(problem.mimicked_rms(current, trial)), explained)
    above_systematic = bool(explained > 0 and explained * explained > systematic * mimicked)
    sig = (ev or {}).get("signature")
    out = {"parameter_shift": shifts, "residual_drop": current.rms - trial.rms,
           "explained_rms": explained, "noise_floor": floor,
           "matters": bool((by_params or by_residual) and above_systematic
                           and (sig is None or sig["resolved"])),
           "by": [w for w, ok in (("parameters", by_params), ("residual", by_residual)) if ok]}
    if local != explained:
        out["local_explained_rms"] = float(local)
    if systematic > 0:
        out["systematic_error"] = float(systematic)
        out["above_systematic_error"] = above_systematic
        if mimicked != explained:
            out["mimicked_rms"] = float(mimicked)
    if sig is not None:
        out["signature"] = sig
    return out


def _refits(problem, current, chosen, cands, rnd, threshold, z_min, floor, trials, min_floor,
            systematic=0.0):
    """Screen the candidates, refit the promising ones; -> list of evaluated refits."""
    ranked = []
    for name in cands:
        if name in chosen:
            continue
        try:
            if hasattr(problem, "screen"):
                segs, k = problem.screen(current, name)
                ranked.append((max(_dbic(segs, k, current), _dbic_floor(segs, k, current, floor)),
                               name))
            else:
                ranked.append((-math.inf, name))
        except MatcalError as exc:
            trials.append({"round": rnd + 1, "name": name, "error": str(exc)})
    ranked.sort()
    out = []
    for pred, name in ranked:
        capped = len(out) >= MAX_REFITS and hasattr(problem, "screen")   # unranked: refit all
        if pred >= threshold or capped:       # the score test: not worth a refit
            trials.append({"round": rnd + 1, "name": name, "delta_bic": float(pred),
                           "screened": True, "accepted": False})
            continue
        try:
            t = problem.fit(tuple(chosen) + (name,), start=current)
        except MatcalError as exc:
            trials.append({"round": rnd + 1, "name": name, "error": str(exc)})
            continue
        dbic = _dbic(t.segments, t.k, current, t.rss)
        dbic_floor = _dbic_floor(t.segments, t.k, current, floor, t.rss)
        ev = problem.effect_value(t, name)
        mc = ev.get("max_correlation", 0.0)
        evidence = bool(dbic < threshold and dbic_floor < threshold and ev["z"] > z_min)
        decisive = bool(evidence and mc < MAX_CORRELATION)
        # a problem whose main parameters' ci95 already carry the measurement's systematic
        # terms (the sag: grid scale, and a floor bounded by the same 0.1 px) is not asked
        # again; a decay trace's ci95 is statistical only
        m = _matters(problem, current, t, _floor(t, min_floor), ev,
                     0.0 if getattr(problem, "systematic_in_ci95", False) else systematic)
        tr = {"round": rnd + 1, "name": name, "delta_bic": float(dbic),
              "delta_bic_floor": float(dbic_floor), "z": _finite(ev["z"]),
              "max_correlation": _finite(mc), "rms": t.rms, "value": _finite(ev["value"]),
              "range": [_finite(v) for v in ev["range"]], "in_range": bool(ev["in_range"]),
              "decisive": decisive, "matters": m["matters"], "accepted": False}
        trials.append(tr)
        log.info("diagnosis round %d: %s dBIC %.1f z %.1f value %.4g in range %s matters %s",
                 rnd + 1, name, dbic, ev["z"], ev["value"], ev["in_range"], m["matters"])
        out.append({"name": name, "trial": t, "dbic": dbic, "ev": ev, "matters": m,
                    "decisive": decisive, "evidence": evidence, "record": tr,
                    "n_eff": _neff(t.segments)})
    return out


def _decide(refits, systematic: float = 0.0):
    """Naming rules on one round's refits -> (verdict, winner, rivals).

    verdict: "named" (winner), "ambiguous" (winner + rivals within
    :data:`AMBIGUITY_DBIC`), "out_of_range" (the best explanation needs an
    impossible value), "below_floor" (decisive but immaterial) or None.
    """
    dec = [r for r in refits if r["decisive"]]
    if not dec:
        return None, None, []
    # a refit with the evidence of (a) whose parameter is not separable (correlation with
    # a nuisance above MAX_CORRELATION) cannot be named, but it may still explain the
    # residual better than the decisive one: then the decisive one is not the explanation
    unsep = [r for r in refits if r.get("evidence") and not r["decisive"]
             and r["ev"]["in_range"] and r["matters"]["matters"]]
    # candidates are compared with each other on one count of effective points (the
    # smallest: the most cautious); each one's own dBIC against the current fit counts
    # its own n_eff, which would favour a model that leaves whiter but larger residual
    n = max(min(r["n_eff"] for r in dec + unsep), 2.0)
    for r in dec + unsep:
        r["score"] = n * math.log(max(r["trial"].rss, 1e-300)) + r["trial"].k * math.log(n)
    dec.sort(key=lambda r: r["score"])
    # a material refit counts only if it explains the residual about as well as the best
    # decisive one: when the best explanation changes nothing that counts, a clearly
    # worse one that happens to pass (c) is not the explanation either
    material = [r for r in dec if r["matters"]["matters"]
                and r["score"] < dec[0]["score"] + AMBIGUITY_DBIC]
    if not material:
        return "below_floor", dec[0], []
    possible = [r for r in material if r["ev"]["in_range"]]
    impossible = [r for r in material if not r["ev"]["in_range"]]
    if not possible or (impossible and impossible[0]["score"] < possible[0]["score"] - AMBIGUITY_DBIC):
        return _admissible_instead(impossible[0], possible, unsep, systematic)
    best = possible[0]
    rivals = [r for r in possible[1:] if r["score"] < best["score"] + AMBIGUITY_DBIC]
    close = sorted((r for r in unsep if r["score"] < best["score"] + AMBIGUITY_DBIC),
                   key=lambda r: r["score"])
    if close:                   # the better fit goes first: it is what ``after`` holds
        group = sorted([best] + rivals + close, key=lambda r: r["score"])
        return "ambiguous", group[0], group[1:]
    return ("ambiguous" if rivals else "named"), best, rivals


def _admissible_instead(impossible, possible, unsep, systematic):
    """The best decisive refit needs an impossible value: is an admissible one better?

    An admissible refit with the evidence of (a) whose parameter correlates with a
    nuisance (|corr| >= MAX_CORRELATION) may explain the residual at least as well. The
    correlation cut guards against an effect resolved only through the small part of its
    signature a nuisance cannot absorb; what that part can be faked by is the
    measurement's systematic error. An effect of size ``a`` whose unabsorbed signature
    has RMS ``explained`` is resolved against a systematic error of RMS ``e`` along that
    same signature (which would fake ``a e / explained``) when ``explained > e``. Such a
    refit is then the explanation (named, or ambiguous with admissible rivals within
    AMBIGUITY_DBIC); without one, the round is out of range.
    """
    cands = sorted((r for r in unsep if systematic > 0
                    and r["score"] < impossible["score"] + AMBIGUITY_DBIC
                    and r["matters"].get("explained_rms", 0.0) > systematic),
                   key=lambda r: r["score"])
    if not cands:
        return "out_of_range", impossible, []
    best = cands[0]
    why = "explained_rms above the systematic error (parameter correlated with a nuisance)"
    best["matters"]["separable_by"] = why
    if "record" in best:
        best["record"]["separable_by"] = why
    rivals = sorted((r for r in cands[1:] + possible
                     if r["score"] < best["score"] + AMBIGUITY_DBIC), key=lambda r: r["score"])
    return ("ambiguous" if rivals else "named"), best, rivals


def _ambiguity(best, rivals, problem) -> dict:
    """``{names, delta_bic, values, parameters: {p: [lo, hi]}}`` over the look-alike refits."""
    group = [best] + rivals
    params = {}
    for r in group:
        for k, (v, _) in problem.main_parameters(r["trial"]).items():
            lo, hi = params.get(k, (v, v))
            params[k] = (min(lo, v), max(hi, v))
    return {"names": [r["name"] for r in group], "delta_bic": [float(r["dbic"]) for r in group],
            "delta_bic_vs_best": [float(r["score"] - best["score"]) for r in group],
            "values": {r["name"]: _finite(r["ev"]["value"]) for r in group},
            "units": {r["name"]: r["ev"]["unit"] for r in group},
            "ranges": {r["name"]: [_finite(v) for v in r["ev"]["range"]] for r in group},
            "parameters": {k: [float(lo), float(hi)] for k, (lo, hi) in params.items()},
            "best": best["name"]}


def _inconsistent(problem, current, best, min_floor) -> dict | None:
    """The named refit leaves an inconsistent main parameter -> why; else None.

    Only for problems with a ``consistency(trial)`` check (the sag: E of the
    root, middle and tip parts, :mod:`matcal.diagnose.checks`). The refit must
    make the modulus agree along the strip (chi^2 p >= CONSISTENCY_P), else it
    is not the explanation. Each part's variance is its own residual's; when
    the refit's residual lies below the noise floor, at least the floor's. A
    white refit of several frames (a video) is not asked: its frames share the
    tracker's error along the strip, which the parts' chi^2 takes as independent.
    """
    from .checks import CONSISTENCY_P
    if not hasattr(problem, "consistency"):
        return None
    views = len(getattr(getattr(problem, "problem", None), "meas", ()) or ())
    if views > 1 and not _structure(best["trial"], min_floor).structured:
        # the frames of one video repeat the tracker's error at the same arc length, so
        # the parts' moduli are not as independent as the check assumes: a white refit
        # of a video (e.g. creep over its frames) is not questioned
        return None
    # a white refit is asked too; when its residual lies below the noise floor (smoothed
    # below what the measurement resolves), each part's variance is taken at the floor
    floor = _floor(best["trial"], min_floor)
    floor = floor if best["trial"].rms < floor else 0.0
    c = problem.consistency(best["trial"], floor=floor)
    if c is None or not c["p"] < CONSISTENCY_P:
        return None
    c0 = problem.consistency(current, floor=floor)
    return {"name": best["name"], "value": _finite(best["ev"]["value"]),
            "unit": best["ev"]["unit"], "delta_bic": float(best["dbic"]),
            "E_parts": c["E_parts"], "chi2": c["chi2"], "p": c["p"],
            "chi2_before": None if c0 is None else c0["chi2"]}


def run_loop(problem, candidates=None, *, max_effects: int = MAX_EFFECTS,
             threshold: float = DBIC_THRESHOLD, z_min: float = Z_MIN, declared=(),
             min_floor: float = 0.0, systematic: float = 0.0) -> Diagnosis:
    """Greedy effect search on ``problem`` with the naming rules (see module doc).

    Parameters
    ----------
    problem : SagDiagnosis or DecayDiagnosis
    candidates : sequence of str, optional
        Default: ``problem.candidates()`` (effects the data can show).
    declared : sequence of str
        Effects already in the model (not searched, kept in every fit).
    min_floor : float
        Lower bound of the noise floor (residual unit): the measurement's
        resolution (e.g. 0.05 px in mm). Smoothed measurements have a
        second-difference floor below their real accuracy; structure smaller
        than this bound is not reported.
    systematic : float
        Systematic error scale of the measurement (residual unit, e.g. the
        decay tracker's sub-pixel edge bias in mm): an effect that explains
        less than this is not named, whatever parameter it moves (rule c).
    """
    cands = [c for c in (candidates or problem.candidates()) if c not in declared]
    base = problem.fit(tuple(declared))
    current, chosen, found, trials = base, list(declared), [], []
    ambiguous, below, impossible, inconsistent = [], [], [], []
    for rnd in range(max_effects):
        floor = _floor(current, min_floor)
        refits = _refits(problem, current, chosen, cands, rnd, threshold, z_min, floor, trials,
                         min_floor, systematic)
        verdict, best, rivals = _decide(refits, systematic)
        if verdict is None:
            break
        if verdict == "below_floor":
            below.append({"name": best["name"], "delta_bic": float(best["dbic"]),
                          "residual_drop": _finite(best["matters"]["residual_drop"]),
                          "explained_rms": _finite(best["matters"]["explained_rms"]),
                          "noise_floor": _finite(best["matters"]["noise_floor"]),
                          **({k: best["matters"][k] for k in ("systematic_error",
                                                                "above_systematic_error",
                                                                "mimicked_rms",
                                                                "local_explained_rms")
                              if k in best["matters"]}),
                          **({"signature": best["matters"]["signature"]}
                             if "signature" in best["matters"] else {})})
            break
        if verdict == "out_of_range":
            impossible.append({"name": best["name"], "value": _finite(best["ev"]["value"]),
                               "unit": best["ev"]["unit"], "delta_bic": float(best["dbic"]),
                               "range": [_finite(v) for v in best["ev"]["range"]],
                               "failed": best["ev"].get("failed", [])})
            break
        if verdict == "named":
            bad = _inconsistent(problem, current, best, min_floor)
            if bad is not None:
                best["record"]["consistency"] = bad
                inconsistent.append(bad)
                break
        best["record"]["accepted"] = True
        current = best["trial"]
        if verdict == "ambiguous":
            ambiguous.append(_ambiguity(best, rivals, problem))
            break
        chosen.append(best["name"])
        found.append((best["name"], best["dbic"], best["matters"]))
    sa = _structure(current, min_floor)
    effects = []
    for name, dbic, m in found:
        ev = problem.effect_value(current, name)
        extra = {k: v for k, v in ev.items()
                 if k not in ("value", "unit", "stderr", "z", "max_correlation", "range", "in_range",
                              "failed")}
        extra["z"] = _finite(ev["z"])
        extra["confidence"] = "low" if sa.structured else "high"
        extra["range"] = [_finite(v) for v in ev["range"]]
        extra["passed"] = {"delta_bic": float(dbic), "in_range": bool(ev["in_range"]),
                           "parameter_shift": m["parameter_shift"],
                           "residual_drop": _finite(m["residual_drop"]),
                           "explained_rms": _finite(m["explained_rms"]),
                           "noise_floor": _finite(m["noise_floor"]), "matters_by": m["by"]}
        if "systematic_error" in m:
            extra["passed"]["systematic_error"] = _finite(m["systematic_error"])
        for k in ("mimicked_rms", "local_explained_rms"):
            if k in m:
                extra["passed"][k] = _finite(m[k])
        if "separable_by" in m:
            extra["passed"]["separable_by"] = m["separable_by"]
        if "signature" in m:
            extra["passed"]["signature"] = m["signature"]
        effects.append(EffectFound(name, ev["value"], ev["unit"], ev["stderr"], dbic, extra))
    sb = _structure(base, min_floor)
    return Diagnosis(tuple(effects), base, current, sb, sa,
                     bool(sa.structured or impossible or inconsistent), tuple(trials),
                     problem.kind, problem.unit, tuple(ambiguous), tuple(below),
                     tuple(impossible), tuple(inconsistent))
