"""Is the named effect the explanation? Two physical checks beyond the residual.

A refit can lower the residual without being the explanation. Before an
effect is named, the loop (:mod:`matcal.diagnose.loop`) asks of it what the
physics of the set-up demands:

- **decay** -- the change of frequency with amplitude an effect claims
  (``backbone``) must show in the measured cycle-by-cycle backbone
  (:func:`resolved`);
- **sag** -- one strip has one modulus: with the effect in the model, the
  root, middle and tip parts of the strip must imply the same E
  (:func:`split_modulus`).

Decay: the measured backbone resolves the effect's own signature
-----------------------------------------------------------------
An amplitude-dependent decay effect (``air_drag``, ``coulomb_friction``,
``backbone``) is a physical claim about how the decay's *local* damping ratio
and frequency depend on the amplitude ``A``: cycle-averaged, the envelope
obeys ``-dA/dt = zeta w A + b A^2 + f + rate(A)`` and the phase runs at
``w_d (1 + dfreq(A))`` (:mod:`matcal.diagnose.decayterms`), so the effect adds

    d_zeta(A) = (b A^2 + f + rate(A)) / (w A),     d_f(A) = f_d dfreq(A)

to the equivalent damping ratio and the frequency at amplitude ``A``. The
record shows that dependence as its measured backbone (cycle by cycle,
:func:`matcal.fit.cycles.signal_backbone`). A global refit of the whole
trace can lower its residual by a trend far below what the cycle-by-cycle
analysis resolves -- e.g. a phase drift over the record from a close mode's
beat or a slow drift, which a global fit cannot tell from a frequency that
depends on amplitude. Such a claim does not *matter*: the effect's own
signature must stand out of the measured backbone.

:func:`resolved` fits the effect's predicted shape to the measured backbone,
``y(A) = c + s g(A)`` with ``g`` the predicted ``d_zeta`` or ``d_f`` and one
scale ``s`` (``s = 1`` is the effect as the refit found it), weighted least
squares over backbone points from non-overlapping windows with variance
``~ 1/A^2`` (the per-cycle estimates' noise is the measurement noise over
the amplitude). The change is resolved when it is larger than its 95 %
uncertainty on the backbone, ``1.96 se(s) < 1``. The gate is the
frequency: an effect that claims a change of frequency with amplitude
(``backbone``) must show it in the cycle-by-cycle frequency. Damping-only
effects (``air_drag``, ``coulomb_friction``) are not gated -- the global fit
resolves a damping trend far better than 5-extremum local fits do (a drag
2.5 times its decisive limit on a 60 fps video is below the local
resolution, yet moves zeta by 7 %) -- but their numbers are reported.

Sag: one strip, one modulus
---------------------------
A sag photo offers the same material at different loads: the bending moment
falls from its largest value at the root to zero at the tip. When the model
is right, the modulus the root part of the centerline implies equals the one
the tip part implies. An effect outside the vocabulary -- a thickness taper
is the typical one: the stiffness ``E h(s)^3`` changes along the strip --
leaves the two parts disagreeing, and a vocabulary effect that lowers the
residual without being the explanation (a stress-free curvature standing in
for a taper) does not make them agree; it typically turns the disagreement
round (the curvature's refit overshoots on the lightly loaded tip part).

:func:`split_modulus` linearises the fit at its optimum (the problem's own
Jacobian, no new solve): ln E and the offsets are refitted on the points of
each of three equal arc-length parts (root, middle, tip), every other
parameter (the effect's included) held at the fitted value, each part with
its own residual variance; their chi^2 about the weighted mean (2 degrees of
freedom) measures the disagreement. One split point is not enough: a
stand-in effect can make two halves agree while the middle disagrees. The
loop applies it where the refit still leaves structure: an effect that
leaves ``p < CONSISTENCY_P`` is not a consistent explanation and is not
named (``diagnosis.inconsistent``; ``unexplained_structure`` true). A refit
that leaves a white residual is asked too (a stand-in effect can flatten
the residual of a short, steeply hanging strip to the noise while its parts
still need moduli 5 % apart), each part's variance its own residual's, and
at least the floor's when the refit's residual lies below the noise floor.
"""
from __future__ import annotations

