"""The best estimate after a diagnosis: what the record's parameters and measurement hold.

When the loop adds an effect, the refit with the effect is the best estimate
of the material parameters: it is what ``parameters`` (E; alpha/beta, tau,
Maxwell through the corrected modal damping) and ``measurement.period_s`` /
``measurement.damping_ratio`` carry; the plain fit stays in
``diagnosis.before``. The effect's confidence (structure left after it) is
reported, never used to keep a fit the diagnosis shows to be worse.

When the loop cannot decide -- look-alikes (``diagnosis.ambiguous``), or
effects named while unexplained structure remains -- the value is the better
fit's and its uncertainty is widened by an ``ambiguity`` budget term so that
the 95 % interval covers every look-alike's refit and the plain fit.

- :func:`sag_result` -- the FitResult of the sag record (E and the effect
  parameters);
- :func:`decay_analysis` -- a :class:`matcal.fit.trace.DecayAnalysis` with the
  period, damping ratio and fitted curve of the refit.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["sag_result", "decay_analysis", "ambiguity_spread", "Z95"]

#: two-sided 95 % normal quantile.
Z95 = 1.959963984540054


def ambiguity_spread(diag, name: str, value: float) -> float:
    """Largest distance (parameter unit) from ``value`` to ``name``'s range over the
    look-alike refits of ``diag.ambiguous``, and to the plain fit's value when the
    diagnosis named effects but what is left is unexplained and the loop's last step
    found only an impossible or ambiguous explanation for it (it cannot tell whether
    the named effects are the explanation); 0 otherwise."""
    d = 0.0
    for a in getattr(diag, "ambiguous", ()) or ():
        lohi = a.get("parameters", {}).get(name)
        if lohi is not None:
            d = max(d, abs(lohi[0] - value), abs(lohi[1] - value))
    if diag.effects and diag.unexplained_structure and (
            diag.out_of_range or diag.ambiguous or getattr(diag, "inconsistent", ())):
        v0 = diag.before.result.params.get(name)
        if v0 is not None and math.isfinite(v0.value):
            d = max(d, abs(v0.value - value))
    return d


def _covering_std(se: float, spread: float) -> float:
    """Extra 1-sigma term so that ``Z95 * sqrt(se^2 + extra^2) >= spread``."""
    need = spread / Z95
    return math.sqrt(max(need * need - se * se, 0.0)) if math.isfinite(se) else 0.0


def sag_result(diag, plain):
    """FitResult for a sag record: the diagnosis' final refit (``plain`` when there is
    no diagnosis), E widened to cover look-alike refits."""
    if diag is None:
        return plain.result
    res = diag.after.state.result
    spread = ambiguity_spread(diag, "E", res.value("E"))
    extra = _covering_std(res.stderr("E"), spread)
    if extra > 0:
        res = res.with_input_uncertainty("ambiguity", {"E": 1.0}, extra, "Pa")
        why = (f"could not tell look-alike effects apart "
               f"({', '.join('/'.join(a['names']) for a in diag.ambiguous)})" if diag.ambiguous
               else "named effects, but what is left needs an impossible one")
        res = res.with_warning(f"the diagnosis {why}: E's uncertainty covers the plain fit "
                               "and every candidate refit")
    return _cover_undetected(res, diag)


def _cover_undetected(res, diag):
    """E's uncertainty widened to cover the bias of the effect the photo cannot detect
    (``diag.limits["undetected"]``, :func:`matcal.diagnose.limits.record_sag_limits`):
    an ``undetected_effect`` budget term so that the ci95 half-width reaches
    ``E_bias * E``. Unchanged when no limits were computed or the ci95 covers it."""
    u = (getattr(diag, "limits", None) or {}).get("undetected")
    if not u or not u["E_bias"] > 0:
        return res
    E = res.value("E")
    extra = _covering_std(res.stderr("E"), u["E_bias"] * abs(E))
    if extra <= 0:
        return res
    res = res.with_input_uncertainty("undetected_effect", {"E": 1.0}, extra, "Pa")
    unit = "" if u["unit"] in ("1", "") else f" {u['unit']}"
    return res.with_warning(f"{u['name']} below its detection limit {u['size']:.2g}{unit} "
                            f"cannot be seen in this measurement and would bias E by up to "
                            f"{100 * u['E_bias']:.1f} %: E's uncertainty covers it")


def decay_analysis(an, diag):
    """``an`` (a DecayAnalysis) carrying the diagnosis' refit when it added an effect.

    Period, frequency, damping ratio (the amplitude-independent part when
    air drag or friction was added), their stderr (widened to cover
    look-alike refits) and the fitted curve come from ``diag.after``; the
    rest (backbone, log decrements, amplitude dependence) stays the
    measurement's. Unchanged when the diagnosis named nothing.
    """
    if diag is None or diag.kind != "decay":
        return an
    if diag.after is diag.before:
        return _cover_undetected_decay(an, diag)
    res = diag.after.result
    fd, z = res.value("frequency_hz"), res.value("damping_ratio")
    if not (np.isfinite(fd) and fd > 0 and np.isfinite(z) and 0 < z < 1):
        return an
    sf = _widened(res.stderr("frequency_hz"), ambiguity_spread(diag, "frequency_hz", fd))
    sz = _widened(res.stderr("damping_ratio"), ambiguity_spread(diag, "damping_ratio", z))
    fit = an.fit
    params = dict(fit.params)
    params["zeta"] = dataclasses.replace(params["zeta"], value=float(z), stderr=float(sz),
                                         ci95=(z - Z95 * sz, z + Z95 * sz))
    params["frequency_hz"] = dataclasses.replace(params["frequency_hz"], value=float(fd),
                                                 stderr=float(sf),
                                                 ci95=(fd - Z95 * sf, fd + Z95 * sf))
    fitted = an.fitted
    r = np.asarray(res.residual, float)
    if r.shape == np.shape(an.signal):
        fitted = np.asarray(an.signal, float) + r
    return _cover_undetected_decay(dataclasses.replace(
        an, period_s=1.0 / fd, frequency_hz=fd, natural_frequency_hz=fd / math.sqrt(1 - z * z),
        damping_ratio=float(z), fitted=fitted,
        residual_rms=float(np.sqrt(np.mean(r * r))) if r.size else an.residual_rms,
        fit=dataclasses.replace(fit, params=params)), diag)


def _cover_undetected_decay(an, diag):
    """``an`` with its damping ratio's uncertainty covering the bias of the decay effect
    the trace cannot exclude (``diag.limits["undetected"]``,
    :func:`matcal.diagnose.limits.record_decay_limits`): an ``undetected_effect`` budget
    term so that the ci95 half-width reaches ``zeta_bias * zeta``. Unchanged when no
    limits were computed or the ci95 covers it already."""
    u = (getattr(diag, "limits", None) or {}).get("undetected")
    if not u or not (u.get("zeta_bias") or 0) > 0 or "zeta" not in an.fit.params:
        return an
    z = float(an.damping_ratio)
    extra = _covering_std(an.fit.stderr("zeta"), u["zeta_bias"] * abs(z))
    if not extra > 0:
        return an
    res = _with_zeta_term(an.fit, "undetected_effect", extra)
    unit = "" if u["unit"] in ("1", "") else f" {u['unit']}"
    res = res.with_warning(f"{u['name']} below its detection limit {u['size']:.2g}{unit} "
                           f"cannot be seen in this decay and would bias the damping ratio by "
                           f"up to {100 * u['zeta_bias']:.1f} %: its uncertainty covers it")
    return dataclasses.replace(an, fit=res)


def _widened(se: float, spread: float) -> float:
    se = float(se) if se is not None and math.isfinite(se) else 0.0
    return max(se, spread / Z95)


def _with_zeta_term(fit, name: str, extra: float):
    """``fit`` with a one-sigma term ``extra`` added in quadrature to the damping ratio's
    stderr (its ci95, covariance diagonal and budget follow)."""
    from ..fit.result import BudgetTerm
    p = fit.params["zeta"]
    se = math.sqrt(p.stderr ** 2 + extra ** 2)
    params = dict(fit.params)
    params["zeta"] = dataclasses.replace(p, stderr=se, ci95=(p.value - Z95 * se, p.value + Z95 * se))
    cov = fit.covariance
    if cov is not None and "zeta" in fit.names:
        cov = np.array(cov, float)
        i = fit.names.index("zeta")
        cov[i, i] = se * se
    budget = {k: dict(v) for k, v in fit.budget.items()}
    terms = budget.setdefault("zeta", {})
    terms[name] = BudgetTerm(name, float(extra), 0.0, "propagated", float(extra), "1")
    budget["zeta"] = {k: dataclasses.replace(t, share=t.stderr ** 2 / (se * se))
                      for k, t in terms.items()}
    return dataclasses.replace(fit, params=params, covariance=cov, budget=budget)
