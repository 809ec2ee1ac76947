"""Test planning: which overhang (sag) and free length (decay) determine E and damping best.

For a material guess, the expected uncertainty of each test is computed
*before* filming, from the Fisher information of the same least-squares
problems the fits solve:

- **sag** (rod elastica, :func:`matcal.fit.geometry.elastica_sag`): centerline
  points every ``1 / points_per_mm`` mm with normal noise ``sigma_mm``; the
  parameters ``ln E`` and the clamp-edge offset (x, y), plus the tip/root
  tangential terms the fit uses. ``F = J^T J / sigma^2`` gives the
  statistical stderr of ``ln E``; thickness (``d ln E / d ln h = -2``),
  density and grid scale add in quadrature.
- **decay** (prestressed modal model of :mod:`matcal.solid`): the period and
  the modal ``material_share`` give ``d ln T / d ln E = -share / 2``; the
  Fisher information of a damped sinusoid sampled at ``fps`` for
  ``duration_s`` with noise ``sigma_mm`` gives the stderr of the period and
  of the damping ratio. Two free lengths separate Rayleigh ``alpha`` and
  ``beta`` (contract convention ``zeta = alpha/(2w) + beta w_mat^2/(2w)``);
  the pair with the smallest propagated ``beta`` stderr is reported.

All figures are first-order expectations (the Cramer-Rao bound for white
noise), not guarantees: correlated measurement noise or model error make the
real uncertainty larger.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import InputError
from .geometry import elastica_sag
from .modulus import DENSITY_REL_STD

__all__ = ["SagPlanRow", "DecayPlanRow", "Plan", "plan_tests", "sag_plan", "decay_plan",
           "damped_sine_fisher"]


@dataclass(frozen=True)
class SagPlanRow:
    """Expected sag-test figures at one overhang (free length), lengths in mm."""

    overhang_mm: float
    clamp_mm: float
    kappa: float               # w L^3 / EI
    tip_angle_deg: float       # chord droop of the tip
    n_points: int
    sensitivity_mm: float      # RMS normal shift of the curve for a 1 % change of E
    stderr_E_stat_rel: float
    stderr_E_total_rel: float


@dataclass(frozen=True)
class DecayPlanRow:
    """Expected decay-test figures at one free length."""

    free_length_mm: float
    period_s: float
    bending_only_period_s: float
    material_share: float
    dlnT_dlnE: float
    stderr_T_rel: float
    stderr_E_from_T_rel: float
    stderr_zeta_rel: float


@dataclass(frozen=True)
class Plan:
    """Both tables, the recommended lengths and the assumptions used."""

    sag: tuple
    decay: tuple
    best_overhang_mm: float | None
    best_free_length_mm: float | None
    rayleigh_pair_mm: tuple | None
    rayleigh_pair_stderr: dict | None
    assumptions: dict
    look_alikes: tuple = ()          # LookAlikes: the specimen's overhang, then two jointly

    def to_dict(self) -> dict:
        return {"sag": [asdict(r) for r in self.sag], "decay": [asdict(r) for r in self.decay],
                "best": {"overhang_mm": self.best_overhang_mm,
                         "free_length_mm": self.best_free_length_mm,
                         "rayleigh_pair_mm": list(self.rayleigh_pair_mm) if self.rayleigh_pair_mm
                         else None, "rayleigh_pair_stderr": self.rayleigh_pair_stderr},
                "assumptions": self.assumptions,
                "look_alikes": [la.to_dict() for la in self.look_alikes]}

    def table(self) -> str:
        """Plain-text tables for the terminal."""
        lines = ["sag test (horizontal cantilever)",
                 f"{'overhang mm':>11} {'wL3/EI':>8} {'tip deg':>8} {'dE 1% mm':>9} "
                 f"{'sE stat %':>9} {'sE total %':>10}"]
        for r in self.sag:
            mark = " <- best" if r.overhang_mm == self.best_overhang_mm else ""
            lines.append(f"{r.overhang_mm:>11.1f} {r.kappa:>8.1f} {r.tip_angle_deg:>8.1f} "
                         f"{r.sensitivity_mm:>9.4f} {100 * r.stderr_E_stat_rel:>9.3f} "
                         f"{100 * r.stderr_E_total_rel:>10.2f}{mark}")
        if self.decay:
            lines += ["", "decay test (hanging strip, first mode)",
                      f"{'free mm':>8} {'T s':>8} {'T bend s':>9} {'share':>6} {'sT %':>8} "
                      f"{'sE(T) %':>8} {'szeta %':>8}"]
            for r in self.decay:
                mark = " <- best" if r.free_length_mm == self.best_free_length_mm else ""
                lines.append(f"{r.free_length_mm:>8.1f} {r.period_s:>8.4f} "
                             f"{r.bending_only_period_s:>9.4f} {r.material_share:>6.3f} "
                             f"{100 * r.stderr_T_rel:>8.4f} {100 * r.stderr_E_from_T_rel:>8.3f} "
                             f"{100 * r.stderr_zeta_rel:>8.3f}{mark}")
            if self.rayleigh_pair_mm:
                s = self.rayleigh_pair_stderr
                lines.append(f"Rayleigh alpha/beta: film free lengths {self.rayleigh_pair_mm[0]:.0f} "
                             f"and {self.rayleigh_pair_mm[1]:.0f} mm (expected stderr alpha "
                             f"{s['alpha_per_s']:.3g} 1/s, beta {s['beta_s']:.3g} s at the guessed "
                             f"zeta)")
        lines += _look_alike_lines(self.look_alikes)
        a = self.assumptions
        lines.append("")
        lines.append(f"assumed: centerline noise {a['sigma_mm']} mm/point, {a['points_per_mm']} "
                     f"points/mm, thickness tol {a['thickness_tol_mm']} mm, density "
                     f"{100 * a['density_rel_std']:.0f} %, scale {100 * a['scale_rel_std']:.2f} %; "
                     f"decay {a['fps']} fps, {a['duration_s']} s, release {a['release_mm']} mm, "
                     f"zeta {a['zeta_guess']}")
        return "\n".join(lines)


def _look_alike_lines(las) -> list:
    """What one sag photo cannot tell apart, and what a second overhang buys (plain text)."""
    from .identify import SAME_SIGNATURE, remedy
    if not las:
        return []
    one = las[0]
    L = one.overhangs_mm[0]
    from ..diagnose.loop import AMBIGUITY_DBIC
    out = ["", f"look-alike effects in one sag photo at {L:.1f} mm overhang (separation: chi^2 "
               f"margin at 1 % / 1 deg / 0.1 rad, {one.sigma_mm} mm noise, grows with the "
               f"square of the effect; below {AMBIGUITY_DBIC:g} the diagnosis reports the pair "
               "as ambiguous unless one value is physically impossible)"]
    pairs = one.pairs()
    if not pairs:
        out.append(f"  none: every pair separates by more than {AMBIGUITY_DBIC:g} at these "
                   "magnitudes")
    for a, b, c, sep in pairs:
        same = " (same signature: no size of effect separates them)" \
            if abs(c) >= SAME_SIGNATURE else ""
        out.append(f"  {a} ~ {b}: correlation {c:+.2f}, separation {sep:.2g}{same}; "
                   f"tell apart by {remedy(a, b)}")
    if len(las) > 1:
        j = las[1]
        left = {(a, b) for a, b, _, _ in j.pairs()}
        fixed = [f"{a} ~ {b}" for a, b, _, _ in pairs if (a, b) not in left]
        out.append(f"  two overhangs fitted jointly ({j.overhangs_mm[0]:.0f} + "
                   f"{j.overhangs_mm[1]:.0f} mm): "
                   + (f"separates {', '.join(fixed)}" if fixed else "separates no further pair")
                   + (f"; still alike: {', '.join(f'{a} ~ {b}' for a, b in sorted(left))}"
                      if left else ""))
    return out


# ------------------------------------------------------------------ sag
def _sag_row(spec, E, L, sigma, ppm, tol_rel, scale_rel) -> SagPlanRow:
    n = max(int(round(L * ppm)) + 1, 8)
    rod = elastica_sag(spec, E, free_length_mm=L, n=n)
    c = rod.centerline_mm
    d = np.gradient(c, axis=0)
    t = d / np.linalg.norm(d, axis=1)[:, None]
    nrm = np.stack([-t[:, 1], t[:, 0]], axis=1)
    cols = [E * rod.dcenterline_dE, np.tile([1.0, 0.0], (n, 1)), np.tile([0.0, 1.0], (n, 1))]
    J = np.stack([-np.einsum("ij,ij->i", nrm, q) for q in cols], axis=1)
    ends = np.stack([[-t[i] @ q[i] for q in cols] for i in (0, -1)])
    Jall = np.vstack([J, ends])
    F = Jall.T @ Jall / sigma ** 2
    stat = math.sqrt(np.linalg.inv(F)[0, 0])
    total = math.sqrt(stat ** 2 + (2 * tol_rel) ** 2 + DENSITY_REL_STD ** 2 + scale_rel ** 2)
    tip = c[-1]
    return SagPlanRow(float(L), float(spec.geometry.length_mm - L), rod.kappa,
                      math.degrees(math.atan2(-tip[1], tip[0])), n,
                      float(np.linalg.norm(J[:, 0]) * 0.01 / math.sqrt(n)), stat, total)


def sag_plan(spec, E_guess, overhangs_mm=None, *, sigma_mm=0.05, points_per_mm=2.0,
             scale_rel_std=0.001, min_clamp_mm=5.0):
    """Rows of :class:`SagPlanRow` for a range of overhangs (default 10 values)."""
    g = spec.geometry
    Lmax = g.length_mm - min_clamp_mm
    if overhangs_mm is None:
        overhangs_mm = np.linspace(0.2 * Lmax, Lmax, 10)
    tol_rel = g.thickness_tol_mm / g.thickness_mm
    return tuple(_sag_row(spec, E_guess, float(L), sigma_mm, points_per_mm, tol_rel, scale_rel_std)
                 for L in overhangs_mm if 0 < L <= g.length_mm)


# ------------------------------------------------------------------ decay
def damped_sine_fisher(f_hz, zeta, A0, sigma, fps, duration_s):
    """Expected stderr (period_s, zeta) of a damped-sinusoid fit (Cramer-Rao, white noise).

    Parameters: amplitude ``A0`` and noise ``sigma`` in the same unit; the fit
    has amplitude, phase, frequency, damping ratio and offset.
    """
    t = np.arange(0.0, duration_s, 1.0 / fps)

    def model(p):
        A, ph, f, z, c = p
        w = 2 * math.pi * f
        return c + A * np.exp(-z * w * t) * np.cos(w * t + ph)

    p0 = np.array([A0, 0.3, f_hz, zeta, 0.0])
    J = np.empty((t.size, 5))
    for i in range(5):
        h = 1e-6 * max(abs(p0[i]), 1e-3)
        pp, pm = p0.copy(), p0.copy()
        pp[i] += h
        pm[i] -= h
        J[:, i] = (model(pp) - model(pm)) / (2 * h)
    cov = np.linalg.inv(J.T @ J) * sigma ** 2
    sf, sz = math.sqrt(cov[2, 2]), math.sqrt(cov[3, 3])
    return sf / f_hz ** 2, sz


def decay_plan(spec, E_guess, lengths_mm=None, *, sigma_mm=0.05, fps=60.0, duration_s=8.0,
               release_mm=10.0, zeta_guess=0.0138, min_clamp_mm=5.0):
    """Rows of :class:`DecayPlanRow` for a range of free lengths (default 6 values)."""
    from ..solid import StripModel, modal_analysis

    g = spec.geometry
    Lmax = g.length_mm - min_clamp_mm
    if lengths_mm is None:
        lengths_mm = np.linspace(0.4 * Lmax, Lmax, 6)
    dspec = spec.replace(setup={"test": "decay", "clamp_side": "top"}) \
        if spec.setup.test != "decay" else spec
    rows = []
    for L in lengths_mm:
        s = dspec.replace(geometry={"clamp_mm": float(g.length_mm - L)})
        m = StripModel.from_specimen(s)
        pre = modal_analysis(m, E_guess, n_modes=1, prestress=True)
        bend = modal_analysis(m, E_guess, n_modes=1, prestress=False)
        f, share = float(pre.frequencies_hz[0]), float(pre.material_share[0])
        sT, sz = damped_sine_fisher(f, zeta_guess, release_mm, sigma_mm, fps, duration_s)
        T = 1.0 / f
        dlnT = -0.5 * share
        rows.append(DecayPlanRow(float(L), T, 1.0 / float(bend.frequencies_hz[0]), share, dlnT,
                                 sT / T, (sT / T) / abs(dlnT), sz / zeta_guess))
    return tuple(rows)


def _rayleigh_pair(rows, zeta):
    """Pair of lengths minimising the propagated stderr of beta (and alpha) from two zetas."""
    best = None
    for i in range(len(rows)):
        for j in range(i + 1, len(rows)):
            A = []
            for r in (rows[i], rows[j]):
                w = 2 * math.pi / r.period_s
                A.append([1 / (2 * w), r.material_share * w / 2])
            A = np.array(A)
            if abs(np.linalg.det(A)) < 1e-300:
                continue
            Ai = np.linalg.inv(A)
            sz = np.diag([rows[i].stderr_zeta_rel * zeta, rows[j].stderr_zeta_rel * zeta])
            cov = Ai @ sz ** 2 @ Ai.T
            sa, sb = math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])
            if best is None or sb < best[2]["beta_s"]:
                best = (rows[i].free_length_mm, rows[j].free_length_mm,
                        {"alpha_per_s": sa, "beta_s": sb})
    return best


def plan_tests(spec, E_guess, *, sigma_mm=0.05, points_per_mm=2.0, scale_rel_std=0.001,
               fps=60.0, duration_s=8.0, release_mm=10.0, zeta_guess=0.0138,
               decay=True) -> Plan:
    """Both plans for a specimen's strip and material (its test type does not matter)."""
    if not (E_guess > 0 and math.isfinite(E_guess)):
        raise InputError(f"--E-guess must be a positive number of Pa, got {E_guess}")
    if not sigma_mm > 0:
        raise InputError(f"noise must be > 0 mm, got {sigma_mm}")
    sspec = spec if spec.setup.test == "sag" else spec.replace(
        setup={"test": "sag", "clamp_side": "left"})
    sag = sag_plan(sspec, E_guess, sigma_mm=sigma_mm, points_per_mm=points_per_mm,
                   scale_rel_std=scale_rel_std)
    dec = decay_plan(spec, E_guess, sigma_mm=sigma_mm, fps=fps, duration_s=duration_s,
                     release_mm=release_mm, zeta_guess=zeta_guess) if decay else ()
    best_sag = min(sag, key=lambda r: r.stderr_E_stat_rel).overhang_mm if sag else None
    best_dec = min(dec, key=lambda r: r.stderr_zeta_rel).free_length_mm if dec else None
    pair = _rayleigh_pair(dec, zeta_guess) if len(dec) >= 2 else None
    g = spec.geometry
    las = _look_alikes(sspec, E_guess, best_sag, sigma_mm, points_per_mm)
    return Plan(sag, dec, best_sag, best_dec, pair[:2] if pair else None,
                pair[2] if pair else None,
                {"E_guess_Pa": float(E_guess), "sigma_mm": sigma_mm, "points_per_mm": points_per_mm,
                 "thickness_tol_mm": g.thickness_tol_mm, "density_rel_std": DENSITY_REL_STD,
                 "scale_rel_std": scale_rel_std, "fps": fps, "duration_s": duration_s,
                 "release_mm": release_mm, "zeta_guess": zeta_guess, "plane": spec.plane},
                las)


def _look_alikes(spec, E_guess, best_mm, sigma_mm, points_per_mm) -> tuple:
    """The look-alike matrix at the specimen's own overhang, then with a second overhang
    (the plan's best, or 0.6 of the own one when that is within 20 %) fitted jointly."""
    from .identify import look_alikes
    own = spec.geometry.free_length_mm
    other = best_mm if best_mm and abs(best_mm / own - 1) > 0.2 else 0.6 * own
    return (look_alikes(spec, E_guess, (own,), sigma_mm=sigma_mm, points_per_mm=points_per_mm),
            look_alikes(spec, E_guess, (own, other), sigma_mm=sigma_mm,
                        points_per_mm=points_per_mm))