import math

import numpy as np

from . import registry

__all__ = ["backbone_points", "predicted_change", "resolved", "split_modulus", "SPLIT_PARTS",
           "CONSISTENCY_P", "Z95"]


#: two-sided 95 % normal quantile.
Z95 = 1.959963984540054
#: backbone points are local fits over 2 * HALF_WINDOW + 1 extrema (matcal.fit.cycles).
HALF_WINDOW = 2


def backbone_points(t_s: np.ndarray, x: np.ndarray, f_hz: float) -> dict | None:
    """Measured backbone of a one-mode signal on non-overlapping windows.

    Windows of ``2 HALF_WINDOW + 1`` extrema, or of 3 when a short record gives
    fewer than 6 such windows. Returns ``{"amplitude", "frequency_hz",
    "damping_ratio"}`` ((m,) ndarrays) and ``half_window``, or None when fewer
    than 6 independent points exist.
    """
    from ..fit.cycles import signal_backbone

    x = np.asarray(x, float)
    for hw in range(HALF_WINDOW, 0, -1):     # a short record: shorter windows, still disjoint
        bb = signal_backbone(np.asarray(t_s, float), x - np.median(x), f_hz, half_window=hw)
        step = 2 * hw + 1
        a, f, z = bb.amplitude[::step], bb.frequency_hz[::step], bb.damping_ratio[::step]
        ok = np.isfinite(a) & np.isfinite(f) & np.isfinite(z) & (a > 0)
        if ok.sum() >= 6:
            return {"amplitude": a[ok], "frequency_hz": f[ok], "damping_ratio": z[ok],
                    "half_window": hw}
    return None


