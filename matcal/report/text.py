"""The plain words of a calibration report: values with uncertainty, summary, diagnosis.

:func:`format_value` writes ``1.000 ± 0.012 MPa`` (stderr to two
significant digits, the value to match), :func:`determination` says how
well a parameter is determined, :func:`summary_lines` gives the summary
paragraph (what was measured, the values, the quality of the fit) and
:func:`diagnosis_sentence` the diagnosis in one or two sentences. The HTML
page (:mod:`matcal.report.html`) and the CLI print these texts.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from ..diagnose.registry import REGISTRY
from ..record import PARAMETER_UNITS
from . import plots

__all__ = ["format_value", "determination", "diagnosis_sentence", "summary_lines",
           "interval_text", "si_text", "rms_text", "evidence", "report_warnings",
           "is_material", "material_or_all", "unit_label", "PARAM_TEXT", "SIGNAL_UNITS"]

#: how the report names the unit of a sensor trace whose file gives none.
SIGNAL_UNITS = "signal units"

#: plain-word meaning of each parameter name.
PARAM_TEXT = {"E": "Young's modulus E", "alpha": "Rayleigh mass-proportional damping α",
              "beta": "Rayleigh stiffness-proportional damping β",
              "tau": "Kelvin–Voigt retardation time τ",
              "offset_x_mm": "shift of the model curve along x (nuisance)",
              "offset_y_mm": "shift of the model curve along y (nuisance)",
              "rotation_rad": "camera roll (nuisance)",
              **{e.param.name: e.label for e in REGISTRY.values() if e.label}}
#: the report's wording of each effect ("{v}": its value), from the effect registry.
_EFFECT_TEXT = {name: e.report for name, e in REGISTRY.items()}
_SI_PREFIX = {"Pa": [(1e9, "GPa"), (1e6, "MPa"), (1e3, "kPa"), (1.0, "Pa")]}


def unit_label(unit) -> str:
    """The unit as the report writes it: ``""`` (a trace without one) -> "signal units"."""
    return str(unit) if unit else SIGNAL_UNITS


def is_material(name: str) -> bool:
    """E and damping parameters (as opposed to nuisance and effect parameters)."""
    return name in PARAMETER_UNITS or name.startswith(("G_", "tau_"))


def material_or_all(params: Mapping) -> dict:
    """The material parameters that carry a budget, or every parameter with one."""
    with_budget = {n: p for n, p in params.items() if p.get("budget")}
    mat = {n: p for n, p in with_budget.items() if is_material(n)}
    return mat or with_budget


def format_value(value, stderr=None, unit: str = "", like=None) -> str:
    """``1.000 ± 0.012 MPa``: stderr to 2 significant digits, the value to match.

    The SI prefix (Pa only) follows the magnitude of ``like`` (default ``value``).
    """
    if value is None:
        return "—"
    scale, u = _prefix("" if unit == "1" else unit, value if like is None else like)
    v = value / scale
    if stderr is None or not math.isfinite(stderr) or stderr <= 0:
        return f"{v:#.4g} {u}".strip()
    dec = _decimals(stderr / scale)
    return f"{v:.{dec}f} ± {stderr / scale:.{dec}f} {u}".strip()


def _prefix(unit, like):
    for f, name in _SI_PREFIX.get(unit, []):
        if abs(like) >= 0.5 * f:
            return f, name
    return 1.0, unit


def _decimals(se) -> int:
    """Decimals that show ``se`` to two significant digits."""
    return max(0, 1 - int(math.floor(math.log10(se))))


def interval_text(ci, unit, value=None, stderr=None) -> str:
    """``0.976 – 1.024 MPa`` in the value's prefix and decimals."""
    if not ci:
        return "—"
    scale, u = _prefix(unit, value if value is not None else ci[1])
    if stderr:
        dec = _decimals(stderr / scale)
        return f"{ci[0] / scale:.{dec}f} – {ci[1] / scale:.{dec}f} {u}".strip()
    return f"{ci[0] / scale:#.4g} – {ci[1] / scale:#.4g} {u}".strip()


def si_text(v) -> str:
    """A plain SI number: 4 significant digits, exponent form when large or small."""
    return f"{v:.4e}" if v != 0 and not 1e-3 <= abs(v) < 1e4 else f"{v:#.5g}"


