"""Four-phase gait of the jellyfish-like bell: the string-attachment motion.

A syringe moving sinusoidally pulls a string of constant length ``Ls`` tied to
the underside of the bell. The attachment point is prescribed (in r-z, mm,
relative to its rest position) in four phases of one cycle:

* contraction, ``0 <= tau < stc``:  ``X = Xc(tau)``, ``Y = Yc(tau)`` with
  ``theta(tau) = theta_i - (theta_i - theta_f) tau / Tp``  (``Tp = T/4``),
  ``Ys(tau) = Ys0 + S sin(2 pi tau / T)``,
  ``Xc = (-r0 + Ls sin theta) ramp(tau)``,  ``Yc = (Ls cos theta - Ys) ramp(tau)``;
* coasting, ``stc <= tau < stc + coast``: held at ``(Xc(stc), Yc(stc))``;
* relaxation, ``rst`` long: linear from the end-of-coast position back to 0;
* post-relaxation, ``prp`` long: held at 0.

``tau`` is the time inside the cycle, so every cycle starts and ends at the
rest position. The numbers ``Ys0 = 63.55 mm`` (syringe home position) and
``r0 = 35.4 mm`` (radial position of the attachment) are the thesis' gait
equations. The thesis gives no values for ``S``, ``Ls``, ``theta_i``,
``theta_f`` or the phase durations; the defaults below are assumptions:
``Ls = hypot(r0, Ys0)`` and ``theta_i = atan(r0 / Ys0)`` make the un-ramped
contraction start exactly at the rest position (the string from the syringe
end on the axis to the attachment point), ``S = 10 mm``, ``theta_f = 25 deg``,
``T = 2 s`` (``stc = T/4`` = the quarter period in which the syringe travels
its stroke), coast 0.1 s, relaxation 0.5 s, post-relaxation 0.4 s.

``ramp`` is the smooth start ``(1 - cos(pi tau / t_r)) / 2`` for
``tau < t_r`` (then 1), applied at the start of every cycle: the velocity
starts from zero instead of jumping to the syringe speed. Positions are
continuous at every phase boundary; velocities jump at the end of the
contraction and where the thesis' linear relaxation starts and ends (the
formulas are piecewise), which
:func:`string_motion` reports exactly (the velocity is the analytic
derivative inside each phase).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ..errors import InputError

__all__ = ["Gait", "string_motion", "phase_of", "PHASES"]

#: Phase names in cycle order.
PHASES = ("contraction", "coasting", "relaxation", "post-relaxation")

_R0_MM = 35.4     # thesis gait equations: radial offset of the attachment point (mm)
_YS0_MM = 63.55   # thesis gait equations: syringe home position (mm)


@dataclass(frozen=True)
class Gait:
    """Parameters of the four-phase gait (times in s, lengths in mm, angles in deg).

    Attributes
    ----------
    period_s : float
        ``T``: period of the syringe sine (``Tp = T/4`` sets the string-angle rate).
    stroke_mm : float
        ``S``: syringe stroke amplitude.
    string_mm : float or None
        ``Ls``: string length (None: ``hypot(r0, Ys0)``, exact rest start).
    theta_i_deg, theta_f_deg : float or None, float
        String angle to the vertical at the start / end of ``Tp``
        (None: ``atan(r0 / Ys0)``).
    contraction_s, coast_s, relaxation_s, post_s : float
        ``stc`` (None: ``T/4``), ``coast``, ``rst``, ``prp``.
    ramp_s : float or None
        Smooth-start duration ``t_r`` (None: ``stc / 4``), at most ``stc``.
    r0_mm, ys0_mm : float
        The thesis' constants 35.4 and 63.55 mm.
    """

    period_s: float = 2.0
    stroke_mm: float = 10.0
    string_mm: float | None = None
    theta_i_deg: float | None = None
    theta_f_deg: float = 25.0
    contraction_s: float | None = None
    coast_s: float = 0.1
    relaxation_s: float = 0.5
    post_s: float = 0.4
    ramp_s: float | None = None
    r0_mm: float = _R0_MM
    ys0_mm: float = _YS0_MM

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise InputError(f"gait: {f.name} must be a finite number, got {v!r}")
        put = lambda k, v: object.__setattr__(self, k, float(v))  # noqa: E731  (frozen defaults)
        if self.string_mm is None:
            put("string_mm", math.hypot(self.r0_mm, self.ys0_mm))
        if self.theta_i_deg is None:
            put("theta_i_deg", math.degrees(math.atan2(self.r0_mm, self.ys0_mm)))
        if self.contraction_s is None:
            put("contraction_s", self.period_s / 4)
        if self.ramp_s is None:
            put("ramp_s", self.contraction_s / 4)
        self._check()

    def _check(self):
        positive = ("period_s", "string_mm", "contraction_s", "relaxation_s", "ramp_s")
        for k in positive:
            if not getattr(self, k) > 0:
                raise InputError(f"gait: {k} must be > 0, got {getattr(self, k)}")
        for k in ("stroke_mm", "coast_s", "post_s"):
            if getattr(self, k) < 0:
                raise InputError(f"gait: {k} must be >= 0, got {getattr(self, k)}")
        if self.ramp_s > self.contraction_s:
            raise InputError(f"gait: ramp_s ({self.ramp_s}) must not exceed contraction_s "
                             f"({self.contraction_s})")
        for k in ("theta_i_deg", "theta_f_deg"):
            if not -90.0 < getattr(self, k) < 90.0:
                raise InputError(f"gait: {k} must be within (-90, 90) deg, got {getattr(self, k)}")
        x_end = self._contraction(np.array([self.contraction_s]))[0][0, 0]
        if not self.r0_mm + x_end > 0:
            raise InputError(f"gait: the attachment point would cross the axis (r = "
                             f"{self.r0_mm + x_end:.2f} mm at the end of contraction)")

    @classmethod
    def with_period(cls, period_s: float, **kw) -> "Gait":
        """The default gait stretched to the syringe period ``period_s``: every duration in the
        default's proportion to T (coast T/20, relaxation T/4, post-relaxation T/5; contraction T/4)."""
        if not (isinstance(period_s, (int, float)) and math.isfinite(period_s) and period_s > 0):
            raise InputError(f"gait: period_s must be > 0, got {period_s!r}")
        T = float(period_s)
        return cls(period_s=T, **{**dict(coast_s=T / 20, relaxation_s=T / 4, post_s=T / 5), **kw})

    @property
    def cycle_s(self) -> float:
        """Duration of one cycle ``stc + coast + rst + prp``, s."""
        return self.contraction_s + self.coast_s + self.relaxation_s + self.post_s

    @property
    def boundaries_s(self) -> np.ndarray:
        """Phase start times inside a cycle and the cycle end, (5,) s."""
        return np.cumsum([0.0, self.contraction_s, self.coast_s, self.relaxation_s, self.post_s])

    def _ramp(self, tau):
        s = np.clip(tau / self.ramp_s, 0.0, 1.0)
        r = 0.5 * (1.0 - np.cos(np.pi * s))
        dr = np.where(tau < self.ramp_s, 0.5 * np.pi / self.ramp_s * np.sin(np.pi * s), 0.0)
        return r, dr

    def _contraction(self, tau):
        """Un-held contraction functions: ((n, 2) Xc, Yc in mm, (n, 2) their rates in mm/s)."""
        T, Ls = self.period_s, self.string_mm
        ti, tf = np.radians(self.theta_i_deg), np.radians(self.theta_f_deg)
        dth = -(ti - tf) / (T / 4)
        th = ti + dth * tau
        ys = self.ys0_mm + self.stroke_mm * np.sin(2 * np.pi * tau / T)
        dys = self.stroke_mm * 2 * np.pi / T * np.cos(2 * np.pi * tau / T)
        r, dr = self._ramp(tau)
        bx, by = -self.r0_mm + Ls * np.sin(th), Ls * np.cos(th) - ys
        dbx, dby = Ls * np.cos(th) * dth, -Ls * np.sin(th) * dth - dys
        pos = np.stack([bx * r, by * r], axis=-1)
        vel = np.stack([dbx * r + bx * dr, dby * r + by * dr], axis=-1)
        return pos, vel