def predicted_change(name: str, p: dict, amplitude: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(d_zeta(A), d_f(A) in Hz) that effect ``name`` with the fitted parameters ``p`` adds."""
    fd, z = p["frequency_hz"], p["damping_ratio"]
    w = 2 * math.pi * fd / math.sqrt(max(1 - z * z, 1e-12))
    h = registry.hook(name)(p, w)
    A = np.asarray(amplitude, float)
    rate = h.get("drag_b", 0.0) * A * A + h.get("fric_f", 0.0)
    if "rate" in h:
        rate = rate + np.asarray(h["rate"](A), float)
    dz = rate / (w * A)
    df = fd * np.asarray(h["dfreq"](A), float) if "dfreq" in h else np.zeros_like(A)
    return dz, df


def _scale_stderr(y: np.ndarray, g: np.ndarray, wgt: np.ndarray) -> float:
    """stderr of ``s`` in the weighted fit ``y = c + s g`` (inf when ``g`` is flat)."""
    if not np.ptp(g) > 0:
        return math.inf
    sw = np.sqrt(wgt)
    M = np.column_stack([np.ones_like(g), g]) * sw[:, None]
    coef, *_ = np.linalg.lstsq(M, y * sw, rcond=None)
    r = y * sw - M @ coef
    dof = max(y.size - 2, 1)
    try:
        cov = float(r @ r) / dof * np.linalg.inv(M.T @ M)
    except np.linalg.LinAlgError:
        return math.inf
    return float(math.sqrt(max(cov[1, 1], 0.0)))


def resolved(name: str, p: dict, points: dict | None) -> dict:
    """Does the measured backbone ``points`` resolve effect ``name`` (parameters ``p``)?

    Returns ``{"resolved", "gate", "damping_ratio", "frequency_hz"}``: per quantity
    the predicted change over the measured amplitudes (``change``) and its
    95 % resolution on the backbone (``resolution`` = 1.96 se(s) x change),
    and their ratio. Without a measured backbone the check cannot speak: a
    damping-only effect is ``resolved``, a claimed change of frequency is not.
    """
    if points is None:
        # the check cannot speak; a claimed change of frequency with amplitude is then not
        # shown by the measurement (the global fit alone cannot tell it from a phase drift)
        a = np.linspace(0.3, 1.0, 8) * float(p.get("amplitude_mm", 1.0))
        claims = bool(np.ptp(predicted_change(name, p, a)[1]) > 0)
        return {"resolved": not claims, "gate": "frequency_hz" if claims else None,
                "reason": "no measured backbone"}
    A = points["amplitude"]
    dz, df = predicted_change(name, p, A)
    wgt = (A / A.max()) ** 2
    out = {}
    for key, g in (("damping_ratio", dz), ("frequency_hz", df)):
        change = float(np.ptp(g))
        se = _scale_stderr(points[key], g, wgt)
        res = Z95 * se * change if math.isfinite(se) else math.inf
        ratio = change / res if res > 0 else (math.inf if change > 0 else 0.0)
        out[key] = {"change": change, "resolution": res, "ratio": ratio}
    # the gate: a claimed change of frequency with amplitude must show in the
    # cycle-by-cycle frequency; a damping-only effect is judged by the global fit
    claims_frequency = bool(np.ptp(df) > 0)
    out["gate"] = "frequency_hz" if claims_frequency else None
    out["resolved"] = bool(out["frequency_hz"]["ratio"] > 1.0) if claims_frequency else True
    return out


#: parts of equal arc length the centerline is split into (root, middle, tip).
SPLIT_PARTS = 3
#: chi^2 p-value below which the parts' moduli disagree (the loop's 3-sigma, two-sided).
CONSISTENCY_P = 0.0027


def split_modulus(problem, fit, parts: int = SPLIT_PARTS, floor: float = 0.0) -> dict | None:
    """E of consecutive parts of the centerline(s) along the arc length, and their chi^2.

    Parameters
    ----------
    problem : matcal.fit.modulus.SagProblem
    fit : matcal.fit.modulus.SagFit
        A fit of ``problem`` (its optimum ``x``, ``names``).
    parts : int
        Number of equal arc-length parts of each frame (root first).
    floor : float
        Noise floor of the centerline, mm: each part's residual variance is taken
        at least ``floor^2`` (a residual smoothed below what the measurement
        resolves does not make the parts' moduli more precise than that).

    Returns
    -------
    dict or None
        ``{"E_parts" (Pa, root first), "stderr_parts" (relative), "chi2", "dof",
        "p"}``: chi^2 of ln E about its weighted mean; None when a part has too
        few points to determine E.
    """
    from scipy.stats import chi2 as chi2_dist

    names = list(fit.names)
    r, J, _ = problem.residual_jacobian(fit.x, names)
    free = [i for i, n in enumerate(names) if n == "lnE" or n.startswith("offset")]
    s = np.concatenate([m.s_mm / float(np.max(m.s_mm)) for m in problem.meas])
    w2 = np.concatenate([np.asarray(w, float) ** 2 for w in problem.w])
    lnE, se = [], []
    for k in range(parts):
        sel = (s >= k / parts) & ((s < (k + 1) / parts) if k < parts - 1 else (s <= 1.0))
        idx = np.flatnonzero(sel)
        if idx.size < len(free) + 5:
            return None
        A, b = J[idx][:, free], -r[idx]
        step, *_ = np.linalg.lstsq(A, b, rcond=None)
        res = b - A @ step
        s2 = max(float(res @ res) / (idx.size - len(free)), floor ** 2 * float(np.mean(w2[idx])))
        try:
            var = s2 * float(np.linalg.inv(A.T @ A)[0, 0])
        except np.linalg.LinAlgError:
            return None
        if not (var > 0 and math.isfinite(var)):
            return None
        lnE.append(float(fit.x[0] + step[0]))
        se.append(math.sqrt(var))
    lnE, se = np.array(lnE), np.array(se)
    w = 1.0 / se ** 2
    mean = float(np.sum(w * lnE) / np.sum(w))
    chi2 = float(np.sum(w * (lnE - mean) ** 2))
    return {"E_parts": [math.exp(v) for v in lnE], "stderr_parts": se.tolist(), "chi2": chi2,
            "dof": parts - 1, "p": float(chi2_dist.sf(chi2, parts - 1))}
