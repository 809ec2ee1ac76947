"""What the diagnosis found: :class:`EffectFound` and :class:`Diagnosis` (the record's block).

The greedy loop that produces them is :mod:`matcal.diagnose.loop`;
:meth:`Diagnosis.to_record` is the calibration record's ``diagnosis`` block
(contract keys plus extras), :meth:`Diagnosis.summary` its plain words.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .stats import Structure

__all__ = ["EffectFound", "Diagnosis", "SIGNAL_UNITS"]

#: how the texts name the unit of a trace that has none (= matcal.diagnose.effects.SIGNAL_UNITS).
SIGNAL_UNITS = "signal units"


@dataclass(frozen=True)
class EffectFound:
    """An effect the diagnosis added: value in ``unit`` with stderr, and its delta BIC.

    ``extra["confidence"]`` is ``"high"`` when the final residual is at the
    noise floor without structure, ``"low"`` when structure remains (then the
    model is still wrong and the BIC evidence for the effect is not reliable).
    """

    name: str
    value: float
    unit: str
    stderr: float
    delta_bic: float
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = {"name": self.name, "value": float(self.value), "unit": self.unit,
             "stderr": _finite(self.stderr), "delta_bic": float(self.delta_bic)}
        d.update({k: _finite_deep(v) for k, v in self.extra.items()})
        return d


@dataclass(frozen=True)
class Diagnosis:
    """Outcome of the loop; :meth:`to_record` is the record's ``diagnosis`` block.

    Attributes
    ----------
    effects : tuple of EffectFound (in the order they were added)
    before, after : Trial
        Plain fit and final fit.
    structure_before, structure_after : Structure
    unexplained_structure : bool
        What is left still exceeds the noise floor with structure.
    trials : tuple of dict
        Every candidate tried: round, name, delta_bic, z, accepted.
    kind : "sag" or "decay"
    ambiguous : tuple of dict
        Look-alike effects that explain the residual about equally well:
        names, dBIC, values, and the range of the main parameters over their
        refits (``after`` is the best of them).
    below_floor : tuple of dict
        Decisive effects that change nothing that counts (structure below the
        noise floor, reported as such).
    out_of_range : tuple of dict
        The best explanation needed a physically impossible value: not named,
        ``unexplained_structure`` is True.
    inconsistent : tuple of dict
        The best explanation left structure and the modulus still disagreed
        between the root, middle and tip parts of the strip
        (:mod:`matcal.diagnose.checks`): not named,
        ``unexplained_structure`` is True.
    unit : str
        The residual's unit ("mm" for centerlines and video traces, "s" for the
        prestress check, a sensor trace's unit, "" for a trace without one).
        Record keys carry it (``residual_rms_<unit>``, ``noise_floor_<unit>``;
        plain ``residual_rms`` / ``noise_floor`` when it is ""); the texts
        say "signal units" for "".
    """

    effects: tuple
    before: object
    after: object
    structure_before: Structure
    structure_after: Structure
    unexplained_structure: bool
    trials: tuple
    kind: str
    unit: str = "mm"
    ambiguous: tuple = ()
    below_floor: tuple = ()
    out_of_range: tuple = ()
    inconsistent: tuple = ()
    limits: dict | None = None

    def _key(self, name: str) -> str:
        return f"{name}_{self.unit}" if self.unit else name

    def _block(self, trial) -> dict:
        out = {self._key("residual_rms"): trial.rms,
               "parameters": {k: float(v) for k, v in trial.summary.items()}}
        if self.unit != "mm":
            out["residual_unit"] = self.unit
        return out

    def to_record(self) -> dict:
        """``{effects, before, after, unexplained_structure, ...}`` (contract keys + extras)."""
        return {"effects": [e.to_dict() for e in self.effects],
                "before": self._block(self.before), "after": self._block(self.after),
                "unexplained_structure": bool(self.unexplained_structure),
                self._key("noise_floor"): _finite(self.structure_after.noise_floor),
                "unit": self.unit,
                "structure": {"before": self.structure_before.to_dict(),
                              "after": self.structure_after.to_dict()},
                "ambiguous": _finite_deep(list(self.ambiguous)),
                "below_noise_floor": _finite_deep(list(self.below_floor)),
                "out_of_range": _finite_deep(list(self.out_of_range)),
                "inconsistent": _finite_deep(list(self.inconsistent)),
                "tried": list(self.trials), "summary": self.summary(),
                **({"detection_limits": _finite_deep(self.limits)} if self.limits else {})}

    def summary(self) -> str:
        """Plain words: what was found and how sure we are."""
        u = self.unit or SIGNAL_UNITS
        words = []
        if self.effects:
            for e in self.effects:
                words.append(f"{e.name} = {e.value:.4g} ± {e.stderr:.2g} {e.unit} "
                             f"(BIC lower by {-e.delta_bic:.0f}, "
                             f"{e.extra.get('confidence', 'high')} confidence)")
            words = ["found " + "; ".join(words) + "."]
            words.append(f"Residual RMS {self.before.rms:.3g} -> {self.after.rms:.3g} {u} "
                         f"(noise floor {self.structure_after.noise_floor:.3g} {u}).")
        elif self.ambiguous or self.out_of_range or self.inconsistent:
            words.append(f"No single admissible effect can be named (residual RMS "
                         f"{self.before.rms:.3g} -> {self.after.rms:.3g} {u}, noise floor "
                         f"{self.structure_after.noise_floor:.3g} {u}).")
        elif self.below_floor:
            words.append(f"No effect is named (residual RMS {self.before.rms:.3g} {u}, noise "
                         f"floor {self.structure_before.noise_floor:.3g} {u}).")
        else:
            words.append(f"No effect of the vocabulary improves the fit significantly "
                         f"(residual RMS {self.before.rms:.3g} {u}, noise floor "
                         f"{self.structure_before.noise_floor:.3g} {u}).")
        for a in self.ambiguous:
            ps = ", ".join(f"{k} {v[0]:.4g}..{v[1]:.4g}" for k, v in a["parameters"].items())
            words.append(f"Ambiguous between {' and '.join(a['names'])}: they explain the "
                         f"residual about equally well (one view cannot tell them apart); "
                         f"over their refits {ps}.")
        for b in self.below_floor:
            sig = b.get("signature")
            if sig is not None and not sig.get("resolved", True):
                words.append(f"Not resolved: {b['name']} lowers the residual by "
                             f"{b['explained_rms']:.2g} {u} RMS, but the change of damping "
                             "ratio and frequency with amplitude it predicts is below what the "
                             "measured backbone resolves (not named).")
                continue
            if b.get("above_systematic_error") is False and "mimicked_rms" in b:
                words.append(f"Below the measurement's systematic error: {b['name']} would "
                             f"explain {b['explained_rms']:.2g} {u} RMS, of which "
                             f"{b['mimicked_rms']:.2g} {u} has shapes a tracker's error can take; "
                             f"against its systematic error scale {b['systematic_error']:.2g} {u} "
                             "that could move the fitted parameters as much: not named.")
                continue
            if b.get("above_systematic_error") is False:
                words.append(f"Below the measurement's systematic error: {b['name']} would "
                             f"explain only {b['explained_rms']:.2g} {u} RMS, less than the "
                             f"tracker's systematic error scale {b['systematic_error']:.2g} {u} "
                             "(which could move the fitted parameters as much): not named.")
                continue
            words.append(f"Structure below the noise floor: {b['name']} would explain only "
                         f"{b['explained_rms']:.2g} {u} RMS (noise floor {b['noise_floor']:.2g} {u}) "
                         "and moves no fitted parameter beyond its uncertainty (not named).")
        for o in self.out_of_range:
            fails = o.get("failed") or [{"parameter": o["name"], "value": o["value"],
                                         "unit": o["unit"], "range": o["range"],
                                         "why": "outside its physical range"}]
            for f in fails:
                un = "" if f["unit"] in ("1", "") else f" {f['unit']}"
                where = (f"{f['harmonic']} f1 = {_fmt(f['range'][0])}{un}" if f.get("harmonic")
                         else f"[{_fmt(f['range'][0])}, {_fmt(f['range'][1])}]")
                words.append(f"A refit of {o['name']} needs {f['parameter']} = {f['value']:.4g}{un}: "
                             f"{f['why']} ({where}), not named.")
        for c in self.inconsistent:
            es = " / ".join(f"{v:.4g}" for v in c["E_parts"])
            words.append(f"{c['name']} would lower the residual, but with it the root, middle "
                         f"and tip parts of the strip still need different moduli (E {es} Pa, "
                         f"chi2 {c['chi2']:.1f}): not a consistent explanation, not named.")
        u_ = (self.limits or {}).get("undetected")
        main, bias = ("the damping ratio", u_.get("zeta_bias")) if u_ and "zeta_bias" in u_ \
            else ("E", (u_ or {}).get("E_bias"))
        if u_ and (bias or 0) > 0:
            un = "" if u_["unit"] in ("1", "") else f" {u_['unit']}"
            words.append(f"Not detectable in this measurement: {u_['name']} below "
                         f"{u_['size']:.2g}{un} (its detection limit), which would bias {main} by "
                         f"up to {100 * bias:.1f} %; {main}'s uncertainty covers it.")
        if self.unexplained_structure:
            words.append("The remaining residual still has structure above the noise floor: "
                         "the model lacks something outside the vocabulary.")
        else:
            words.append("What remains is consistent with measurement noise.")
        return " ".join(words)


def _fmt(v) -> str:
    return "inf" if v is None else f"{v:.4g}"


def _finite_deep(v):
    """Floats -> finite or None, through dicts, lists and tuples."""
    if isinstance(v, dict):
        return {k: _finite_deep(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite_deep(x) for x in v]
    if isinstance(v, float):
        return _finite(v)
    return v


def _finite(v):
    return float(v) if v is not None and math.isfinite(v) else None
