"""Young's modulus from sag shapes: normal-distance least squares against a model.

The measured centerline(s) of a self-weighted cantilever are compared with
the model's deformed mid-line through *normal* distances
(:func:`matcal.fit.geometry.project_to_curve`); the fitted parameters are
``ln E`` (E is positive and its uncertainty relative), the nuisances asked
for and the extra parameters of any diagnosis effect:

``offset`` (nuisance)   translation (``offset_x_mm``, ``offset_y_mm``), null 0
``parallax``            scale factor on lengths (strip nearer the camera), null 1
``clamp_rotation``      root tangent angle (compliant clamp; gravity unchanged), rad
``gravity_tilt``        grid turned relative to gravity and the level clamp: rigid
                        rotation of the specimen, rad
``initial_curvature``   uniform stress-free curvature, 1/mm
``creep``               E(t) = E / (1 + r t) across frames, r in 1/s

The effects' parameters (names, null values, bounds, units) come from the
effect registry (:mod:`matcal.diagnose.registry`); their admissible ranges
live there too.

The Jacobian uses the forward model's analytic ``dcenterline_dE`` through the
projection (``dd/dq = -u . dc/dq``); effect parameters that enter the solve
(gravity angle, root angle, curvature) use one extra warm-started solve.

Uncertainty: statistical covariance (inflated by the residuals' lag-1
autocorrelation, since neighbouring centerline points are not independent)
plus propagated inputs. For a slender strip the shape depends on E only
through ``w L^3 / EI ~ rho / (E h^2)``, so ``d ln E / d ln h = -2`` and
``d ln E / d ln rho = 1``; the grid-scale error acts like a uniform scaling of
the measured points and is propagated by the implicit-function theorem
(:func:`matcal.fit.result.input_sensitivity`).

The forward models (:class:`SolidSag`, :class:`RodSag`, :func:`default_forward`)
live in :mod:`matcal.fit.sagforward` and are re-exported here.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, MeasurementError
from .geometry import elastica_sag, project_to_curve, rotate
from .result import (BudgetTerm, FitResult, Parameter, covariance_from_jacobian,
                     input_sensitivity, least_squares_fit)
from .sagforward import RodSag, SagCurve, SolidSag, default_forward

__all__ = ["Centerline", "SagCurve", "RodSag", "SolidSag", "SagProblem", "SagFit",
           "fit_modulus", "as_centerline", "SAG_EFFECTS", "DENSITY_REL_STD"]

#: relative 1-sigma density uncertainty assumed when none is given (maker's data).
DENSITY_REL_STD = 0.01
#: nuisance -> (parameter names, null values, bounds, units)
NUISANCES = {
    "offset": (("offset_x_mm", "offset_y_mm"), (0.0, 0.0), ((-5, 5), (-5, 5)), ("mm", "mm")),
}


def _terms(name: str):
    """(names, nulls, bounds, units) of a nuisance or of a sag effect of the registry."""
    from ..diagnose.registry import REGISTRY
    if name in NUISANCES:
        return NUISANCES[name]
    e = REGISTRY.get(name)
    if e is None or e.test != "sag":
        raise InputError(f"unknown sag effect or nuisance {name!r}")
    return (tuple(p.name for p in e.params), tuple(p.null for p in e.params),
            tuple(p.bounds for p in e.params), tuple(p.unit for p in e.params))


class _SagEffects(dict):
    """Read-only view: nuisance or sag effect -> (names, nulls, bounds, units), from the registry."""

    def __missing__(self, name):
        return _terms(name)

    def __contains__(self, name):
        try:
            _terms(name)
        except InputError:
            return False
        return True


#: name -> (parameter names, null values, bounds, units): the nuisances and the registry's sag effects.
SAG_EFFECTS = _SagEffects()


@dataclass(frozen=True)
class Centerline:
    """A measured centerline (what :func:`fit_modulus` needs of a StripMeasurement).

    s_mm : (m,) arc length from the clamp edge, mm; centerline_mm : (m, 2) lab
    frame, mm; confidence : (m,) weights 0-1; t_s : frame time, s (None for a
    photo); scale_rel_std : 1-sigma relative uncertainty of the mm/px scale.
    clamp_angle_rad : measured angle of the clamp block's face normal (towards
    the strip) in the lab frame, rad (None: not measured); clamp_angle_weight_mm :
    its weight in the fit, mm/rad = (the points' 1-sigma accuracy, mm) / (the
    angle's 1-sigma, rad); 0 leaves the face out.
    """

    s_mm: np.ndarray
    centerline_mm: np.ndarray
    confidence: np.ndarray
    t_s: float | None = None
    scale_rel_std: float = 0.0
    clamp_angle_rad: float | None = None
    clamp_angle_weight_mm: float = 0.0


def as_centerline(m, t_s=None) -> Centerline:
    """Coerce a StripMeasurement-like object (or a Centerline) to :class:`Centerline`."""
    xy = np.asarray(getattr(m, "centerline_mm"), float)
    if xy.ndim != 2 or xy.shape[1] != 2 or xy.shape[0] < 5:
        raise MeasurementError("a measured centerline needs at least 5 (x, y) points")
    s = np.asarray(getattr(m, "s_mm", np.r_[0, np.cumsum(np.linalg.norm(np.diff(xy, axis=0),
                                                                        axis=1))]), float)
    conf = getattr(m, "confidence", None)
    conf = np.ones(len(xy)) if conf is None else np.broadcast_to(np.asarray(conf, float),
                                                                 (len(xy),)).copy()
    ok = np.all(np.isfinite(xy), axis=1) & np.isfinite(conf) & (conf > 0)
    # a first point exactly at the origin is the lab frame's definition (the detected clamp
    # edge), not a measurement of the strip: its error is what the offset nuisance absorbs
    i0 = int(np.argmin(s))
    if s[i0] == 0.0 and np.all(xy[i0] == 0.0):
        ok[i0] = False
    if ok.sum() < 5:
        raise MeasurementError("fewer than 5 usable centerline points")
    rel = getattr(m, "scale_rel_std", None)
    if rel is None:
        mpp, mps = getattr(m, "mm_per_px", None), getattr(m, "mm_per_px_std", None)
        rel = (mps / mpp) if (mpp and mps) else 0.0
    t = t_s if t_s is not None else getattr(m, "t_s", None)
    ang = getattr(m, "clamp_angle_rad", None)
    wang = float(getattr(m, "clamp_angle_weight_mm", 0.0) or 0.0)
    face = ang is not None and math.isfinite(float(ang)) and wang > 0
    return Centerline(s[ok], xy[ok], conf[ok], None if t is None else float(t), float(rel),
                      float(ang) if face else None, wang if face else 0.0)


@dataclass(frozen=True)
class SagFit:
    """One fit of a :class:`SagProblem`: internal vector, result, per-frame residuals.

    ``residuals[j]`` are the (unweighted) signed normal distances of frame j's
    points, at ``s_mm[j]``; ``weighted`` is what the fit minimised.
    """

    x: np.ndarray
    names: tuple
    result: FitResult
    residuals: tuple          # per measurement (m_j,) signed normal distances, mm
    s_mm: tuple               # per measurement arc length of each residual
    curves: tuple             # per measurement model curve (n, 2), mm
    effects: tuple
    nuisances: tuple
    tip_residuals: np.ndarray = None   # (2 frames,) weighted tangential end distances (tip, root), mm
    weighted: np.ndarray = None        # the whole weighted residual vector the fit minimised
    face_residuals: np.ndarray = None  # (0 or 1,) weighted clamp-face angle term, mm

    @property
    def E(self) -> float:
        return self.result.value("E")

    @property
    def rss(self) -> float:
        return float(self.weighted @ self.weighted)

    @property
    def n_points(self) -> int:
        """Centerline points fitted (all frames; tip terms not counted)."""
        return int(sum(len(r) for r in self.residuals))


class SagProblem:
    """Measured centerlines + specimen + forward model; ``fit(effects)`` refits.

    ``end_weight`` scales the tangential end terms relative to the points
    (1: the ends are located as well as the points across the strip; a video
    locates the tip face ~10x worse than the edges, ``fit-modulus`` uses 0.1).
    """

    def __init__(self, measurements, spec, *, model=None, nuisances=("offset",),
                 weights="confidence", use_tip=True, density_rel_std=DENSITY_REL_STD,
                 end_weight=1.0):
        ms = measurements if isinstance(measurements, (list, tuple)) else [measurements]
        self.meas = [as_centerline(m) for m in ms]
        if spec.setup.test != "sag":
            raise InputError(f"fit_modulus needs a sag specimen, got test = {spec.setup.test!r}")
        self.spec = spec
        self.forward = default_forward(spec, model)
        self.nuisances = tuple(nuisances)
        self.use_tip = bool(use_tip)
        self.end_weight = float(end_weight)
        self.density_rel_std = float(density_rel_std)
        self.w = [np.sqrt(m.confidence) if weights == "confidence" else np.ones(len(m.s_mm))
                  for m in self.meas]
        self.times = np.array([m.t_s if m.t_s is not None else 0.0 for m in self.meas])
        #: (measured clamp-face angle rad, weight mm/rad) or None: the frames share one clamp
        self.face = next(((m.clamp_angle_rad, m.clamp_angle_weight_mm) for m in self.meas
                          if m.clamp_angle_rad is not None and m.clamp_angle_weight_mm > 0), None)
        self._cache = {}
        self._warm = None
        self.nsolve = 0
        #: shapes at any E from cached solves on a grid in ln E (:meth:`_solve_hermite`)
        #: when neither the clamp rotation nor the initial curvature is fitted: the
        #: plain fit and the refits then share their solves (the interpolation
        #: error, ~1e-9 mm at a 1 % grid, is far below any measurement's)
        self.share_solves = True

    # ------------------------------------------------------------ parameters
    def layout(self, effects=()):
        names, null, bounds, units = ["lnE"], [math.log(1e6)], [(math.log(1e2), math.log(1e10))], ["1"]
        for e in (*self.nuisances, *effects):
            n_, v_, b_, u_ = _terms(e)
            names += n_
            null += v_
            bounds += b_
            units += u_
        return names, np.array(null, float), bounds, units

    def _solve(self, E, ga, k0):
        key = (round(math.log(E), 12), round(ga, 12), round(k0, 14))
        if key not in self._cache:
            if len(self._cache) > 64:
                self._cache.clear()
            c = self.forward.solve(E, gravity_angle_rad=ga, kappa0_per_mm=k0, warm=self._warm)
            self._warm = c.state
            self._cache[key] = c
            self.nsolve += 1
        return self._cache[key]

    def _solve_hermite(self, E, ga, k0, step=0.01):
        """Shape at ``E`` by cubic Hermite interpolation in ln E between cached solves.

        Nodes every ``step`` in ln E carry the curve and ``E dc/dE``; the
        interpolation error is O(step^4) (~1e-9 mm at 1 %). Used when each
        frame has its own E (creep), so that the solves are shared across
        frames and iterations.
        """
        x = math.log(E)
        k = math.floor(x / step)
        tt = x / step - k
        a, b = self._solve(math.exp(k * step), ga, k0), self._solve(math.exp((k + 1) * step), ga, k0)
        ma, mb = a.dcenterline_dE * math.exp(k * step), b.dcenterline_dE * math.exp((k + 1) * step)
        h = (2 * tt ** 3 - 3 * tt ** 2 + 1, tt ** 3 - 2 * tt ** 2 + tt, -2 * tt ** 3 + 3 * tt ** 2,
             tt ** 3 - tt ** 2)
        dh = (6 * tt ** 2 - 6 * tt, 3 * tt ** 2 - 4 * tt + 1, -6 * tt ** 2 + 6 * tt, 3 * tt ** 2 - 2 * tt)
        c = h[0] * a.centerline_mm + h[1] * step * ma + h[2] * b.centerline_mm + h[3] * step * mb
        dcdx = (dh[0] * a.centerline_mm + dh[1] * step * ma + dh[2] * b.centerline_mm
                + dh[3] * step * mb) / step
        return SagCurve(a.s_mm, c, dcdx / E, None)

    # -------------------------------------------------------- model + jacobian
    def model_curves(self, x, names, with_jac=True):
        """Per measurement: curve (n, 2) and {param: dcurve (n, 2)}."""
        p = dict(zip(names, x))
        E0 = math.exp(p["lnE"])
        k = p.get("parallax", 1.0)
        phi, psi = p.get("clamp_rotation_rad", 0.0), p.get("gravity_tilt_rad", 0.0)
        k0, r = p.get("initial_curvature_per_mm", 0.0), p.get("creep_rate_per_s", 0.0)
        off = np.array([p.get("offset_x_mm", 0.0), p.get("offset_y_mm", 0.0)])
        ga = -phi                                   # gravity seen from the turned clamp
        shared = self.share_solves and not ({"clamp_rotation_rad", "initial_curvature_per_mm"}
                                            & p.keys())
        solve = self._solve_hermite if "creep_rate_per_s" in p or shared else self._solve
        out = []
        for t in self.times:
            Ej = E0 / (1.0 + r * t)
            base = solve(Ej, ga, k0)
            R = lambda v, a=psi + phi: rotate(v, a)  # noqa: E731
            core = R(base.centerline_mm)
            curve = off + k * core
            d = {}
            if with_jac:
                dE = k * R(base.dcenterline_dE) * Ej
                d["lnE"] = dE
                if "creep_rate_per_s" in p:
                    d["creep_rate_per_s"] = -dE * t / (1.0 + r * t)
                if "offset_x_mm" in p:
                    d["offset_x_mm"] = np.broadcast_to([1.0, 0.0], curve.shape)
                    d["offset_y_mm"] = np.broadcast_to([0.0, 1.0], curve.shape)
                if "parallax" in p:
                    d["parallax"] = core
                perp = k * rotate(core, math.pi / 2)
                if "gravity_tilt_rad" in p:
                    d["gravity_tilt_rad"] = perp
                if "clamp_rotation_rad" in p:
                    h = 1e-4
                    dga = (solve(Ej, ga + h, k0).centerline_mm - base.centerline_mm) / h
                    d["clamp_rotation_rad"] = perp - k * R(dga)
                if "initial_curvature_per_mm" in p:
                    h = 1e-5
                    dk = (solve(Ej, ga, k0 + h).centerline_mm - base.centerline_mm) / h
                    d["initial_curvature_per_mm"] = k * R(dk)
            out.append((curve, d))
        return out

    def residual_jacobian(self, x, names):
        """Weighted residual (normal distances, then one tip term per frame) and Jacobian.

        The end terms are the tangential distances of the measured tip (the
        point of largest ``s_mm``) from the model tip and of the measured root
        point from the model root: normal distances alone cannot tell a model
        curve that runs on past either measured end (order per frame: tip, root).
        """
        rs, Js, projs, tips, tipJ = [], [], [], [], []
        for m, w, (curve, d) in zip(self.meas, self.w, self.model_curves(x, names)):
            pr = project_to_curve(m.centerline_mm, curve)
            rs.append(w * pr.distance)
            J = np.zeros((len(m.s_mm), len(names)))
            for i, n in enumerate(names):
                if n in d:
                    J[:, i] = w * pr.derivative(np.asarray(d[n]))
            Js.append(J)
            projs.append(pr)
            if self.use_tip:
                vals, rows, _ = _end_terms(m, w * self.end_weight, curve, d, names)
                tips += vals
                tipJ += rows
        if self.face is not None:         # the block turns with the specimen (gravity tilt)
            ang, wf = self.face
            p = dict(zip(names, x))
            tips.append(wf * (p.get("gravity_tilt_rad", 0.0) - ang))
            tipJ.append([wf if n == "gravity_tilt_rad" else 0.0 for n in names])
        r = np.concatenate(rs + [np.asarray(tips, float)])
        J = np.vstack(Js + ([np.asarray(tipJ, float)] if tips else []))
        return r, J, projs

    # ------------------------------------------------------------------ fit
    def initial_lnE(self) -> float:
        """Coarse log-E scan with the rod elastica (fast), best RMS normal distance."""
        best = (math.inf, math.log(1e6))
        g = 9.81 * self.spec.material.density_kg_m3 * self.spec.geometry.thickness_m
        L = self.spec.geometry.free_length_m
        E_k1 = g * L ** 3 / self.spec.bending_stiffness_per_width(1.0)  # E for kappa = 1
        for lk in np.linspace(math.log(0.3), math.log(3000.0), 28):
            E = E_k1 / math.exp(lk)
            try:
                c = elastica_sag(self.spec, E, n=61, resolution=160).centerline_mm
            except Exception:  # noqa: BLE001 - a failed scan point is skipped
                continue
            rr = np.concatenate([project_to_curve(m.centerline_mm, c).distance for m in self.meas])
            v = float(np.mean(rr ** 2))
            if v < best[0]:
                best = (v, math.log(E))
        return best[1]

    def fit(self, effects=(), start: SagFit | None = None) -> SagFit:
        """Least squares with the nuisances and ``effects``; start from ``start`` if given."""
        names, x0, bounds, units = self.layout(effects)
        if start is not None:
            prev = dict(zip(start.names, start.x))
            x0 = np.array([prev.get(n, v) for n, v in zip(names, x0)])
        else:
            x0[0] = self.initial_lnE()
        params = [Parameter(n, float(v), b[0], b[1], unit=u)
                  for n, v, b, u in zip(names, x0, bounds, units)]
        memo = {}

        def rj(x):
            key = x.tobytes()
            if key not in memo:
                memo.clear()
                memo[key] = self.residual_jacobian(x, names)[:2]
            return memo[key]

        raw = least_squares_fit(lambda x: rj(x)[0], params, jac=lambda x: rj(x)[1],
                                residual_unit="mm", xtol=1e-8, ftol=1e-10, max_nfev=100,
                                raise_on_failure=True)
        x = np.array([raw.value(n) for n in names])
        r, J, projs = self.residual_jacobian(x, names)
        result = self._result(x, names, units, r, J, params)
        curves = tuple(c for c, _ in self.model_curves(x, names, with_jac=False))
        res = tuple(p.distance for p in projs)
        ntip = 2 * len(self.meas) if self.use_tip else 0
        npts = sum(len(m.s_mm) for m in self.meas)
        return SagFit(x, tuple(names), result, res, tuple(m.s_mm for m in self.meas), curves,
                      tuple(effects), self.nuisances, r[npts:npts + ntip].copy(), r.copy(),
                      r[npts + ntip:].copy())

    # ----------------------------------------------------------- uncertainty
    def _result(self, x, names, units, r, J, params) -> FitResult:
        E = math.exp(x[0])
        Jo = J.copy()
        Jo[:, 0] /= E
        out_names = ("E",) + tuple(names[1:])
        # the variance comes from the centerline: the face term adds information, and a
        # face the model cannot turn (no tilt fitted) is not scatter of the points
        rv = r.copy()
        if self.face is not None:
            rv[-1] = 0.0
        cov = covariance_from_jacobian(Jo, rv) * _correlation_inflation(r, self.meas)
        fitted = {"E": Parameter("E", E, math.exp(params[0].min), math.exp(params[0].max),
                                 unit="Pa")}
        for p, v in zip(params[1:], x[1:]):
            fitted[p.name] = dataclasses.replace(p, value=float(v))
        budget = {n: {"statistical": BudgetTerm("statistical", float(math.sqrt(max(cov[i, i], 0))),
                                                1.0, "statistical")}
                  for i, n in enumerate(out_names)}
        res = FitResult(params=fitted, names=out_names, covariance=cov, residual=r,
                        residual_unit="mm", budget=budget, jacobian=Jo,
                        statistical_covariance=cov.copy())._rebuilt(cov, budget)
        g = self.spec.geometry
        if g.thickness_tol_mm > 0:
            res = res.with_input_uncertainty("thickness", {"E": -2.0 * E / g.thickness_mm},
                                             g.thickness_tol_mm, "mm")
        if self.density_rel_std > 0:
            res = res.with_input_uncertainty("density", {"E": E}, self.density_rel_std,
                                             "1 (relative)")
        scale_std = max((m.scale_rel_std for m in self.meas), default=0.0)
        if scale_std > 0:
            projs = [project_to_curve(m.centerline_mm, c)
                     for m, (c, _) in zip(self.meas, self.model_curves(x, names, with_jac=False))]
            dr = [w * np.einsum("ij,ij->i", p.direction, m.centerline_mm)
                  for m, w, p in zip(self.meas, self.w, projs)]
            if self.use_tip:
                cs = [c for c, _ in self.model_curves(x, names, with_jac=False)]
                ends = []
                for m, w, c in zip(self.meas, self.w, cs):
                    _, _, dirs = _end_terms(m, w, c, {}, ())
                    ends += [self.end_weight * w[j] * tan @ m.centerline_mm[j] for j, tan in dirs]
                dr.append(np.array(ends))
            if self.face is not None:
                dr.append(np.zeros(1))          # an angle does not scale
            dr = np.concatenate(dr)
            sens = input_sensitivity(Jo, dr)
            res = res.with_input_uncertainty("scale", dict(zip(out_names, sens)), scale_std,
                                             "1 (relative)")
        return _identifiability_notes(res, self.spec)


def _end_terms(m, w, curve, d, names):
    """Tangential end residuals of one frame: (values, Jacobian rows, [(point index, tangent)]).

    Tip: measured point of largest ``s_mm`` against the model tip. Root: the
    measured point of smallest ``s_mm`` against the model point at that arc
    length (chord length along the model polyline; the clamp edge itself when
    the measurement starts there).
    """
    seg = np.linalg.norm(np.diff(curve, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    jt, jr = int(np.argmax(m.s_mm)), int(np.argmin(m.s_mm))
    i = int(np.clip(np.searchsorted(cum, m.s_mm[jr], side="right") - 1, 0, len(seg) - 1))
    f = float(np.clip((m.s_mm[jr] - cum[i]) / max(seg[i], 1e-300), 0.0, 1.0))
    specs = ((jt, lambda q: q[-1], lambda q: q[-1] - q[-2]),
             (jr, lambda q: (1 - f) * q[i] + f * q[i + 1], lambda q: q[i + 1] - q[i]))
    vals, rows, dirs = [], [], []
    for j, at, chord_of in specs:
        chord = chord_of(curve)
        ln = np.linalg.norm(chord)
        tan = chord / ln
        gap = m.centerline_mm[j] - at(curve)
        vals.append(w[j] * tan @ gap)
        row = []
        for n in names:
            if n not in d:
                row.append(0.0)
                continue
            dn = np.asarray(d[n])
            dch = chord_of(dn)
            dtan = (dch - tan * (tan @ dch)) / ln
            row.append(w[j] * (dtan @ gap - tan @ at(dn)))
        rows.append(row)
        dirs.append((j, tan))
    return vals, rows, dirs


def _correlation_inflation(r, meas) -> float:
    """Variance factor (1 + rho) / (1 - rho) for lag-1 correlated residuals (>= 1)."""
    num, den, i0 = 0.0, 0.0, 0
    for m in meas:
        n = len(m.s_mm)
        seg = r[i0:i0 + n][np.argsort(m.s_mm)]
        i0 += n
        seg = seg - seg.mean()
        num += float(seg[1:] @ seg[:-1])
        den += float(seg @ seg)
    rho = min(max(num / den if den > 0 else 0.0, 0.0), 0.95)
    return (1.0 + rho) / (1.0 - rho)


def _identifiability_notes(res: FitResult, spec) -> FitResult:
    idf = res.identifiability["E"]
    kappa = spec.heavy_elastica_number(res.value("E"))
    stat = res.budget["E"]["statistical"].stderr / res.value("E")
    notes = []
    if stat > 0.05 or idf.sensitivity < 0.5 * res.rms:
        notes.append(f"E barely determined by the shape: a 1 % change of E moves the curve by "
                     f"{idf.sensitivity:.3g} mm RMS (residual {res.rms:.3g} mm, statistical "
                     f"stderr {100 * stat:.1f} %); wL^3/EI = {kappa:.0f}: a shorter overhang "
                     f"determines E better (see `matcal plan`)")
    elif kappa > 300:
        notes.append(f"wL^3/EI = {kappa:.0f}: the strip hangs nearly straight down; E rests on "
                     "the curve near the clamp")
    return res.with_warning(*notes) if notes else res


def fit_modulus(measurements, spec, *, model=None, nuisances=("offset",), effects=(),
                start=None, density_rel_std=DENSITY_REL_STD) -> FitResult:
    """E from one or several measured sag centerlines.

    Parameters
    ----------
    measurements : StripMeasurement-like or list of them
        Objects with ``centerline_mm`` (m, 2) lab frame, ``s_mm`` (m,),
        ``confidence`` (m,), optionally ``t_s`` and ``scale_rel_std`` (or
        ``mm_per_px``/``mm_per_px_std``). Several frames are fitted jointly
        (one E; with ``effects=("creep",)`` E is the modulus at t = 0).
    spec : Specimen
        A sag specimen.
    model : forward model, "rod", "solid" or None
        None: the finite-element strip (:class:`SolidSag`) if available.
    nuisances : tuple of str
        ``("offset",)`` (2 parameters) or ``()``.
    effects : tuple of str
        Diagnosis effects to include (see :data:`SAG_EFFECTS`).
    density_rel_std : float
        1-sigma relative uncertainty of the density (default 1 %, a maker's
        datasheet value; the specimen file has no key for it).

    Returns
    -------
    FitResult
        ``E`` (Pa) with total stderr/ci95 and budget (statistical, thickness,
        density, scale), nuisance/effect parameters, normal-distance residual (mm).
    """
    return SagProblem(measurements, spec, model=model, nuisances=nuisances,
                      density_rel_std=density_rel_std).fit(effects, start=start).result
