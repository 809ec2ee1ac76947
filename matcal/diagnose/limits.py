"""Detection limits: how small an effect the diagnosis can name, and what it costs unnamed.

For one set-up (a sag photo of a strip, or a decay trace) and a noise level,
each effect's *signature* is the part of its model column (the fit's own
Jacobian at the effect's null value) that the always-fitted parameters
cannot absorb (ln E and the offset for a sag; offset, amplitude, phase,
frequency and damping ratio for a decay). An effect of size ``a`` in the
data gives

- ``chi2(a) = a^2 |s|^2 / sigma^2``: what it adds to the residual's chi^2 when
  it is left out (|s| the signature's norm per unit size);
- ``bias(a) = a c``: what leaving it out does to the main parameter (relative
  change of E; of zeta for a decay), ``c`` the least-squares coefficient of
  the effect's column on the main parameter's column among the fitted ones.

The naming rules (:mod:`matcal.diagnose.loop`) then need, with ``n`` points
and ``dk`` extra parameters:

- (a) decisive: ``chi2 > |DBIC_THRESHOLD| + dk ln n`` and ``z = sqrt(chi2) > Z_MIN``;
- (c) material: ``|bias| > ci95`` (the main parameter's 95 % half-width,
  ``1.96 sigma sqrt((N^T N)^-1)``) or an explained RMS above the noise floor,
  ``chi2 > n``.

:func:`sag_limits` / :func:`decay_limits` return, per effect, the smallest
size that passes each rule (``decisive``, ``material``, ``named`` = the
larger of the two), the main parameter's bias at the named limit, and the
size at which the unnamed bias reaches the accuracy target (3 % for E, 5 %
for zeta). ``blind`` is True when that size is below the named limit: an
effect in that range is honestly below what the measurement resolves, yet
it moves the main parameter beyond the target. White noise and ``n_eff =
n`` are assumed: real residuals with correlation need larger effects.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .loop import DBIC_THRESHOLD, Z_MIN

__all__ = ["Limit", "sag_limits", "decay_limits", "record_sag_limits", "record_decay_limits",
           "E_TARGET", "ZETA_TARGET"]

#: accuracy targets of the main parameters after the loop (relative).
E_TARGET, ZETA_TARGET = 0.03, 0.05
Z95 = 1.959963984540054


@dataclass(frozen=True)
class Limit:
    """Detection limit of one effect (sizes in ``unit``; ``bias_*`` relative)."""

    name: str
    unit: str
    decisive: float
    material: float
    named: float
    bias_at_named: float
    size_at_target: float
    blind: bool

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _limit(name, unit, col, fixed, main_index, sigma, dk, target, to_unit=1.0,
           systematic=0.0, mimic=None) -> Limit:
    """Limits of one effect column ``col`` (n,) against the fitted columns ``fixed`` (n, m).

    ``systematic`` (residual unit): what the effect explains, ``a |s| / sqrt(n)``, must
    also exceed it (the loop's rule (c) with the measurement's systematic error) -- or,
    with ``mimic(signature) -> RMS`` (the part of a signature the systematic error's own
    shapes can form, :func:`matcal.diagnose.trackerror.mimicked_rms`), its square must
    exceed ``systematic`` times the mimicked RMS."""
    n = col.size
    coef, *_ = np.linalg.lstsq(fixed, col, rcond=None)
    sig = col - fixed @ coef
    s2 = float(sig @ sig) / sigma ** 2                  # chi^2 per unit size^2
    c = -float(coef[main_index])                        # bias of ln(main) per unit size
    cov = np.linalg.inv(fixed.T @ fixed) * sigma ** 2
    ci95 = Z95 * math.sqrt(cov[main_index, main_index])
    decisive = math.sqrt(max(abs(DBIC_THRESHOLD) + dk * math.log(n), Z_MIN ** 2) / s2)
    material = min(ci95 / abs(c) if c else math.inf, math.sqrt(n / s2))
    if systematic > 0:
        rms = sigma * math.sqrt(s2 / n)                 # explained RMS per unit size
        share = min(float(mimic(sig)) / rms, 1.0) if mimic is not None and rms > 0 else 1.0
        material = max(material, systematic * share / rms if rms > 0 else math.inf)
    named = max(decisive, material)
    at_target = target / abs(c) if c else math.inf
    return Limit(name, unit, decisive * to_unit, material * to_unit, named * to_unit,
                 abs(c) * named, at_target * to_unit, bool(at_target < named))


def sag_limits(spec, E: float, *, sigma_mm: float = 0.05, points_per_mm: float = 2.0,
               end_weight: float = 0.1, systematic_mm: float = 0.0,
               face_weight_mm: float = 0.0) -> list:
    """Detection limits of the sag effects for one photo of ``spec`` at modulus ``E`` (Pa).

    Sizes in the record's units: parallax as ``k - 1`` (1), clamp rotation and
    gravity tilt in deg, initial curvature in 1/mm. Columns from the sag fit's
    own Jacobian (rod model, :func:`matcal.fit.identify._view`), with the clamp
    face's angle term when ``face_weight_mm`` > 0 (its weight in the fit, mm/rad).
    """
    from ..fit.identify import SAG_EFFECTS_COMPARED, _view
    from .registry import REGISTRY
    L = spec.geometry.free_length_mm
    if spec.setup.test != "sag":
        spec = spec.replace(setup={"test": "sag", "clamp_side": "left"})
    cols, _ = _view(spec, E, L, points_per_mm, end_weight, face_weight_mm)
    fixed = np.column_stack([cols["lnE"], cols["offset_x_mm"], cols["offset_y_mm"]])
    out = []
    for name in SAG_EFFECTS_COMPARED:
        eff = REGISTRY[name]
        deg = eff.value_unit == "deg"
        out.append(_limit(name, "1" if name == "parallax" else eff.value_unit,
                          cols[eff.param.name], fixed, 0, sigma_mm, 1, E_TARGET,
                          math.degrees(1.0) if deg else 1.0, systematic_mm))
    return out


def decay_limits(f_hz: float, zeta: float, amplitude_mm: float, *, fps: float = 60.0,
                 duration_s: float = 8.0, sigma_mm: float = 0.05, mode2_hz: float | None = None,
                 mode2_zeta: float = 0.02, systematic_mm: float = 0.0) -> list:
    """Detection limits of the decay effects for one tip trace (mm, 1/mm, mm/s^2, ratio).

    A clean single-mode decay ``f_hz``, ``zeta`` from ``amplitude_mm``,
    sampled at ``fps`` for ``duration_s``; columns by finite differences of
    the diagnosis' own decay model (:class:`matcal.diagnose.effects.DecayDiagnosis`)
    at the null effect. ``mode2_hz`` defaults to 3.92 f (a hanging strip).
    """
    from .effects import DecayDiagnosis
    t = np.arange(0.0, duration_s, 1.0 / fps)
    base = {"offset_mm": 0.0, "amplitude_mm": amplitude_mm, "phase_rad": 0.0,
            "frequency_hz": f_hz, "damping_ratio": zeta}
    prob = DecayDiagnosis(t, np.zeros_like(t) + 1e-9 * np.cos(t), f0_hz=f_hz, zeta0=zeta)

    def col(p, key, h):
        up, dn = dict(p), dict(p)
        up[key] = p[key] + h
        dn[key] = p[key] - h
        return (prob.model(up) - prob.model(dn)) / (2 * h)

    scales = {"offset_mm": 1e-3, "amplitude_mm": 1e-3 * amplitude_mm, "phase_rad": 1e-4,
              "frequency_hz": 1e-5 * f_hz, "damping_ratio": 1e-3 * zeta}
    fixed = np.column_stack([col(base, k, h) for k, h in scales.items()])
    fixed[:, 4] *= zeta                                  # per unit ln(zeta): bias is relative
    f2 = mode2_hz or 3.92 * f_hz
    cases = (("air_drag", "1/mm", {"air_drag_per_mm": 0.0}, "air_drag_per_mm", 1e-5, 1),
             ("coulomb_friction", "mm/s^2", {"coulomb_mm_s2": 0.0}, "coulomb_mm_s2", 1e-3, 1),
             ("second_mode", "1", {"mode2_ratio": 0.0, "mode2_phase": 0.0, "mode2_hz": f2,
                                   "mode2_zeta": mode2_zeta}, "mode2_ratio", 1e-4, 4))
    from .trackerror import mimicked_rms
    clean = prob.model(base)

    def mimic(sig):                  # the tracker's error shapes on this decay's own motion
        return mimicked_rms(t, clean, fixed, sig)

    out = []
    for name, unit, extra, key, h, dk in cases:
        p = dict(base, **extra)
        out.append(_limit(name, unit, col(p, key, h), fixed, 4, sigma_mm, dk, ZETA_TARGET,
                          systematic=systematic_mm, mimic=mimic))
    return out


def record_sag_limits(spec, E: float, diag, *, points_per_view: int, end_weight: float,
                      systematic_mm: float = 0.0, face_weight_mm: float = 0.0) -> dict:
    """The sag record's detection limits and the E bias an undetected effect may leave.

    The limits of :func:`sag_limits` for this photo: the noise the diagnosis
    measured after the loop (its floor, with the resolution bound) inflated to the final residual's
    effective number of independent points (``sigma_eff = floor sqrt(n_view /
    n_eff)``, ``n_eff`` as the loop counts it: lag-1 correlation and
    correlation between frames, :func:`matcal.diagnose.loop._neff`), so that
    a correlated residual gets the larger limit it really has. An effect not
    named (nor listed ambiguous) may be present up to its ``named`` limit and
    then biases E by up to ``bias_at_named``; ``undetected`` is the largest
    such bias (one effect at a time, as the loop assumes), which the record's
    E uncertainty covers (:func:`matcal.diagnose.best.sag_result`).

    Returns
    -------
    dict
        ``{"sigma_mm", "n_eff", "n_view", "limits": {name: Limit.to_dict()},
        "undetected": {"name", "size", "unit", "E_bias"} or None}``.
    """
    from .loop import _neff
    L = float(spec.geometry.free_length_mm)
    trial = diag.after                  # the noise the final model leaves
    floor = float(diag.structure_after.noise_floor)
    n_eff = max(float(_neff(trial.segments)), 2.0)
    n_view = max(int(points_per_view), 12)
    sigma = floor * math.sqrt(max(n_view / n_eff, 1.0))
    lims = sag_limits(spec, E, sigma_mm=sigma, points_per_mm=n_view / L, end_weight=end_weight,
                      systematic_mm=systematic_mm, face_weight_mm=face_weight_mm)
    found = {e.name for e in diag.effects}
    found |= {n for a in getattr(diag, "ambiguous", ()) or () for n in a.get("names", ())}
    left = [lim for lim in lims if lim.name not in found and math.isfinite(lim.bias_at_named)]
    worst = max(left, key=lambda lim: lim.bias_at_named, default=None)
    return {"sigma_mm": sigma, "n_eff": n_eff, "n_view": n_view,
            "limits": {lim.name: lim.to_dict() for lim in lims},
            "undetected": None if worst is None else {
                "name": worst.name, "size": worst.named, "unit": worst.unit,
                "E_bias": worst.bias_at_named}}


def record_decay_limits(t_s, x, diag, mode2_hz: float | None = None,
                        systematic_mm: float = 0.0) -> dict:
    """The decay record's detection limits (:func:`decay_limits` for this trace).

    At the fitted frequency, damping ratio and initial amplitude, the trace's
    sampling rate and length, and the noise the final model leaves (its floor
    inflated to the residual's effective point count, as for the sag). An
    effect not named (nor listed ambiguous) may be present up to its ``named``
    limit and then biases the damping ratio by up to ``bias_at_named``
    (relative); ``undetected`` is the largest such bias, which the record's
    damping-ratio uncertainty covers (:func:`matcal.diagnose.best.decay_analysis`).

    Returns
    -------
    dict
        ``{"sigma_mm", "n_eff", "n_view", "limits": {name: Limit.to_dict()},
        "undetected": {"name", "size", "unit", "zeta_bias"} or None}``.
    """
    from .loop import _neff
    t = np.asarray(t_s, float)
    x = np.asarray(x, float)
    p = diag.after.params
    n = int(t.size)
    n_eff = max(float(_neff(diag.after.segments)), 2.0)
    sigma = float(diag.structure_after.noise_floor) * math.sqrt(max(n / n_eff, 1.0))
    fps = 1.0 / float(np.median(np.diff(t)))
    lims = decay_limits(float(p["frequency_hz"]), float(p["damping_ratio"]),
                        float(p["amplitude_mm"]), fps=fps, duration_s=float(np.ptp(t)) + 1 / fps,
                        sigma_mm=sigma, mode2_hz=mode2_hz, systematic_mm=systematic_mm)
    found = {e.name for e in diag.effects}
    found |= {n for a in getattr(diag, "ambiguous", ()) or () for n in a.get("names", ())}
    left = [lim for lim in lims if lim.name not in found and math.isfinite(lim.bias_at_named)]
    worst = max(left, key=lambda lim: lim.bias_at_named, default=None)
    return {"sigma_mm": sigma, "n_eff": n_eff, "n_view": n,
            "limits": {lim.name: lim.to_dict() for lim in lims},
            "undetected": None if worst is None else {
                "name": worst.name, "size": worst.named, "unit": worst.unit,
                "zeta_bias": worst.bias_at_named}}