def _rms_of(block: Mapping):
    """(value, unit) of a before/after block: ``residual_rms_mm``, another
    ``residual_rms_<unit>``, or ``residual_rms`` in ``residual_unit`` ("" -> "signal units")."""
    if block.get("residual_rms_mm") is not None:
        return block["residual_rms_mm"], "mm"
    for k, v in block.items():
        if k.startswith("residual_rms") and isinstance(v, (int, float)) and not isinstance(v, bool):
            if k.startswith("residual_rms_"):
                return v, k[len("residual_rms_"):]
            return v, unit_label(block.get("residual_unit", ""))
    return None, ""


def rms_text(block: Mapping) -> str:
    """``0.0412 mm``: the residual RMS of a diagnosis before/after block, or ``—``."""
    v, u = _rms_of(block)
    return "—" if v is None else f"{v:.3g} {u}".strip()


def _rms_pair(diag: Mapping) -> tuple:
    """Before/after RMS texts; the unit is written once, after the second."""
    (b, ub), (a, ua) = _rms_of(diag["before"]), _rms_of(diag["after"])
    if b is None or a is None:
        return "—", "—"
    return (f"{b:.3g}" if ub == ua else f"{b:.3g} {ub}".strip()), f"{a:.3g} {ua}".strip()


def determination(p: Mapping, name: str | None = None) -> str:
    """How well a record parameter is determined, in words.

    A nuisance or effect parameter (``name`` not E or a damping parameter)
    whose value is within 2σ of zero is called "consistent with zero".
    """
    if p.get("fixed"):
        return "fixed (not fitted)"
    if name is not None and not is_material(name) and p.get("stderr") is not None \
            and abs(p["value"]) <= 2 * p["stderr"]:
        return "consistent with zero (|value| < 2σ)"
    if p.get("identified") is False or p.get("stderr") is None:
        return "not determined by these data"
    rel = p["stderr"] / abs(p["value"]) if p["value"] else math.inf
    for limit, word in ((0.02, "well determined"), (0.10, "determined"),
                        (0.30, "poorly determined")):
        if rel <= limit:
            return f"{word} (±{100 * rel:.2g} %)"
    return f"barely determined (±{100 * rel:.2g} %) — treat with caution"


def _main_contributor(p: Mapping) -> str | None:
    shares = plots._shares(p.get("budget"))
    if not shares:
        return None
    k = max(shares, key=shares.get)
    return f"the largest share of its uncertainty comes from {k} ({100 * shares[k]:.0f} % of the variance)"


def evidence(delta_bic: float) -> str:
    """Strength of evidence for an effect from its BIC change (negative: better)."""
    d = -delta_bic
    for limit, word in ((10, "very strong"), (6, "strong"), (2, "positive")):
        if d > limit:
            return f"{word} evidence"
    return "weak evidence"


