"""Model hooks of the decay effects, and the single-mode decay model they extend.

The plain model of a free decay is one damped mode,
``x(t) = c + A(t) cos(phase(t))`` with ``dA/dt = -zeta w A`` and
``dphase/dt = w_d``. Each decay effect of the registry
(:mod:`matcal.diagnose.registry`) names a hook here (or in its own module)
``hook(p, omega_rad_s) -> dict`` that returns its contributions, for the
modal equation ``q'' + 2 zeta w q' + w^2 q + c_d |q'| q' + mu sign(q') = 0``
averaged over a cycle:

- ``air_drag``: ``{"drag_b": (4 / 3 pi) c_d w}`` (``-dA/dt`` gains ``b A^2``);
- ``coulomb_friction``: ``{"fric_f": 2 mu / (pi w)}`` (a constant term);
- ``second_mode``: ``{"add": f(t, A0)}``, a second damped sinusoid;
- a hook may also return ``"rate"`` (callable ``A -> extra -dA/dt``) and
  ``"dfreq"`` (callable ``A -> relative change of the frequency``): the
  model then integrates ``A`` and the phase numerically (up to ``A = 0``),
  unless the hook also gives ``"closed"`` (callable ``(t, A0, a, w_d) ->
  (A, phase)``, its exact solution) and no other effect adds a rate term.

:func:`decay_signal` composes the contributions; :func:`decay_envelope`
has the closed forms of the drag/friction envelopes.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["air_drag", "coulomb_friction", "second_mode", "decay_envelope", "decay_signal"]


def air_drag(p: dict, w: float) -> dict:
    """Quadratic drag ``c_d |q'| q'``: cycle-averaged ``-dA/dt += (4/3pi) c_d w A^2``."""
    return {"drag_b": 4.0 * p["air_drag_per_mm"] * w / (3 * math.pi)}


def coulomb_friction(p: dict, w: float) -> dict:
    """Dry friction ``mu sign(q')``: cycle-averaged ``-dA/dt += 2 mu / (pi w)``."""
    return {"fric_f": 2.0 * p["coulomb_mm_s2"] / (math.pi * w)}


def second_mode(p: dict, w: float) -> dict:
    """A second damped sinusoid, amplitude ``mode2_ratio`` times the first mode's."""
    def add(t, a0):
        w2 = 2 * math.pi * p["mode2_hz"]
        return p["mode2_ratio"] * a0 * np.exp(-p["mode2_zeta"] * w2 * t) * \
            np.cos(w2 * t + p["mode2_phase"])
    return {"add": add}


def decay_envelope(t, A0, a, drag_b=0.0, fric_f=0.0):
    """Envelope of ``dA/dt = -a A - b A^2 - f`` from ``A(0) = A0`` (closed forms; 0 after stop)."""
    t = np.asarray(t, float)
    if drag_b == 0.0 and fric_f == 0.0:
        return A0 * np.exp(-a * t)
    if fric_f == 0.0:
        e = np.exp(-a * t)
        return a * A0 * e / (a + drag_b * A0 * (1.0 - e)) if a > 0 else A0 / (1 + drag_b * A0 * t)
    if drag_b == 0.0:
        A = (A0 + fric_f / a) * np.exp(-a * t) - fric_f / a if a > 0 else A0 - fric_f * t
        return np.maximum(A, 0.0)
    from scipy.integrate import solve_ivp
    sol = solve_ivp(lambda _t, y: -a * y - drag_b * y * y - fric_f, (t.min(), t.max()), [A0],
                    t_eval=t, rtol=1e-9, atol=1e-12, method="LSODA")
    return np.maximum(sol.y[0], 0.0) if sol.success else np.full_like(t, np.nan)


def decay_signal(t, p: dict, parts) -> np.ndarray:
    """The single-mode decay with the effects' contributions ``parts`` (list of hook dicts).

    Parameters
    ----------
    t : (n,) ndarray, s from the first sample
    p : dict
        ``offset_mm``, ``amplitude_mm``, ``phase_rad``, ``frequency_hz`` (damped),
        ``damping_ratio`` and the effects' parameters.
    parts : sequence of dict
        What each hook returned.

    Returns
    -------
    (n,) ndarray, the signal's unit
    """
    fd, z = p["frequency_hz"], p["damping_ratio"]
    w = 2 * math.pi * fd / math.sqrt(max(1 - z * z, 1e-12))
    b = sum(c.get("drag_b", 0.0) for c in parts)
    f = sum(c.get("fric_f", 0.0) for c in parts)
    rates = [c["rate"] for c in parts if "rate" in c]
    dfreq = [c["dfreq"] for c in parts if "dfreq" in c]
    a0 = p["amplitude_mm"]
    closed = [c["closed"] for c in parts if "closed" in c]
    if len(closed) == 1 and len(rates) <= 1 and len(dfreq) <= 1 and b == 0.0 and f == 0.0:
        A, phase = closed[0](t, a0, z * w, 2 * math.pi * fd)   # the hook's own closed form
    elif rates or dfreq:
        A, phase = _integrate(t, a0, z * w, b, f, rates, dfreq, 2 * math.pi * fd)
    else:
        A, phase = decay_envelope(t, a0, z * w, b, f), 2 * math.pi * fd * t
    y = p["offset_mm"] + A * np.cos(phase + p["phase_rad"])
    for c in parts:
        if "add" in c:
            y = y + c["add"](t, a0)
    return y


def _integrate(t, a0, a, b, f, rates, dfreq, wd):
    from scipy.integrate import solve_ivp

    def rhs(_t, y):
        A = max(y[0], 0.0)
        dA = -a * A - b * A * A - f - sum(r(A) for r in rates)
        return [dA if A > 0 else 0.0, wd * (1.0 + sum(d(A) for d in dfreq))]
    def stop(_t, y):                     # friction brings A to 0: the swing ends there
        return y[0]
    stop.terminal, stop.direction = True, -1
    sol = solve_ivp(rhs, (float(t[0]), float(t[-1])), [a0, 0.0], t_eval=t, rtol=1e-8,
                    atol=1e-10, method="LSODA", events=stop)
    if not sol.success:
        return np.full_like(t, np.nan), np.zeros_like(t)
    m = sol.t.size
    A, phase = np.zeros_like(t), np.full_like(t, sol.y[1][-1] if m else 0.0)
    A[:m], phase[:m] = np.maximum(sol.y[0], 0.0), sol.y[1]
    return A, phase
