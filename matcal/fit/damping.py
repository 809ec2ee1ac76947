"""Material damping from measured decays, through the prestressed modal model.

A hanging strip's decay gives one modal damping ratio ``zeta`` at one modal
angular frequency ``omega``. What that says about the *material* depends on
how much of the mode's stiffness is material (bending) and how much is the
gravity prestress (geometric stiffness, undamped): the modal model of
:mod:`matcal.solid` (``modal_analysis(model, E, prestress=True)``) gives the
material share ``s`` of each mode. With the contract's convention
(C = alpha M + beta K_material)::

    zeta = alpha / (2 omega) + beta * s * omega / 2         (Rayleigh)
    zeta = Im(lam) / |lam|, lam^2 = omega^2 [(1 - s) + s E*(lam)/E]
           E*/E = 1 + i omega tau                            (Kelvin-Voigt)
           E*/E = 1 + g i omega tau_1 / (1 + i omega tau_1)  (Maxwell branch)

``omega`` is the measured undamped frequency ``2 pi f_d / sqrt(1 - zeta^2)``
and ``s`` the model's share at the specimen's E (the model's own frequency is
kept beside it, and a mismatch of more than 10 % is flagged: the E given is
then doubtful).

Identifiability: one decay is one equation. With one frequency only one
parameter is fitted -- Rayleigh ``beta`` with ``alpha`` fixed at 0 (or
``alpha`` with ``beta = 0``), Maxwell ``g`` with ``tau_1`` fixed at
``1 / omega`` (the loss peak) -- and a warning says so. Decays of two or more
free lengths (different omega and s) fit Rayleigh alpha and beta jointly.

:func:`verify_transient` runs the transient FE decay
(:func:`matcal.solid.simulate_decay`) with the fitted damping and compares it
with the measured trace (damping ratio, period, aligned trace RMS).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import InputError
from .result import FitResult, Parameter, least_squares_fit
from .trace import DecayAnalysis, analyse_trace

__all__ = ["check_specimens", "ModalPoint", "TransientCheck", "DAMPING_MODELS", "modal_points",
           "fit_material_damping", "propagate_inputs", "plan_rayleigh", "damping_model",
           "predicted_zeta",
           "verify_transient", "analyse_trace"]

log = logging.getLogger(__name__)

DAMPING_MODELS = ("rayleigh", "kelvin-voigt", "maxwell")
#: relative spread of omega below which several decays count as one frequency.
SAME_FREQUENCY = 0.03


@dataclass(frozen=True)
class ModalPoint:
    """One measured decay placed on the modal model.

    ``zeta`` +- ``zeta_stderr`` measured; ``omega_rad_s`` measured undamped
    angular frequency; ``model_omega_rad_s`` and ``material_share`` from the
    prestressed modal analysis of the specimen at E; ``mode`` its index;
    ``free_length_mm`` of the specimen.
    """

    label: str
    free_length_mm: float
    zeta: float
    zeta_stderr: float
    omega_rad_s: float
    model_omega_rad_s: float
    material_share: float
    mode: int = 0


def check_specimens(specimens, n_decays: int) -> list:
    """One decay specimen per decay: a single specimen is shared by all.

    Parameters
    ----------
    specimens : Specimen or sequence of Specimen
    n_decays : int

    Returns
    -------
    list of Specimen, length ``n_decays``

    Raises
    ------
    InputError
        Neither one nor ``n_decays`` specimens, or a specimen not set up for a
        decay test.
    """
    specimens = list(specimens) if isinstance(specimens, (list, tuple)) else [specimens]
    if len(specimens) not in (1, n_decays):
        raise InputError(f"give one specimen for all decays or one per decay "
                         f"({n_decays} decays, {len(specimens)} specimens)")
    for s in specimens:
        if s.setup.test != "decay":
            raise InputError(f"specimen {getattr(s, 'source', None) or s.name} is set up for a "
                             f"{s.setup.test} test; fitting damping needs setup.test = \"decay\"")
    return specimens * n_decays if len(specimens) == 1 else specimens


def _pair(analyses, specimens) -> list:
    analyses = list(analyses)
    if not analyses:
        raise InputError("no decay to fit")
    return list(zip(analyses, check_specimens(specimens, len(analyses))))


def modal_points(analyses: Sequence[DecayAnalysis], specimens, E: float, *,
                 n_modes: int = 3, material: str = "neo-hookean") -> tuple:
    """Measured (zeta, omega) of each decay with its modal material share.

    Parameters
    ----------
    analyses : sequence of DecayAnalysis
    specimens : Specimen or sequence of Specimen (one shared, or one per decay)
    E : float, Pa
        Young's modulus for the modal model (static calibration).

    Returns
    -------
    tuple of ModalPoint
        The mode whose predicted frequency is nearest the measured one.
    """
    from ..solid import StripModel, modal_analysis

    if not (np.isfinite(E) and E > 0):
        raise InputError(f"E must be > 0 Pa, got {E}")
    out, cache = [], {}
    for i, (an, spec) in enumerate(_pair(analyses, specimens)):
        key = (spec.geometry, spec.material)
        if key not in cache:
            model = StripModel.from_specimen(spec, material=material)
            cache[key] = modal_analysis(model, E, n_modes=n_modes, prestress=True)
        mr = cache[key]
        w = an.omega_rad_s
        k = int(np.argmin(np.abs(np.log(mr.omega / w))))
        out.append(ModalPoint(f"{i}:{spec.name}", spec.geometry.free_length_mm,
                              an.damping_ratio, max(an.damping_ratio_stderr, 1e-12), w,
                              float(mr.omega[k]), float(mr.material_share[k]), k))
    return tuple(out)


def damping_model(result: FitResult, model: str, E: float | None = None):
    """The :mod:`matcal.solid.damping` object for fitted parameters."""
    from ..solid.damping import from_parameters

    if model not in DAMPING_MODELS:
        raise InputError(f"unknown damping model {model!r}; use one of {list(DAMPING_MODELS)}")
    return from_parameters(model, result.values, E)


def predicted_zeta(damping, points: Sequence[ModalPoint]) -> np.ndarray:
    """Modal zeta of each point under a :mod:`matcal.solid.damping` model, (k,)."""
    from ..solid.damping import modal_damping_ratio

    w = np.array([p.omega_rad_s for p in points])
    s = np.array([p.material_share for p in points])
    return np.asarray(modal_damping_ratio(damping, w, s), float)


def _spread(points) -> float:
    w = np.array([p.omega_rad_s for p in points])
    return float(w.max() / w.min() - 1.0)


def fit_material_damping(analyses: Sequence[DecayAnalysis], specimens, E: float,
                         model: str = "rayleigh", *, points: Sequence[ModalPoint] | None = None,
                         single: str = "beta") -> FitResult:
    """Material damping parameters from one or more decays.

    Parameters
    ----------
    analyses : sequence of DecayAnalysis
        Decays (``damping_ratio``, ``damping_ratio_stderr``, ``omega_rad_s``).
    specimens : Specimen or sequence of Specimen
        One shared or one per decay (different free lengths -> different
        omega and material share).
    E : float, Pa
        Modulus for the modal model.
    model : {"rayleigh", "kelvin-voigt", "maxwell"}
    points : sequence of ModalPoint, optional
        Precomputed :func:`modal_points` (skips the modal analyses).
    single : {"beta", "alpha"}
        Rayleigh parameter fitted when all decays share one frequency.

    Returns
    -------
    FitResult
        Residual = (zeta_model - zeta_measured) / stderr (dimensionless,
        absolute sigma). Rayleigh: ``alpha`` (1/s), ``beta`` (s);
        Kelvin-Voigt: ``tau`` (s); Maxwell: ``G_1`` (Pa), ``tau_1`` (s).
        ``result.points`` is not stored; call :func:`modal_points` yourself
        to keep them.
    """
    if model not in DAMPING_MODELS:
        raise InputError(f"unknown damping model {model!r}; use one of {list(DAMPING_MODELS)}")
    pts = tuple(points) if points is not None else modal_points(analyses, specimens, E)
    z = np.array([p.zeta for p in pts])
    sz = np.array([p.zeta_stderr for p in pts])
    one_freq = len(pts) < 2 or _spread(pts) < SAME_FREQUENCY
    notes = []
    for p in pts:
        dev = p.model_omega_rad_s / p.omega_rad_s - 1
        if abs(dev) > 0.10:
            notes.append(f"{p.label}: model frequency differs from the measured one by "
                         f"{100 * dev:+.0f} % at E = {E:.4g} Pa (check E or the specimen)")
    if model == "rayleigh":
        res, extra = _fit_rayleigh(pts, z, sz, one_freq, single)
    elif model == "kelvin-voigt":
        res, extra = _fit_kv(pts, z, sz), []
    else:
        res, extra = _fit_maxwell(pts, z, sz, one_freq, E)
    return res.with_warning(*extra, *notes)


def _fit_rayleigh(pts, z, sz, one_freq, single):
    if single not in ("alpha", "beta"):
        raise InputError(f"single must be 'alpha' or 'beta', got {single!r}")
    w = np.array([p.omega_rad_s for p in pts])
    s = np.array([p.material_share for p in pts])
    A = np.column_stack([1 / (2 * w), s * w / 2]) / sz[:, None]
    b = z / sz
    if one_freq:
        col = 0 if single == "alpha" else 1
        start = [0.0, 0.0]
        start[col] = max(float(np.sum(A[:, col] * b) / np.sum(A[:, col] ** 2)), 0.0)
        vary = (col == 0, col == 1)
        other = "beta" if single == "alpha" else "alpha"
        extra = [f"one decay frequency determines one Rayleigh parameter: {single} fitted "
                 f"with {other} fixed at 0 (alpha and beta need decays of two or more "
                 "free lengths)"]
    else:
        start = np.clip(np.linalg.lstsq(A, b, rcond=None)[0], 0.0, None)
        vary, extra = (True, True), []
    params = [Parameter("alpha", float(start[0]), min=0.0, vary=vary[0], unit="1/s"),
              Parameter("beta", float(start[1]), min=0.0, vary=vary[1], unit="s")]
    scale = 1.0 / np.linalg.norm(A, axis=0)
    res = least_squares_fit(lambda x: A @ x - b, params, jac=lambda x: A,
                            residual_unit="1", absolute_sigma=True,
                            x_scale=scale[np.array(vary)])
    return res, extra


def _fit_kv(pts, z, sz):
    from ..solid.damping import KelvinVoigt

    w = np.array([p.omega_rad_s for p in pts])
    s = np.array([p.material_share for p in pts])
    tau0 = float(np.clip(np.mean(2 * z / (s * w)), 1e-9, None))

    def resid(x):
        return (predicted_zeta(KelvinVoigt(max(x[0], 0.0)), pts) - z) / sz

    return least_squares_fit(resid, [Parameter("tau", tau0, min=0.0, unit="s")],
                             residual_unit="1", absolute_sigma=True, x_scale=tau0,
                             diff_step=1e-6)


def _fit_maxwell(pts, z, sz, one_freq, E):
    from ..solid.damping import Maxwell

    w = np.array([p.omega_rad_s for p in pts])
    s = np.array([p.material_share for p in pts])
    tau0 = float(1.0 / np.exp(np.mean(np.log(w))))
    g0 = float(np.clip(np.mean(4 * z / s), 1e-6, None))     # loss-peak: zeta ~ g s / 4

    def resid(x):
        g, tau = max(x[0] / E, 1e-12), max(x[1], 1e-9)
        return (predicted_zeta(Maxwell(((g, tau),)), pts) - z) / sz

    params = [Parameter("G_1", g0 * E, min=0.0, unit="Pa"),
              Parameter("tau_1", tau0, min=1e-6, vary=not one_freq, unit="s")]
    res = least_squares_fit(resid, params, residual_unit="1", absolute_sigma=True,
                            x_scale=np.array([g0 * E, tau0])[[True, not one_freq]],
                            diff_step=1e-6)
    extra = []
    if one_freq:
        extra.append(f"one decay frequency determines one Maxwell parameter: G_1 fitted with "
                     f"tau_1 fixed at 1/omega = {tau0:.4g} s (the loss peak); tau_1 is not "
                     "measured")
    return res, extra


def propagate_inputs(result: FitResult, analyses, specimens, E: float, model: str = "rayleigh",
                     *, E_std: float | None = None, thickness: bool = True,
                     single: str = "beta") -> FitResult:
    """Add the modulus and thickness uncertainties to a damping fit's budget.

    E and the strip thickness enter only through the modal material share s
    (omega is measured). Each sensitivity d(param)/d(input) is a one-sided
    finite difference: the modal analysis is redone with E + 1 % (or every
    specimen's thickness + its ``thickness_tol_mm``, the same strip measured
    once: fully correlated) and the damping refitted.

    Parameters
    ----------
    result : FitResult from :func:`fit_material_damping` (same model/single)
    E_std : float, Pa, optional
        One-sigma uncertainty of E (e.g. the modulus record's stderr).
    thickness : bool
        Propagate ``geometry.thickness_tol_mm`` (1 sigma) when it is > 0.

    Returns
    -------
    FitResult with budget terms ``"E"`` (Pa) and ``"thickness"`` (mm).
    """
    pairs = _pair(analyses, specimens)
    ans = [a for a, _ in pairs]
    specs = [s for _, s in pairs]
    v0 = result.values

    def refit(specs_, E_):
        pts = modal_points(ans, specs_, E_)
        return fit_material_damping(ans, specs_, E_, model, points=pts, single=single).values

    out = result
    if E_std is not None and E_std > 0:
        h = 0.01 * E
        v1 = refit(specs, E + h)
        out = out.with_input_uncertainty("E", {n: (v1[n] - v0[n]) / h for n in result.names},
                                         float(E_std), "Pa")
    tol = max(s.geometry.thickness_tol_mm for s in specs)
    if thickness and tol > 0:
        moved = [s.replace(geometry={"thickness_mm": s.geometry.thickness_mm
                                     + s.geometry.thickness_tol_mm}) for s in specs]
        v1 = refit(moved, E)
        out = out.with_input_uncertainty("thickness", {n: (v1[n] - v0[n]) / tol
                                                       for n in result.names}, tol, "mm")
    return out


def plan_rayleigh(specimen, E: float, free_lengths_mm: Sequence[float], zeta: float = 0.01,
                  zeta_rel_std: float = 0.01) -> dict:
    """Expected Rayleigh alpha/beta uncertainty for decays at several free lengths.

    Linear prediction: each decay measures zeta with relative stderr
    ``zeta_rel_std`` at its prestressed modal (omega, s) for E; the
    covariance of (alpha, beta) is ``(A^T A)^-1`` with rows
    ``[1/(2 omega), s omega / 2] / sigma_zeta``.

    Returns
    -------
    dict
        ``alpha_stderr`` (1/s), ``beta_stderr`` (s), ``correlation``,
        ``omega_rad_s`` and ``material_share`` per length; with one distinct
        length ``identifiable`` is False (one parameter only) and the one-
        parameter stderrs ``alpha_only_stderr`` / ``beta_only_stderr`` are given.
    """
    from ..solid import StripModel, modal_analysis

    w, sh = [], []
    for L in free_lengths_mm:
        g = specimen.geometry
        if not 0 < L < g.length_mm:
            raise InputError(f"free length {L} mm must be between 0 and length_mm {g.length_mm}")
        sp = specimen.replace(geometry={"clamp_mm": g.length_mm - float(L)})
        mr = modal_analysis(StripModel.from_specimen(sp), E, n_modes=1)
        w.append(float(mr.omega[0]))
        sh.append(float(mr.material_share[0]))
    w, sh = np.array(w), np.array(sh)
    A = np.column_stack([1 / (2 * w), sh * w / 2]) / (zeta_rel_std * zeta)
    out = {"free_lengths_mm": [float(L) for L in free_lengths_mm],
           "omega_rad_s": w.tolist(), "material_share": sh.tolist(),
           "alpha_only_stderr": float(1 / np.linalg.norm(A[:, 0])),
           "beta_only_stderr": float(1 / np.linalg.norm(A[:, 1]))}
    distinct = len(w) >= 2 and w.max() / w.min() - 1 >= SAME_FREQUENCY
    out["identifiable"] = bool(distinct)
    if distinct:
        cov = np.linalg.inv(A.T @ A)
        se = np.sqrt(np.diag(cov))
        out.update(alpha_stderr=float(se[0]), beta_stderr=float(se[1]),
                   correlation=float(cov[0, 1] / (se[0] * se[1])))
    else:
        out.update(alpha_stderr=None, beta_stderr=None, correlation=None)
    return out


# ------------------------------------------------------------- verification
@dataclass(frozen=True)
class TransientCheck:
    """Transient FE decay with the fitted damping vs the measured decay.

    ``zeta_sim`` / ``zeta_measured`` and their relative error; ``period_sim_s``
    / ``period_measured_s`` and relative error; ``trace_rms`` of the measured
    minus the simulated trace (aligned in time and scaled to the measured
    amplitude at the start) and ``trace_rms_relative`` (/ initial amplitude);
    ``t_s``, ``simulated`` (n,) the aligned simulated trace on the measured
    times; ``duration_s`` simulated; ``zeta_sim_stderr`` the one-mode fit's
    stderr of ``zeta_sim``; ``release`` "mode k" (released in prestressed
    mode k's shape) or "tip" (tip pull); ``steps_per_period`` of the run.
    """

    zeta_sim: float
    zeta_measured: float
    zeta_error: float
    period_sim_s: float
    period_measured_s: float
    period_error: float
    trace_rms: float
    trace_rms_relative: float
    duration_s: float
    t_s: np.ndarray
    simulated: np.ndarray
    zeta_sim_stderr: float = float("nan")
    release: str = "tip"
    steps_per_period: int = 0

    def to_record(self) -> dict:
        return {"zeta_sim": self.zeta_sim, "zeta_measured": self.zeta_measured,
                "zeta_error": self.zeta_error, "zeta_sim_stderr": self.zeta_sim_stderr,
                "period_sim_s": self.period_sim_s,
                "period_measured_s": self.period_measured_s, "period_error": self.period_error,
                "trace_rms": self.trace_rms, "trace_rms_relative": self.trace_rms_relative,
                "duration_s": self.duration_s, "release": self.release,
                "steps_per_period": self.steps_per_period}


def verify_transient(damping, analysis: DecayAnalysis, specimen, E: float, *,
                     cycles: float = 5.0, steps_per_period: int = 40,
                     material: str = "neo-hookean", release: str = "mode",
                     mode: int | None = None) -> TransientCheck:
    """Simulate the decay with ``damping`` and compare it with ``analysis``.

    The simulation releases the strip from rest with the tip at the measured
    ``x0`` (mm; taken as 10 mm when the trace is not a displacement in mm)
    and runs ``cycles`` periods (at least 4.5). Its trace is analysed like
    the measurement (:func:`analyse_trace`, one damped mode), so ``zeta_sim``
    and the measured ``zeta`` are the same quantity: the damping ratio of
    the measured mode. The measured trace over the same number of cycles is
    compared after aligning the simulated one by a time shift (least squares
    over one period) and scaling it to the measured amplitude.

    Parameters
    ----------
    release : {"mode", "tip"}
        "mode" (default): the strip is released in the shape of the
        prestressed mode nearest the measured frequency (inertia-shaped pull,
        :func:`matcal.solid.simulate_decay` ``release_mode``), so the
        simulated decay holds that mode alone and the whole trace is
        analysed. "tip": a dead tip force pulls the tip; the release also
        excites higher modes (a hanging strip keeps ~10 % of its tip swing
        in mode 2) and the first period is skipped. For a lightly damped
        soft strip (zeta ~ 1e-3) the one-mode fit of a 4-period window reads
        that decaying mode-2 content as extra damping: +85 % on the bundled
        Ecoflex decay (docs/fitting.md), so "tip" is only a rough check.
    mode : int, optional
        0-based index of the measured mode (``ModalPoint.mode``); default:
        the prestressed mode nearest the measured frequency.
    """
    from ..solid import StripModel, modal_analysis, simulate_decay

    if release not in ("mode", "tip"):
        raise InputError(f"release must be 'mode' or 'tip', got {release!r}")
    amp = abs(analysis.x0) if (analysis.unit == "mm" and analysis.kind == "displacement") \
        else 10.0
    cycles = max(float(cycles), 4.5)          # analysed from the 2nd period: >= 3.5 cycles
    duration = cycles * analysis.period_s
    model = StripModel.from_specimen(specimen, material=material)
    if release == "tip":
        mode = None
    elif mode is None:
        mr = modal_analysis(model, E, n_modes=3)
        mode = int(np.argmin(np.abs(np.log(mr.omega / analysis.omega_rad_s))))
    sim = simulate_decay(model, E, damping=damping, release_mm=amp, duration_s=duration,
                         steps_per_period=steps_per_period, release_mode=mode)
    xs = sim.tip_mm[:, 0]
    # tip pull: skip the first period (the higher modes of the release die out)
    late = sim.t_s >= (analysis.period_s if mode is None else 0.0)
    an_sim = analyse_trace(sim.t_s[late], xs[late], unit="mm")
    t = analysis.t_s
    sel = t <= t[0] + duration - an_sim.period_s
    tm, xm = t[sel], (analysis.signal - analysis.offset)[sel]
    shift = _align(sim.t_s, xs - an_sim.offset, tm - tm[0], xm, an_sim.period_s)
    xsim = np.interp(tm - tm[0] + shift, sim.t_s, xs - an_sim.offset)
    # scale only to the initial amplitude (first period); the decay is the model's
    first = tm - tm[0] <= analysis.period_s
    k = float(xm[first] @ xsim[first] / (xsim[first] @ xsim[first]))
    diff = xm - k * xsim
    rms = float(np.sqrt(np.mean(diff ** 2)))
    a0 = float(np.max(np.abs(xm[first])))
    zm, zs = analysis.damping_ratio, an_sim.damping_ratio
    label = "tip" if mode is None else f"mode {mode + 1}"
    log.info("transient check (%s release, %d steps/period): zeta %.4g +- %.2g vs measured "
             "%.4g", label, steps_per_period, zs, an_sim.damping_ratio_stderr, zm)
    return TransientCheck(zs, zm, zs / zm - 1, an_sim.period_s, analysis.period_s,
                          an_sim.period_s / analysis.period_s - 1, rms, rms / a0,
                          float(sim.t_s[-1]), tm, k * xsim,
                          float(an_sim.damping_ratio_stderr), label, int(steps_per_period))


def _align(ts, xs, tm, xm, period) -> float:
    """Time shift (s, within one period) that best matches sim to measurement."""
    grid = np.linspace(0.0, period, 97)[:-1]
    first = tm <= 2 * period
    cost = []
    for d in grid:
        y = np.interp(tm[first] + d, ts, xs)
        k = xm[first] @ y / max(y @ y, 1e-30)
        cost.append(np.sum((xm[first] - k * y) ** 2) + (1e30 if k <= 0 else 0.0))
    return float(grid[int(np.argmin(cost))])
