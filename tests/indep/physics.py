"""Physics of the independent scenes: sag shapes (own elastica or matcal's FE) and decay motion.

Decay: the hanging strip's static shape and its first two prestressed modes
come from ``matcal.solid`` (FE); the modal coordinates are integrated here.
q1 and q2 are the modes' tip swings (mm); mode 1 carries the lumped
amplitude-dependent terms of the contract,

    q1'' + 2 zeta1 w1 q1' + w1^2 q1 + c_d |q1'| q1' + mu tanh(q1' / v_eps) = 0,

mode 2 is a free damped sinusoid. Shapes are superposed on the static
mid-line and re-made inextensible (each segment keeps its static length
along the superposed direction), so the tip rises as it swings.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from .effects import Effect
from .elastica import heavy_elastica

__all__ = ["sag_shape", "creep_modulus", "DecayMotion", "decay_motion", "CREEP_TAU_S"]

#: retardation time of the creep law, s (>> a video: nearly linear compliance growth)
CREEP_TAU_S = 20.0


def creep_modulus(E: float, rate: float, t_s: float) -> float:
    """E(t) = E / (1 + Delta (1 - exp(-t/tau))), Delta = rate * tau (initial rate = rate)."""
    return E / (1.0 + rate * CREEP_TAU_S * (1.0 - math.exp(-t_s / CREEP_TAU_S)))


def sag_shape(spec, E: float, effect: Effect | None = None, t_s: float = 0.0,
              physics: str = "elastica"):
    """(s_mm (n,), xy_mm (n, 2)) of the sag at time ``t_s`` (lab frame, gravity-aligned).

    ``physics="fe"`` takes the shape from ``matcal.solid`` (clean and
    initial-curvature cases only).
    """
    g, m = spec.geometry, spec.material
    name, val = (effect.name, effect.value) if effect is not None else (None, 0.0)
    if name == "creep":
        E = creep_modulus(E, val, t_s)
    if physics == "fe":
        from matcal.solid import StripModel, solve_static
        if name not in (None, "creep", "initial_curvature", "parallax", "gravity_tilt"):
            raise ValueError(f"physics='fe' does not model {name}")
        k0 = val * 1e3 if name == "initial_curvature" else 0.0
        st = solve_static(StripModel.from_specimen(spec, kappa0_per_m=k0), E)
        return np.asarray(st.s_mm), np.asarray(st.centerline_mm)
    sh = heavy_elastica(g.free_length_mm, g.thickness_mm, E, m.density_kg_m3, m.poisson,
                        plane_strain=spec.plane == "strain",
                        theta_root=math.radians(val) if name == "clamp_rotation" else 0.0,
                        kappa0_per_mm=val if name == "initial_curvature" else 0.0,
                        taper=val if name == "thickness_taper" else 0.0)
    return sh.s_mm, sh.xy_mm


class DecayMotion:
    """Mid-lines of a released hanging strip at any time (lab frame, mm).

    Attributes: ``s_mm``, ``static_mm`` (n, 2), ``modes`` (2, n, 2) per mm of tip
    swing, ``f_hz`` (2,), ``zeta`` (2,), ``share`` (2,), ``A0``, ``info`` (dict).
    """

    def __init__(self, spec, E, zeta1=None, rayleigh=None, release_mm=10.0,
                 effect: Effect | None = None, duration_s=6.0):
        from matcal.solid import StripModel, modal_analysis

        md = modal_analysis(StripModel.from_specimen(spec), E, n_modes=2)
        self.s_mm = np.asarray(md.static.s_mm, float)
        self.static_mm = np.asarray(md.static.centerline_mm, float)
        self.modes = np.stack([sh / sh[-1, 0] for sh in md.shapes_mm])
        self.f_hz = np.asarray(md.frequencies_hz, float)
        self.share = np.asarray(md.material_share, float)
        w = 2 * np.pi * self.f_hz
        if rayleigh is None:
            z1 = 0.01 if zeta1 is None else float(zeta1)
            rayleigh = (2 * w[0] * z1 * 0.5, 2 * z1 * 0.5 / (self.share[0] * w[0]))
        a, b = rayleigh
        self.alpha, self.beta = float(a), float(b)
        self.zeta = a / (2 * w) + b * self.share * w / 2
        self.A0, self.effect = float(release_mm), effect
        name, val = (effect.name, effect.value) if effect is not None else (None, 0.0)
        cd = val if name == "air_drag" else 0.0
        mu = val if name == "coulomb_friction" else 0.0
        self.r2 = val if name == "second_mode" else 0.0
        self.harm = val if name == "harmonic_2f1" else 0.0
        z1, w1 = self.zeta[0], w[0]
        veps = 1e-3 * w1 * self.A0

        def rhs(t, y):
            q, v = y
            return [v, -2 * z1 * w1 * v - w1 * w1 * q - cd * abs(v) * v - mu * math.tanh(v / veps)]

        self._q1 = solve_ivp(rhs, (0.0, duration_s + 0.1), [self.A0, 0.0], method="LSODA",
                             rtol=1e-10, atol=1e-10 * self.A0, dense_output=True).sol
        self.w = w
        self.info = {"frequencies_hz": self.f_hz.tolist(), "material_share": self.share.tolist(),
                     "zeta": self.zeta.tolist(), "alpha_1_s": self.alpha, "beta_s": self.beta,
                     "release_mm": self.A0, "air_drag_1_mm": cd, "coulomb_mm_s2": mu,
                     "second_mode_ratio": self.r2, "harmonic_2f1_mm": self.harm,
                     "coulomb_smoothing_mm_s": veps}

    def q(self, t):
        """(q1, q2) tip swings of the modes at times t (mm)."""
        t = np.atleast_1d(np.asarray(t, float))
        q1 = self._q1(t)[0]
        z2, w2 = self.zeta[1], self.w[1]
        wd = w2 * math.sqrt(1 - z2 * z2)
        q2 = self.r2 * self.A0 * np.exp(-z2 * w2 * t) * (
            np.cos(wd * t) + z2 / math.sqrt(1 - z2 * z2) * np.sin(wd * t))
        return q1, q2

    def centerline(self, t: float) -> np.ndarray:
        """(n, 2) inextensible mid-line at time t."""
        q1, q2 = (float(v[0]) for v in self.q(t))
        c = self.static_mm + q1 * self.modes[0] + q2 * self.modes[1]
        if self.harm:
            c = c + self.harm * (q1 / self.A0) ** 2 * self.modes[0]
        seg = np.diff(c, axis=0)
        seg /= np.linalg.norm(seg, axis=1, keepdims=True)
        l0 = np.linalg.norm(np.diff(self.static_mm, axis=0), axis=1)
        return np.vstack([c[:1], c[0] + np.cumsum(seg * l0[:, None], axis=0)])


def decay_motion(spec, E, **kw) -> DecayMotion:
    return DecayMotion(spec, E, **kw)