def diagnosis_sentence(diag: Mapping | None) -> str:
    """The diagnosis in plain words (one or two sentences)."""
    if diag is None:
        return "No diagnosis was run."
    parts = []
    for e in diag["effects"]:
        v = f"{e['value']:.4g}" if e.get("stderr") is None else \
            format_value(e["value"], e["stderr"], "").strip()
        unit = "" if e["unit"] in ("1", "") else f" {e['unit']}"
        low = " — low confidence: structure remains" if e.get("confidence") == "low" else ""
        rng = f", physical range {_range_text(e['range'])}" if e.get("range") else ""
        parts.append(f"found {e['name']}: " + _EFFECT_TEXT.get(e["name"], "{v}").format(v=v + unit)
                     + f" ({evidence(e['delta_bic'])}, ΔBIC {e['delta_bic']:.1f}{rng}{low})")
    rb, ra = _rms_pair(diag)
    change = f"residual RMS {rb} → {ra}" if rb != "—" else ""
    if parts:
        text = "; ".join(parts) + (f"; {change}" if change else "") + "."
    elif not diag["unexplained_structure"]:
        text = "No effect found; residual at the noise floor."
    else:
        text = ""
    for a in diag.get("ambiguous") or []:
        ps = ", ".join(f"{k} {_range_text(v)}" for k, v in a.get("parameters", {}).items())
        text += (" " if text else "") + (
            f"Ambiguous between {' and '.join(a['names'])}: both explain the residual about "
            f"equally well and one view cannot tell them apart" + (f" ({ps} over both)" if ps else "")
            + "; the values reported are the better fit's, with an uncertainty covering both.")
    for o in diag.get("out_of_range") or []:
        for f in o.get("failed") or [{"parameter": o["name"], "value": o["value"],
                                      "unit": o["unit"], "range": o["range"]}]:
            un = "" if f["unit"] in ("1", "") else f" {f['unit']}"
            where = (f"at the harmonic {f['harmonic']} f1 = {f['range'][0]:.4g}{un} of the first "
                     "mode" if f.get("harmonic") else
                     f"outside its physical range {_range_text(f['range'])}")
            name = o["name"] if f["parameter"] == o["name"] else f"{o['name']} ({f['parameter']})"
            text += (" " if text else "") + (
                f"A refit needs {name} = {f['value']:.4g}{un}, {where}: not named.")
    for c in diag.get("inconsistent") or []:
        es = " / ".join(f"{v / 1e6:.4g}" for v in c.get("E_parts") or [])
        text += (" " if text else "") + (
            f"{c['name']} would lower the residual, but with it the root, middle and tip of the "
            f"strip still need different moduli" + (f" ({es} MPa)" if es else "")
            + ": not a consistent explanation, not named.")
    for b in diag.get("below_noise_floor") or []:
        sig = b.get("signature") or {}
        if sig.get("resolved") is False:
            text += (" " if text else "") + (
                f"{b['name']} would lower the residual, but the change of frequency with "
                "amplitude it claims is below what the measured backbone resolves: not named.")
            continue
        text += (" " if text else "") + (
            f"Structure below the noise floor (as {b['name']}) is not named.")
    und = (diag.get("detection_limits") or {}).get("undetected")
    main, bias = ("the damping ratio", und.get("zeta_bias")) if und and "zeta_bias" in und \
        else ("E", (und or {}).get("E_bias"))
    if und and (bias or 0) > 0:
        un = "" if und["unit"] in ("1", "") else f" {und['unit']}"
        text += (" " if text else "") + (
            f"What this measurement cannot see: {und['name']} below {und['size']:.2g}{un} "
            f"(its detection limit) would go unnamed and bias {main} by up to "
            f"{100 * bias:.1f} %; {main}'s uncertainty includes that.")
    if diag["unexplained_structure"]:
        text += (" " if text else "") + ("Unexplained structure remains — the model does not "
                                         "explain the data; treat the parameters with caution.")
    return text[0].upper() + text[1:]


def _range_text(r) -> str:
    lo, hi = r
    return f"[{'-inf' if lo is None else f'{lo:.4g}'}, {'inf' if hi is None else f'{hi:.4g}'}]"


def _what_was_measured(rec) -> str:
    sp, n_in = rec["specimen"], len(rec["provenance"]["inputs"])
    test = {"sag": "A sag test (horizontal cantilever under its own weight)",
            "decay": "A free-vibration decay test"}[rec["test"]]
    src = f" from {n_in} input file{'s' if n_in != 1 else ''}" if n_in else ""
    if sp is None:
        return f"{test}{src}; no specimen was given, so this record holds the measurement only."
    g, m = sp["geometry"], rec["model"]
    model = ", ".join(v for v in (m["kinematics"], m["material"],
                                  m["plane"] and f"plane {m['plane']}") if v)
    specs = rec.get("specimens") or [sp]
    free = [x["geometry"]["length_mm"] - x["geometry"]["clamp_mm"] for x in specs]
    if len(specs) > 1:
        what = (f"{len(specs)} free lengths of {sp['material']['name']} "
                f"({', '.join(repr(x['name']) for x in specs)}: "
                f"{' and '.join(f'{f:g} mm' for f in free)} free of the clamp, "
                f"{g['width_mm']:g} × {g['thickness_mm']:g} mm), fitted jointly")
        return (f"{test} of {what}{src} with a {model or 'the'} model"
                f" ({rec['fit']['n_points']} points).")
    return (f"{test} of '{sp['name']}' ({sp['material']['name']}, {g['length_mm']:g} × "
            f"{g['width_mm']:g} × {g['thickness_mm']:g} mm, {free[0]:g} mm "
            f"free of the clamp){src}, fitted with a {model or 'the'} model"
            f" ({rec['fit']['n_points']} points).")


