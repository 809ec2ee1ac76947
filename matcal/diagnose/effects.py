"""The diagnosis problems: sag centerlines and decay traces refitted with effects.

The effects themselves (parameters, physical ranges, signatures, hooks) are
defined once in :mod:`matcal.diagnose.registry`; the decay model hooks live
in :mod:`matcal.diagnose.decayterms`.

A *problem* wraps one kind of measurement and refits it with a chosen set of
effects; each effect adds one to four parameters with a null value that
means "absent". The greedy loop (:mod:`matcal.diagnose.loop`) only sees the
protocol ``fit(effects, start) -> Trial`` and ``candidates()``.

Sag (centerlines, :class:`SagDiagnosis`) -- extensions of
:class:`matcal.fit.modulus.SagProblem`:

- ``parallax``: lengths scaled by ``k`` (value ``k``, unit 1);
- ``clamp_rotation``: the root turns by ``phi`` under the moment (solve with
  gravity turned by ``-phi`` in the clamp frame, rotate back); value the root
  angle in deg, with the rotational stiffness ``M_root / phi`` beside it;
- ``gravity_tilt``: the grid is turned relative to gravity (and to the level
  clamp): a rigid rotation of the whole specimen, value in deg;
- ``initial_curvature``: uniform stress-free curvature, 1/mm;
- ``creep`` (video with several frames in time only): ``E(t) = E0/(1 + r t)``.

Decay (a tip trace, :class:`DecayDiagnosis`): the envelope ``A(t)`` of a
single mode ``x = c + A(t) cos(w_d t + phi)`` obeys, cycle-averaged,
``dA/dt = -zeta w A - (4/3pi) c_d w A^2 - 2 mu / (pi w)`` for the modal
equation ``q'' + 2 zeta w q' + w^2 q + c_d |q'| q' + mu sign(q') = 0``:

- ``air_drag``: ``c_d`` in 1/mm (decrement grows linearly with amplitude);
- ``coulomb_friction``: ``mu`` in mm/s^2 (a straight-line envelope);
  (mm for a video's tip trace; a sensor trace carries its own unit ``u``:
  1/u and u/s^2, "signal units" when the trace has none, :func:`decay_units`);
- ``second_mode``: a second damped sinusoid (ratio of initial amplitudes,
  phase, frequency, decay rate); only where the sampling resolves it.

``gravity_prestress`` is a frequency-level check of a bending-only baseline
(:func:`prestress_check`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConvergenceError, InputError
from ..fit.modulus import SagProblem
from ..fit.result import Parameter, least_squares_fit
from . import registry
from .decayterms import decay_envelope, decay_signal
from .loop import SIGNAL_UNITS
from .registry import DECAY_CANDIDATES, REGISTRY, SAG_CANDIDATES, VOCABULARY, SetUp

__all__ = ["Trial", "SagDiagnosis", "DecayDiagnosis", "decay_envelope", "decay_units",
           "SIGNAL_UNITS", "prestress_check", "PrestressCheck", "SAG_CANDIDATES", "DECAY_CANDIDATES",
           "VOCABULARY"]


@dataclass(frozen=True)
class Trial:
    """One fit of a problem with a set of effects.

    rss : weighted residual sum of squares; k : varied parameters;
    segments : ordered residual pieces (for noise floor / structure);
    result : FitResult; params : name -> value (the record's parameters);
    state : problem-specific (for warm starts); effects : tuple of names;
    summary : the parameters the record's before/after blocks show.
    """

    rss: float
    k: int
    segments: tuple
    result: object
    params: dict
    state: object
    effects: tuple
    summary: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(sum(len(s) for s in self.segments))

    @property
    def rms(self) -> float:
        return math.sqrt(self.rss / max(self.n, 1))


# ------------------------------------------------------------------ sag
class SagDiagnosis:
    """Sag centerlines as a diagnosis problem (wraps :class:`SagProblem`)."""

    kind = "sag"
    unit = "mm"
    #: E's ci95 (rule c) carries the grid-scale term and the floor is bounded by the
    #: edges' 0.1 px: the loop does not ask the systematic error of rule (c) again
    systematic_in_ci95 = True

    def __init__(self, problem: SagProblem, setup: SetUp | None = None):
        self.problem = problem
        self.setup = setup or SetUp.from_specimen(problem.spec)

    def candidates(self):
        times = self.problem.times
        shows = {"": True, "frames_in_time": bool(len(times) >= 3 and np.ptp(times) > 0)}
        return tuple(c for c in SAG_CANDIDATES if shows.get(REGISTRY[c].needs, False))

    def fit(self, effects=(), start: Trial | None = None) -> Trial:
        f = self.problem.fit(tuple(effects), start=None if start is None else start.state)
        w = self.problem.w
        ends = (np.asarray(f.tip_residuals).reshape(-1, 2) if f.tip_residuals is not None
                and len(f.tip_residuals) else np.zeros((len(f.residuals), 0)))
        segs = tuple(np.concatenate([e[1:], (wj * r)[np.argsort(s)], e[:1]])
                     for r, s, wj, e in zip(f.residuals, f.s_mm, w, ends))
        segs = _with_face(segs, f.face_residuals)
        return Trial(f.rss, len(f.names), segs, f.result, {"E": f.E}, f, tuple(effects),
                     {"E": f.E})

    def screen(self, current: Trial, name: str):
        """Linearised refit (one Gauss-Newton step) with ``name`` added at its null value.

        Returns the predicted residual pieces (ordered like ``Trial.segments``)
        and the parameter count; costs one Jacobian (one extra solve at most).
        """
        f = current.state
        names, null, _, _ = self.problem.layout(tuple(current.effects) + (name,))
        prev = dict(zip(f.names, f.x))
        x = np.array([prev.get(n, v) for n, v in zip(names, null)])
        r, J, _ = self.problem.residual_jacobian(x, names)
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        pred = r + J @ step
        return _split_like(pred, current.segments, self.problem, f), len(names)

    def consistency(self, trial: Trial, floor: float = 0.0) -> dict | None:
        """E of the root, middle and tip parts of the centerline in ``trial`` and their
        chi^2, each part's variance at least ``floor^2`` (mm)
        (:func:`matcal.diagnose.checks.split_modulus`)."""
        from .checks import split_modulus
        return split_modulus(self.problem, trial.state, floor=floor)

    def main_parameters(self, trial: Trial) -> dict:
        """``{"E": (value, ci95 half-width)}``: what an effect must move to matter.

        The half-width is the measurement's own: statistical and grid-scale
        terms of E's budget (1.96 sigma), not the specimen's thickness and
        density tolerances, which shift E the same way with or without the
        effect.
        """
        b = trial.result.budget["E"]
        var = sum(b[k].stderr ** 2 for k in ("statistical", "scale") if k in b)
        return {"E": (float(trial.result.value("E")), float(1.959964 * math.sqrt(var)))}

    def effect_value(self, trial: Trial, name: str) -> dict:
        """{value, unit, stderr, z, range, in_range, extra...} of an effect in ``trial``
        (value and range in the registry's reported unit, e.g. deg for angles)."""
        eff = REGISTRY[name]
        pname, null = eff.param.name, eff.param.null
        p = trial.result.params[pname]
        v, se = p.value, trial.result.budget[pname]["statistical"].stderr
        z = abs(v - null) / se if se > 0 else math.inf
        val = eff.to_value(v, self.setup)
        scale = abs(eff.to_value(1.0, self.setup) - eff.to_value(0.0, self.setup))
        lo, hi = eff.range(self.setup)
        out = {"value": val, "unit": eff.value_unit, "stderr": se * scale, "z": z,
               "max_correlation": _max_corr(trial.result, pname), "range": (lo, hi),
               "in_range": bool(lo <= val <= hi)}
        if not out["in_range"]:
            out["failed"] = [{"parameter": name, "value": val, "unit": eff.value_unit,
                              "range": [lo, hi], "why": "outside its physical range"}]
        if name == "clamp_rotation":
            from ..fit.geometry import elastica_sag
            M = elastica_sag(self.problem.spec, trial.params["E"],
                             gravity_angle_rad=-v).root_moment_Nm_per_m
            out["stiffness_Nm_per_rad_per_m"] = (M / v) if v else math.inf
        return out


def _value_halfwidth(p) -> tuple:
    """(value, ci95 half-width) of a fitted Parameter (1.96 stderr without a ci95)."""
    ci = getattr(p, "ci95", None)
    if ci is not None and all(math.isfinite(c) for c in ci):
        return float(p.value), float(0.5 * (ci[1] - ci[0]))
    se = p.stderr if math.isfinite(p.stderr) else math.inf
    return float(p.value), float(1.959964 * se)


def _split_like(r, segments, problem, f):
    """Weighted residual vector (points per frame, then tip/root terms) -> ordered pieces."""
    n = [len(m.s_mm) for m in problem.meas]
    pts = np.split(r[:sum(n)], np.cumsum(n)[:-1])
    nend = 2 * len(n) if problem.use_tip else 0
    ends = r[sum(n):sum(n) + nend].reshape(-1, 2) if problem.use_tip else np.zeros((len(n), 0))
    segs = tuple(np.concatenate([e[1:], p[np.argsort(m.s_mm)], e[:1]])
                 for p, m, e in zip(pts, problem.meas, ends))
    return _with_face(segs, r[sum(n) + nend:])


def _with_face(segments, face):
    """The clamp-face term (0 or 1 values) put before the first frame's root term."""
    if face is None or not len(face):
        return segments
    return (np.concatenate([np.asarray(face, float), segments[0]]),) + tuple(segments[1:])


# ------------------------------------------------------------------ decay
def decay_units(unit: str = "mm") -> dict:
    """Units of a decay diagnosis for a trace in ``unit``.

    Parameters
    ----------
    unit : str
        The trace's unit ("mm" for a video's tip trace, e.g. "m/s^2" or ""
        for a sensor trace; "" means the file names none).

    Returns
    -------
    dict
        ``signal`` (the trace's unit, :data:`SIGNAL_UNITS` for ""),
        ``air_drag`` (1/signal), ``coulomb_friction`` (signal/s^2) and
        ``key`` (the unit inside record key names: ``unit``, "signal" for "").

    Examples
    --------
    >>> decay_units("mm")["coulomb_friction"]
    'mm/s^2'
    >>> decay_units("")["air_drag"]
    '1/(signal units)'
    """
    u = str(unit or "")
    label = u or SIGNAL_UNITS
    grouped = f"({label})" if any(c in label for c in " /*") else label
    key = "".join(c if c.isalnum() else "_" for c in u).strip("_") or "signal"
    return {"signal": label, "air_drag": f"1/{grouped}",
            "coulomb_friction": f"{grouped}/s^2", "key": key}



class DecayDiagnosis:
    """A tip (or sensor) trace of a single free decay as a diagnosis problem.

    Parameters
    ----------
    t_s, x : (n,) ndarray
        Time (s) and signal (``unit``).
    f0_hz, zeta0 : float, optional
        Start values (e.g. from :func:`matcal.fit.trace.analyse_trace`).
    mode2_hz : float, optional
        Predicted second natural frequency (e.g. modal analysis); default: the
        residual's spectral peak above 1.5 f0.
    unit : str
        The signal's unit: "mm" for a video's tip trace, a sensor trace's own
        unit, "" when it has none (labelled :data:`SIGNAL_UNITS`). It sets
        the effect units (:func:`decay_units`) and the record's key names;
        for "mm" they are ``air_drag_per_mm`` and ``coulomb_mm_s2``.
    """

    kind = "decay"

    def __init__(self, t_s, x, f0_hz=None, zeta0=None, mode2_hz=None, unit: str = "mm"):
        t = np.asarray(t_s, float)
        x = np.asarray(x, float)
        if t.ndim != 1 or t.shape != x.shape or t.size < 20:
            raise InputError("a decay trace needs matching 1-D time and signal arrays (>= 20 samples)")
        self.t, self.x = t - t[0], x
        self.fs = 1.0 / float(np.median(np.diff(t)))
        if f0_hz is None or zeta0 is None:
            from ..fit.trace import analyse_trace
            an = analyse_trace(t, x)
            f0_hz, zeta0 = an.frequency_hz, an.damping_ratio
        self.f0, self.z0 = float(f0_hz), float(zeta0)
        self.mode2_hz = mode2_hz
        self.unit = str(unit or "")
        self.units = decay_units(self.unit)

    def candidates(self):
        env = np.abs(self.x - np.median(self.x))
        spread = np.percentile(env[: max(len(env) // 8, 5)], 95) / max(
            np.percentile(env[-max(len(env) // 8, 5):], 95), 1e-12)
        shows = {"": True,
                 # amplitude varies enough to show amplitude dependence
                 "amplitude_change": bool(spread > 1.5),
                 # a second mode (>= 2 f0) resolved by the sampling
                 "resolved_above_2f1": bool(self.fs > 2 * 2.0 * self.f0 * 1.2)}
        return tuple(c for c in DECAY_CANDIDATES if shows.get(REGISTRY[c].needs, False))

    def _layout(self, effects):
        a0 = np.abs(self.x - np.mean(self.x)).max()
        u = self.units
        ps = [Parameter("offset_mm", float(np.mean(self.x)), unit=u["signal"]),
              Parameter("amplitude_mm", float(a0), 0.0, 10 * a0 + 1e-9, unit=u["signal"]),
              Parameter("phase_rad", 0.0, -10.0, 10.0, unit="rad"),
              Parameter("frequency_hz", self.f0, 0.5 * self.f0, 2.0 * self.f0, unit="Hz"),
              Parameter("damping_ratio", max(self.z0, 1e-5), 0.0, 0.9, unit="1")]
        for e in effects:
            for d in REGISTRY[e].params:
                lo, hi = d.bounds
                if d.name == "mode2_hz":     # a second mode lies well above the first ...
                    lo, hi = 1.5 * self.f0, 0.5 * self.fs
                    if self.mode2_hz:        # ... near the model's f2 when there is a model
                        tol = 2 * registry.MODE2_TOLERANCE
                        lo, hi = max(lo, (1 - tol) * self.mode2_hz), min(hi, (1 + tol) * self.mode2_hz)
                ps.append(Parameter(d.name, d.null, lo, hi, unit=self.units.get(e, d.unit)))
        return ps

    @property
    def setup(self) -> SetUp:
        """The set-up the admissible ranges come from (f1, model f2, initial amplitude)."""
        a0 = float(np.abs(self.x - np.median(self.x)).max())
        return SetUp(f1_hz=self.f0, mode2_hz=self.mode2_hz, amplitude=a0)

    def model(self, p: dict) -> np.ndarray:
        """The decay signal with the effects whose parameters are in ``p`` (registry hooks)."""
        fd, z = p["frequency_hz"], p["damping_ratio"]
        w = 2 * math.pi * fd / math.sqrt(max(1 - z * z, 1e-12))
        parts = [registry.hook(e.name)(p, w) for e in registry.effects_for("decay")
                 if e.params[0].name in p and e.name != "gravity_prestress"]
        return decay_signal(self.t, p, parts)

    def _start(self, ps, effects, start):
        vals = {p.name: p.value for p in ps}
        if start is not None:
            vals.update({k: v for k, v in start.params.items() if k in vals})
        else:
            vals.update(self._phase_start(vals))
        if "second_mode" in effects and (start is None or "mode2_hz" not in start.params):
            vals.update(self._mode2_start(vals))
        if "backbone" in effects and (start is None or "backbone_shift" not in start.params):
            from .backbone import backbone_start      # start in the frequency sweep's basin
            vals.update(backbone_start(self.t, self.x, vals))
        return [dataclasses_replace(p, value=p.clipped(vals[p.name])) for p in ps]

    def _phase_start(self, vals):
        w = 2 * math.pi * self.f0
        e = np.exp(-self.z0 * w * self.t)
        M = np.stack([e * np.cos(w * self.t), e * np.sin(w * self.t), np.ones_like(self.t)], 1)
        a, b, c = np.linalg.lstsq(M, self.x, rcond=None)[0]
        return {"amplitude_mm": float(math.hypot(a, b)), "phase_rad": float(math.atan2(-b, a)),
                "offset_mm": float(c)}

    def _mode2_start(self, vals):
        r = self.x - self.model(vals)
        f2 = self.mode2_hz
        if f2 is None:
            spec = np.abs(np.fft.rfft(r * np.hanning(r.size)))
            fr = np.fft.rfftfreq(r.size, 1.0 / self.fs)
            sel = fr > 1.5 * self.f0
            f2 = float(fr[sel][np.argmax(spec[sel])]) if sel.any() else 3 * self.f0
        w2 = 2 * math.pi * f2
        M = np.stack([np.cos(w2 * self.t), np.sin(w2 * self.t)], 1) * \
            np.exp(-0.02 * w2 * self.t)[:, None]
        a, b = np.linalg.lstsq(M, r, rcond=None)[0]
        return {"mode2_hz": f2, "mode2_ratio": math.hypot(a, b) / max(vals["amplitude_mm"], 1e-12),
                "mode2_phase": math.atan2(-b, a), "mode2_zeta": 0.02}

    def fit(self, effects=(), start: Trial | None = None) -> Trial:
        ps = self._start(self._layout(effects), effects, start)
        names = [p.name for p in ps]

        def resid(xv):
            return self.model(dict(zip(names, xv))) - self.x

        try:
            res = least_squares_fit(resid, ps, residual_unit=self.unit, xtol=1e-12, ftol=1e-12,
                                    max_nfev=400, raise_on_failure=False)
        except ConvergenceError:
            raise
        r = np.asarray(res.residual)
        vals = {n: res.value(n) for n in names}
        summ = {"period_s": 1.0 / vals["frequency_hz"], "damping_ratio": vals["damping_ratio"]}
        summ.update({self.record_name(n): vals[n] for n in names if n not in (
            "offset_mm", "amplitude_mm", "phase_rad", "frequency_hz", "damping_ratio")})
        return Trial(float(r @ r), len(res.names), (r,), res, vals, None, tuple(effects), summ)

    def record_name(self, name: str) -> str:
        """An effect parameter's name in the record: its ``mm`` replaced by the trace's unit.

        ``coulomb_mm_s2`` -> ``coulomb_signal_s2`` for a trace without a unit;
        unchanged for a video (mm).
        """
        if self.unit == "mm" or "mm" not in name:
            return name
        return name.replace("mm", self.units["key"])

    def main_parameters(self, trial: Trial) -> dict:
        """``{"damping_ratio": (value, ci95 half-width), "frequency_hz": ...}``."""
        return {n: _value_halfwidth(trial.result.params[n]) for n in ("damping_ratio",
                                                                       "frequency_hz")}

    def mimicked_rms(self, current: Trial, trial: Trial) -> float:
        """RMS of what ``trial``'s effect explains that a tracker's error shapes could
        mimic (:func:`matcal.diagnose.trackerror.mimicked_rms`; rule (c))."""
        from .trackerror import mimicked_rms
        r0, r1 = np.asarray(current.result.residual), np.asarray(trial.result.residual)
        return mimicked_rms(self.t, self.x + r0, current.result.jacobian, r0 - r1)

    def local_explained_rms(self, current: Trial, trial: Trial, share: float = 0.9) -> float:
        """RMS of what ``trial``'s effect explains, over the shortest stretch of the trace
        that holds ``share`` of it (rule (c): the residual it lowers where it acts).

        A second mode that dies out within a few of its cycles explains a lot in the
        first frames and nothing after; its RMS over the whole trace would dilute it
        by the trace's length.
        """
        s = np.asarray(current.result.residual) - np.asarray(trial.result.residual)
        e = np.concatenate([[0.0], np.cumsum(s * s)])
        if not e[-1] > 0:
            return 0.0
        need = share * e[-1]
        hi = np.searchsorted(e, e[:-1] + need)        # first end holding ``need`` from each start
        ok = hi < e.size
        if not ok.any():
            return math.sqrt(e[-1] / s.size)
        m = int(np.min(hi[ok] - np.arange(s.size)[ok]))
        return math.sqrt(need / max(m, 1))

    def _backbone_points(self):
        """The trace's measured backbone on non-overlapping windows (computed once)."""
        if not hasattr(self, "_bb_points"):
            from .checks import backbone_points
            self._bb_points = backbone_points(self.t, self.x, self.f0)
        return self._bb_points

    def effect_value(self, trial: Trial, name: str) -> dict:
        """{value, unit, stderr, z, range, in_range, extra...} of an effect in ``trial``.

        An amplitude-dependent effect also carries ``signature``: how far the
        measured backbone resolves the change of damping ratio and frequency it
        predicts (:func:`matcal.diagnose.checks.resolved`; a claimed
        frequency change it does not resolve does not matter). ``second_mode`` is in range only with its frequency at the model's f2
        (when known) and never at a harmonic k f1 of the fitted mode.
        """
        eff = REGISTRY[name]
        pn, null = eff.param.name, eff.param.null
        p = trial.result.params[pn]
        se = trial.result.budget[pn]["statistical"].stderr
        setup = self.setup
        lo, hi = eff.range(setup)
        out = {"value": p.value, "unit": p.unit, "stderr": se,
               "z": abs(p.value - null) / se if se > 0 else math.inf,
               "max_correlation": _max_corr(trial.result, pn), "range": (lo, hi),
               "in_range": bool(lo <= p.value <= hi)}
        if eff.needs == "amplitude_change":      # its own signature on the measured backbone
            from .checks import resolved
            out["signature"] = resolved(name, trial.params, self._backbone_points())
        if not out["in_range"]:
            out["failed"] = [{"parameter": pn, "value": p.value, "unit": p.unit,
                              "range": [lo, hi], "why": "outside its physical range"}]
        if name == "second_mode":
            out.update(self._mode2_checks(trial, setup))
            out["in_range"] = bool(out["in_range"] and not out["failed_mode2"])
            if out["failed_mode2"]:
                out["failed"] = out.get("failed", []) + out["failed_mode2"]
            del out["failed_mode2"]
        return out

    def _mode2_checks(self, trial: Trial, setup: SetUp) -> dict:
        """The second mode's frequency: at the model's f2, not at a harmonic k f1.

        Returns ``frequency_hz``, ``frequency_range_hz``, ``model_mode2_hz``,
        ``harmonic`` (k or None) and ``failed_mode2`` (the checks it failed:
        parameter, its value, unit, range and why).
        """
        f2 = trial.params["mode2_hz"]
        f1 = trial.params["frequency_hz"]
        b = trial.result.budget
        f2_se = b["mode2_hz"]["statistical"].stderr
        k0 = max(int(round(f2 / f1)), 2) if f1 > 0 else 2
        se_diff = math.hypot(f2_se, k0 * b["frequency_hz"]["statistical"].stderr)
        pts = self._backbone_points()
        drift = float(np.ptp(pts["frequency_hz"])) if pts is not None else None
        flo, fhi = registry.mode2_frequency_range(setup)
        k = registry.harmonic_of(f2, f1, se_diff, drift)
        # the model's own f2 within the same resolution of k f1: the frequency cannot tell
        # the mode from the harmonic, its decay can
        rate = None
        if k is not None and self.mode2_hz and registry.harmonic_of(
                self.mode2_hz, f1, se_diff, drift) == k:
            rate = self._decays_unlike_harmonic(trial, k)
        if rate is not None:
            k = None
        failed = []
        if not flo <= f2 <= fhi:
            failed.append({"parameter": "mode2_hz", "value": f2, "unit": "Hz",
                           "range": [flo, fhi], "why": "not at the model's second mode"
                           if self.mode2_hz else "not above 1.5 f1"})
        if k is not None:
            failed.append({"parameter": "mode2_hz", "value": f2, "unit": "Hz",
                           "range": [k * f1, k * f1], "harmonic": k,
                           "why": "at a harmonic of the first mode"})
        out = {"frequency_hz": f2, "frequency_range_hz": (flo, fhi),
               "model_mode2_hz": self.mode2_hz, "harmonic": k,
               "f1_drift_hz": drift, "failed_mode2": failed}
        if rate is not None:
            out["not_a_harmonic"] = rate
        return out

    def _decays_unlike_harmonic(self, trial: Trial, k: int | None) -> dict | None:
        """A component at ``k f1`` within the frequency resolution that decays unlike a harmonic.

        A measurement harmonic of the swing (tracker nonlinearity in the
        position up to degree ``k``, large-swing kinematics) is phase-locked at
        exactly ``k f1`` and follows a power ``A1^j`` (``j <= k``) of the first
        mode's amplitude: decay rate ``j zeta1 w1``. A second mode decays at its
        own rate ``zeta2 w2``, several times faster for a strip whose damping
        rises with frequency; when the model's f2 lies at ``k f1`` within the
        fitted frequency's resolution the frequency cannot tell them apart, the
        decay can (asked only then, :meth:`_mode2_checks`). The harmonic is fitted
        in place of the mode (amplitude and phase by linear least squares on the
        trace less the refit's first mode, the best ``j`` of 0..k); the mode is
        not the harmonic when its two extra parameters (frequency, decay) lower
        the BIC (on the refit's effective point count) by more than the margin
        that tells look-alikes apart (:data:`matcal.diagnose.loop.AMBIGUITY_DBIC`).
        Returns both rates (1/s) and that BIC difference then, else None.
        """
        if k is None:
            return None
        from .loop import AMBIGUITY_DBIC, _neff
        p = dict(trial.params)
        w1 = 2 * math.pi * p["frequency_hz"]
        base = self.x - self.model(dict(p, mode2_ratio=0.0))
        rss_h, rh = math.inf, 0.0
        for j in range(k + 1):
            e = np.exp(-j * p["damping_ratio"] * w1 * self.t)
            M = np.stack([e * np.cos(k * w1 * self.t), e * np.sin(k * w1 * self.t)], 1)
            r = base - M @ np.linalg.lstsq(M, base, rcond=None)[0]
            if float(r @ r) < rss_h:
                rss_h, rh = float(r @ r), j * p["damping_ratio"] * w1
        n = max(float(_neff(trial.segments)), 3.0)
        rss_m = max(float(trial.rss), 1e-300)
        dbic = n * math.log(max(rss_h, 1e-300) / rss_m) - 2 * math.log(n)
        if not dbic > AMBIGUITY_DBIC:
            return None
        return {"mode2_decay_rate_1_s": p["mode2_zeta"] * 2 * math.pi * p["mode2_hz"],
                "harmonic_decay_rate_1_s": rh, "harmonic_delta_bic": dbic}

def _max_corr(result, pname, exclude=("E", "frequency_hz", "damping_ratio")) -> float:
    """Largest |statistical correlation| of ``pname`` with another varied nuisance or
    effect parameter (the main parameters in ``exclude`` may correlate: that is
    what the effect corrects)."""
    cov = result.statistical_covariance
    if cov is None or pname not in result.names:
        return 0.0
    d = np.sqrt(np.clip(np.diag(cov), 1e-300, None))
    with np.errstate(invalid="ignore"):          # undetermined parameters: inf / inf
        c = np.abs(cov / np.outer(d, d))
    i = result.names.index(pname)
    keep = [j for j, n in enumerate(result.names) if j != i and n not in exclude]
    return float(np.nanmax(c[i, keep])) if keep else 0.0


def dataclasses_replace(p, **kw):
    import dataclasses
    return dataclasses.replace(p, **kw)


# ------------------------------------------------------------------ gravity prestress
@dataclass(frozen=True)
class PrestressCheck:
    """Bending-only vs prestressed prediction of a hanging strip's first period.

    periods in s; errors relative to the measurement; ``gamma`` is the fitted
    share of the geometric (gravity) stiffness, 1 = full self-weight
    prestress, with its stderr from the period's; ``delta_bic`` compares the
    two models on the measured period with its stderr.
    """

    measured_period_s: float
    bending_only_period_s: float
    prestressed_period_s: float
    error_before: float
    error_after: float
    gamma: float
    gamma_stderr: float
    delta_bic: float
    material_share: float
    extra: dict = field(default_factory=dict)


def prestress_check(spec, E: float, measured_period_s: float, period_stderr_s: float,
                    model=None) -> PrestressCheck:
    """The ``gravity_prestress`` effect for a bending-only baseline (uses :mod:`matcal.solid`).

    The prestressed first mode has ``w^2 = w_mat^2 + w_geo^2`` (Rayleigh
    quotient split by the modal ``material_share``); the extension fits the
    geometric part's factor ``gamma`` to the measured period:
    ``gamma = (w_meas^2 - w_mat^2) / w_geo^2``.
    """
    from ..solid import StripModel, modal_analysis
    m = model or StripModel.from_specimen(spec)
    bend = modal_analysis(m, E, n_modes=1, prestress=False)
    pre = modal_analysis(m, E, n_modes=1, prestress=True)
    Tb, Tp = 1.0 / bend.frequencies_hz[0], 1.0 / pre.frequencies_hz[0]
    share = float(pre.material_share[0])
    w2 = (2 * math.pi / Tp) ** 2
    wm2, wg2 = share * w2, (1 - share) * w2
    wmeas2 = (2 * math.pi / measured_period_s) ** 2
    gamma = (wmeas2 - wm2) / wg2
    gamma_se = 2 * wmeas2 * period_stderr_s / measured_period_s / wg2
    chi_b = ((Tb - measured_period_s) / period_stderr_s) ** 2
    chi_p = ((Tp - measured_period_s) / period_stderr_s) ** 2
    return PrestressCheck(measured_period_s, Tb, Tp, Tb / measured_period_s - 1,
                          Tp / measured_period_s - 1, float(gamma), float(gamma_se),
                          float(chi_p - chi_b), share)
