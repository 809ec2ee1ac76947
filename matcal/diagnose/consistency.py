"""One strip, one modulus: is E consistent along the strip once an effect is added?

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
named (``diagnosis.inconsistent``; ``unexplained_structure`` true).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["split_modulus", "SPLIT_PARTS", "CONSISTENCY_P"]

#: parts of equal arc length the centerline is split into (root, middle, tip).
SPLIT_PARTS = 3
#: chi^2 p-value below which the parts' moduli disagree (the loop's 3-sigma, two-sided).
CONSISTENCY_P = 0.0027


def split_modulus(problem, fit, parts: int = SPLIT_PARTS) -> dict | None:
    """E of consecutive parts of the centerline(s) along the arc length, and their chi^2.

    Parameters
    ----------
    problem : matcal.fit.modulus.SagProblem
    fit : matcal.fit.modulus.SagFit
        A fit of ``problem`` (its optimum ``x``, ``names``).
    parts : int
        Number of equal arc-length parts of each frame (root first).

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
    lnE, se = [], []
    for k in range(parts):
        sel = (s >= k / parts) & ((s < (k + 1) / parts) if k < parts - 1 else (s <= 1.0))
        idx = np.flatnonzero(sel)
        if idx.size < len(free) + 5:
            return None
        A, b = J[idx][:, free], -r[idx]
        step, *_ = np.linalg.lstsq(A, b, rcond=None)
        res = b - A @ step
        s2 = float(res @ res) / (idx.size - len(free))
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