def phase_of(gait: Gait, t_s) -> np.ndarray:
    """Phase index (0-3, see :data:`PHASES`) at times ``t_s`` (any shape)."""
    tau = np.mod(np.asarray(t_s, float), gait.cycle_s)
    return np.clip(np.searchsorted(gait.boundaries_s, tau, side="right") - 1, 0, 3)


def string_motion(gait: Gait, t_s) -> tuple[np.ndarray, np.ndarray]:
    """Displacement and velocity of the string-attachment point.

    Parameters
    ----------
    gait : Gait
    t_s : float or (n,) ndarray, s
        Time since the start of the gait (t < 0 is treated as rest).

    Returns
    -------
    disp_mm : (2,) or (n, 2) ndarray, mm
        (r, z) displacement from the rest position.
    vel_mm_s : (2,) or (n, 2) ndarray, mm/s
        Its time derivative (analytic, one-sided at the phase boundaries:
        the value of the phase that starts there).
    """
    t = np.asarray(t_s, float)
    scalar = t.ndim == 0
    t = np.atleast_1d(t)
    tau = np.mod(t, gait.cycle_s)
    b = gait.boundaries_s
    ph = phase_of(gait, tau)
    pos = np.zeros(t.shape + (2,))
    vel = np.zeros(t.shape + (2,))
    end, _ = gait._contraction(np.array([gait.contraction_s]))
    c = ph == 0
    pos[c], vel[c] = gait._contraction(tau[c])
    pos[ph == 1] = end[0]
    rel = ph == 2
    s = (tau[rel] - b[2]) / gait.relaxation_s      # 0 -> 1 over the relaxation
    pos[rel] = end[0] * (1.0 - s)[:, None]
    vel[rel] = -end[0] / gait.relaxation_s
    pos[t < 0], vel[t < 0] = 0.0, 0.0
    return (pos[0], vel[0]) if scalar else (pos, vel)