def summary_lines(rec: Mapping) -> list:
    """The plain-word summary: what was measured, values, quality, warnings."""
    lines = [_what_was_measured(rec)]
    others = [n for n in rec["parameters"] if not is_material(n)]
    for name, p in rec["parameters"].items():
        if not is_material(name):
            continue
        if p.get("fixed"):
            lines.append(f"{PARAM_TEXT.get(name, name)} was held at "
                         f"{format_value(p['value'], None, p['unit'])} (not fitted).")
            continue
        ci = p.get("ci95")
        ci_txt = (f"; 95 % interval {interval_text(ci, p['unit'], p['value'], p['stderr'])}"
                  if ci else "")
        main = _main_contributor(p)
        lines.append(f"{PARAM_TEXT.get(name, name)} = {format_value(p['value'], p['stderr'], p['unit'])}"
                     f" (1σ{ci_txt}): {determination(p, name)}" + (f"; {main}." if main else "."))
    if others:
        lines.append(f"Also fitted: {', '.join(others)} (nuisance and effect parameters, see the "
                     "table).")
    lines += _measurement_lines(rec)
    return lines


def _period_text(m) -> str | None:
    """``T = ... s (frequency ... Hz), damping ratio ζ = ...`` of one decay's measurement."""
    if not m.get("period_s"):
        return None
    z, sz, st = m.get("damping_ratio"), m.get("damping_ratio_stderr"), m.get("period_stderr_s")
    T = (format_value(m["period_s"], st, "s") if st else f"{m['period_s']:.5g} s")
    zt = format_value(z, sz, "") if (z is not None and sz) else (f"{z:.4g}" if z is not None else None)
    return (f"T = {T} (frequency {1 / m['period_s']:.5g} Hz)"
            + (f", damping ratio ζ = {zt}" if zt is not None else ""))


def _measurement_lines(rec):
    m, f, out = rec["measurement"], rec["fit"], []
    decays, specs = m.get("decays") or [], rec.get("specimens") or []
    if len(decays) > 1:
        parts = []
        for i, d in enumerate(decays):
            sp = specs[i] if len(specs) == len(decays) else None
            label = (f"{sp['geometry']['length_mm'] - sp['geometry']['clamp_mm']:g} mm free"
                     if sp else f"decay {i + 1}")
            txt = _period_text(d)
            if txt:
                parts.append(f"{label}: {txt}")
        if parts:
            out.append("Each decay: " + "; ".join(parts) + ".")
    elif _period_text(m):
        out.append(f"Period {_period_text(m)}.")
    bb = m.get("backbone")
    if bb and len(bb["amplitude"]) >= 2:
        a, z = np.asarray(bb["amplitude"], float), np.asarray(bb["damping_ratio"], float)
        first = " of the first decay" if len(decays) > 1 else ""
        out.append(f"Cycle by cycle{first}, over amplitudes {np.nanmin(a):.3g}–{np.nanmax(a):.3g}, "
                   f"the damping ratio ranges {np.nanmin(z):.4g}–{np.nanmax(z):.4g} (see the backbone).")
    dep = m.get("amplitude_dependence")
    if m.get("amplitude_dependent") is True and isinstance(dep, Mapping):
        out.append(f"The damping is amplitude-dependent: ζ changes by "
                   f"{100 * dep.get('relative_change', float('nan')):+.0f} % over the amplitude range "
                   f"(p = {dep.get('p_value', float('nan')):.2g}); a single ζ does not describe "
                   "this decay — see the backbone.")
    elif m.get("amplitude_dependent") is False:
        out.append("No significant amplitude dependence of the damping was found.")
    if f.get("residual_rms_mm") is not None:
        noise = f.get("noise_mm")
        out.append(f"The model follows the measurement to {f['residual_rms_mm']:.3g} mm RMS"
                   + (f" (noise floor {noise:.3g} mm)." if noise is not None else "."))
    elif f.get("dof") == 0 and f.get("residual_rms") is not None:
        out.append("The mapping to the material parameter is exact (as many parameters as measured "
                   "values), so its residual says nothing about the model; the transient check does.")
    elif f.get("residual_rms") is not None:
        u = f.get("residual_unit")
        out.append(f"Fit residual {f['residual_rms']:.3g} {'' if u is None else unit_label(u)}"
                   .rstrip() + " RMS.")
    return out


def report_warnings(rec, notes) -> list:
    """Fit warnings, undetermined material parameters, remaining structure, then ``notes``."""
    w = [str(x) for x in rec["fit"].get("warnings", [])]
    for name, p in rec["parameters"].items():
        if p.get("identified") is False and is_material(name):
            w.append(f"{name} is not determined by these data (reported for completeness only).")
    d = rec.get("diagnosis")
    if d and d["unexplained_structure"]:
        w.append("Unexplained structure remains in the residual.")
    return w + list(notes)
