"""The ``backbone`` effect: frequency and damping ratio as smooth functions of amplitude.

A weakly nonlinear mode decays along its *backbone*: its frequency and its
damping ratio change with the amplitude ``A`` of the swing. Two physical
sources matter for matcal's decays:

- **microslip in a joint or at a clamp** (the real LMS record of
  shared/reference/real: a jointed structure): the slipping area grows with
  the amplitude, so the stiffness falls (softening, the frequency rises as
  the decay proceeds) and the damping grows with amplitude, roughly as a
  power of ``A`` (Iwan/Segalman joints: dissipation per cycle ``~ A^(2+n)``,
  ``0 < n <= 1``);
- **geometric nonlinearity** of a large swing (a hanging strip, a Duffing
  oscillator: ``f(A) = f0 (1 + 3 k3 A^2 / (8 k1))``, exponent 2).

The model extension, in the cycle-averaged single-mode decay of
:mod:`matcal.diagnose.decayterms` (``x = c + A(t) cos(phase(t))``)::

    zeta(A) = zeta_0 + zeta_1 (A / A_0)^n        -dA/dt = zeta(A) w A
    f(A)    = f_0 (1 + kappa (A / A_0)^n)         dphase/dt = 2 pi f(A)

with ``A_0`` the fitted initial amplitude, ``zeta_0`` and ``f_0`` the fit's
``damping_ratio`` and ``frequency_hz`` (the small-amplitude, linear values:
what the record reports as the amplitude-independent part),
``backbone_shift`` = ``kappa`` (relative frequency change at ``A_0``, the
headline value: < 0 softening), ``backbone_damping`` = ``zeta_1`` >= 0
(damping ratio added at ``A_0``) and ``backbone_exponent`` = ``n`` in
[0.25, 3]. One exponent for both: in a microslipping joint the stiffness
lost and the energy dissipated come from the same slipped area, so both
scale with the same power of the amplitude (Segalman's joint model:
``1 + chi``); a Duffing spring with amplitude-independent damping is
``n = 2``, ``zeta_1 = 0``. A record whose damping and frequency follow
different powers is fitted with a compromise exponent. (Two free exponents
were tried on the LMS record: the damping exponent then trades off against
``zeta_0`` and drives it to zero -- a linear damping the record cannot
determine; docs/closing-the-loop.md.)

Signature (what separates it from its look-alikes): the measured backbone's
frequency changes monotonically with amplitude and its damping ratio falls
as the amplitude falls. Coulomb friction has the opposite damping trend
(its equivalent ``zeta = 2 mu / (pi w^2 A)`` rises as ``A`` falls) and no
frequency change; air drag has ``p = 1`` and no frequency change.

:func:`backbone` is the registry's model hook (its ``"closed"`` entry, the
closed form :func:`envelope_phase`, is used when no other effect adds a rate
term; with drag or friction the model integrates); :func:`backbone_start` the
start values from the measured backbone, so the refit starts in the basin
of the frequency sweep (a sweep of several cycles of phase over the record
is far outside the plain fit's basin).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["backbone", "backbone_start", "envelope_phase", "PARAMS", "MAX_SHIFT"]

#: the effect's parameters, in registry order (headline first).
PARAMS = ("backbone_shift", "backbone_damping", "backbone_exponent")
#: largest |relative frequency change| over a decay that is still a weakly
#: nonlinear backbone of one mode (the averaged single-mode model's premise).
MAX_SHIFT = 0.1


def backbone(p: dict, w: float) -> dict:
    """Model hook: ``{"rate": A -> extra -dA/dt, "dfreq": A -> relative frequency change}``.

    Parameters
    ----------
    p : dict
        The decay fit's parameters, with ``amplitude_mm`` (A_0, signal unit)
        and the three ``backbone_*`` parameters (:data:`PARAMS`).
    w : float
        Linear angular frequency, rad/s.
    """
    a0 = max(float(p["amplitude_mm"]), 1e-300)
    kappa, z1, n = p["backbone_shift"], p["backbone_damping"], p["backbone_exponent"]
    return {"rate": lambda A: z1 * w * A * (A / a0) ** n,
            "dfreq": lambda A: kappa * (A / a0) ** n,
            "closed": lambda t, amp0, a, wd: envelope_phase(t, amp0, a, z1 * w, n, kappa, wd,
                                                            a0)}


def envelope_phase(t, amp0: float, a: float, g: float, n: float, kappa: float, wd: float,
                   a_ref: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form envelope and phase of the backbone alone (no other rate terms).

    ``dA/dt = -a A - g A (A/a_ref)^n`` (a Bernoulli equation) and
    ``dphase/dt = wd (1 + kappa (A/a_ref)^n)`` from ``A(0) = amp0``, phase 0::

        u = (A/a_ref)^n = (amp0/a_ref)^n e^{-n a t} / (1 + g' E),  E = (1 - e^{-n a t}) / a
        phase = wd t + wd kappa (amp0/a_ref)^n ln(1 + g' E) / (n g')

    with ``g' = g (amp0/a_ref)^n`` (limits ``a -> 0``: ``E = n t``; ``g' -> 0``:
    ``ln(1 + g' E)/g' = E``). ``t`` (m,) s from the start; returns (A, phase) (m,).
    """
    t = np.asarray(t, float)
    u0 = (amp0 / a_ref) ** n if a_ref > 0 else 1.0
    gp = g * u0
    E = -np.expm1(-n * a * t) / a if a * max(float(t.max(initial=0.0)), 1e-300) > 1e-12 else n * t
    gE = gp * E
    A = amp0 * np.exp(-a * t) * np.exp(-np.log1p(gE) / n)
    L = np.log1p(gE) / (n * gp) if gp > 1e-300 else E / n
    return A, wd * t + wd * kappa * u0 * L


def backbone_start(t_s: np.ndarray, x: np.ndarray, vals: dict) -> dict:
    """Start values from the signal's measured backbone (cycle-by-cycle f and zeta vs A).

    Straight-line fits (exponent 1) of the backbone's frequency and damping
    ratio against ``A / A_0`` give ``f_0``, ``kappa``, ``zeta_0`` and
    ``zeta_1``; ``vals`` holds the current start (``frequency_hz``,
    ``amplitude_mm``, ...). Returns the values to update, {} when the
    signal has too few cycles for a backbone.
    """
    from ..fit.trace import signal_backbone

    bb = signal_backbone(t_s, x, vals["frequency_hz"])
    if bb.amplitude.size < 6:
        return {}
    u = bb.amplitude / max(float(vals["amplitude_mm"]), 1e-300)
    M = np.column_stack([np.ones_like(u), u])
    (f0, df), *_ = np.linalg.lstsq(M, bb.frequency_hz, rcond=None)
    (z0, z1), *_ = np.linalg.lstsq(M, bb.damping_ratio, rcond=None)
    if not (f0 > 0 and all(math.isfinite(v) for v in (f0, df, z0, z1))):
        return {}
    z1 = max(float(z1), 0.0)
    z0 = max(float(z0), 1e-5)
    return {"frequency_hz": float(f0), "damping_ratio": z0,
            "backbone_shift": float(np.clip(df / f0, -0.25, 0.25)),
            "backbone_damping": z1, "backbone_exponent": 1.0}
