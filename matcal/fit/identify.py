"""Which sag effects one photo can tell apart: the look-alike (identifiability) matrix.

For a strip and a modulus guess, the sag fit's own Jacobian (normal
distances + tip/root end terms of :class:`matcal.fit.modulus.SagProblem`,
rod model) is evaluated on the noise-free model curve with every sag effect
at its null value. Each effect column is projected orthogonally to the
parameters the fit always varies (ln E and the clamp-edge offset): what is
left is the effect's *signature* -- the part of its shape change that E
and the offset cannot absorb. Between two effects:

- ``correlation``: cosine of the angle between their signatures (1: the
  same shape change, one photo cannot tell them apart at any noise level);
- ``separation``: with effect A present at a typical magnitude, the
  chi-square by which the best fit with B instead of A is worse than the
  fit with A, ``|(I - P_B) s_A a|^2 / sigma^2`` (min over A -> B and
  B -> A): the BIC margin one photo gives between them at the stated noise
  (both refits have the same parameter count). The diagnosis calls two
  admissible refits ambiguous when their BIC differ by less than
  ``AMBIGUITY_DBIC`` (6), so :meth:`LookAlikes.pairs` lists exactly the
  pairs with a separation below it: what the loop will call ambiguous at
  that size of effect, unless one of the two would need a value outside its
  physical range (then physics tells them apart). The separation grows
  with the square of the effect's size over the noise.

The same matrix for two overhangs fitted jointly (one E and one set of
effect values; the clamp's compliance -- root angle per unit root moment --
shared) shows what a second view buys.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..diagnose.registry import REGISTRY

__all__ = ["LookAlikes", "look_alikes", "TYPICAL", "SAG_EFFECTS_COMPARED", "REMEDY",
           "SAME_SIGNATURE", "remedy"]

#: the sag effects a single photo is asked to separate (creep needs frames in time).
SAG_EFFECTS_COMPARED = ("parallax", "clamp_rotation", "gravity_tilt", "initial_curvature")
#: typical small magnitudes (internal parameter units): parallax 1 %, root 1 deg, tilt 1 deg,
#: stress-free curvature turning the free length by 0.1 rad (set per strip).
TYPICAL = {"parallax": 0.01, "clamp_rotation": math.radians(1.0),
           "gravity_tilt": math.radians(1.0), "initial_curvature": None}


#: |correlation| of two signatures above which one photo cannot tell them apart at any size.
SAME_SIGNATURE = 0.95

#: what tells a look-alike pair apart beyond one sag photo.
REMEDY = {
    frozenset(("clamp_rotation", "gravity_tilt")):
        "a second overhang (the root angle follows the root moment, a tilt does not) or the "
        "rest position of a hanging strip / a plumb line in the picture (fixes the tilt)",
    frozenset(("parallax", "gravity_tilt")):
        "the strip's measured width and length against the declared ones (parallax scales "
        "both), or a plumb line / hanging rest position for the tilt",
    frozenset(("parallax", "clamp_rotation")):
        "the measured arc length and width against the declared ones (parallax only), or a "
        "second overhang (the root angle follows the moment)",
    frozenset(("parallax", "initial_curvature")):
        "the measured arc length and width against the declared ones (parallax only), or a "
        "photo of the strip flipped over (stress-free curvature changes sign with it)",
    frozenset(("gravity_tilt", "initial_curvature")):
        "the strip flipped over (curvature changes sign, a tilt does not) or a plumb line",
    frozenset(("clamp_rotation", "initial_curvature")):
        "a second overhang (root angle follows the moment; curvature is fixed per length) or "
        "the strip flipped over",
}


def remedy(a: str, b: str) -> str:
    """What extra view, length or test separates effects ``a`` and ``b``."""
    return REMEDY.get(frozenset((a, b)), "a second overhang")


@dataclass(frozen=True)
class LookAlikes:
    """Correlation and separation of the sag effects' signatures.

    names : tuple of effect names; correlation, separation : (k, k) ndarrays
    (separation in chi-square units at ``sigma_mm``; diagonal nan);
    overhangs_mm : the overhang(s) fitted jointly; sigma_mm, points_per_mm.
    """

    names: tuple
    correlation: np.ndarray
    separation: np.ndarray
    overhangs_mm: tuple
    sigma_mm: float
    points_per_mm: float

    def pairs(self, min_separation: float | None = None, min_correlation: float = 0.0) -> list:
        """Pairs one measurement cannot tell apart at the typical magnitudes: separation
        below ``min_separation`` (default: the diagnosis' ambiguity margin,
        :data:`matcal.diagnose.loop.AMBIGUITY_DBIC` -- two admissible refits whose BIC
        differ by less are reported ``ambiguous``) and |correlation| at least
        ``min_correlation``; ``(a, b, correlation, separation)``, most alike first."""
        if min_separation is None:
            from ..diagnose.loop import AMBIGUITY_DBIC
            min_separation = AMBIGUITY_DBIC
        out = []
        k = len(self.names)
        for i in range(k):
            for j in range(i + 1, k):
                if self.separation[i, j] < min_separation and \
                        abs(self.correlation[i, j]) >= min_correlation:
                    out.append((self.names[i], self.names[j], float(self.correlation[i, j]),
                                float(self.separation[i, j])))
        return sorted(out, key=lambda p: -abs(p[2]))

    def to_dict(self) -> dict:
        return {"names": list(self.names), "overhangs_mm": list(self.overhangs_mm),
                "sigma_mm": self.sigma_mm, "points_per_mm": self.points_per_mm,
                "correlation": np.round(self.correlation, 4).tolist(),
                "separation": [[None if not np.isfinite(v) else float(v) for v in row]
                               for row in self.separation],
                "look_alikes": [{"names": [a, b], "correlation": c, "separation": s,
                                 "same_signature": bool(abs(c) >= SAME_SIGNATURE),
                                 "remedy": remedy(a, b)} for a, b, c, s in self.pairs()]}


def _view(spec, E, L, ppm, end_weight, face_weight_mm=0.0):
    """(Jacobian columns by name, root moment) of one overhang's sag fit at the null effects.

    ``face_weight_mm`` > 0: the clamp face's angle is measured too (its weight in the
    fit, mm/rad, :class:`matcal.fit.modulus.Centerline`)."""
    from .geometry import elastica_sag
    from .modulus import Centerline, SagProblem
    s = spec.replace(geometry={"clamp_mm": float(spec.geometry.length_mm - L)})
    n = max(int(round(L * ppm)) + 1, 12)
    rod = elastica_sag(s, E, n=n)
    seg = np.linalg.norm(np.diff(rod.centerline_mm, axis=0), axis=1)
    sm = np.concatenate([[0.0], np.cumsum(seg)])
    face = dict(clamp_angle_rad=0.0, clamp_angle_weight_mm=float(face_weight_mm)) \
        if face_weight_mm > 0 else {}
    meas = Centerline(sm[1:], rod.centerline_mm[1:], np.ones(n - 1), **face)
    prob = SagProblem(meas, s, model="rod", nuisances=("offset",), end_weight=end_weight)
    names, x0, _, _ = prob.layout(SAG_EFFECTS_COMPARED)
    x0[0] = math.log(E)
    _, J, _ = prob.residual_jacobian(x0, names)
    return dict(zip(names, J.T)), rod.root_moment_Nm_per_m


#: weight of the tip/root end terms, as ``fit-modulus`` weights them (0.1 px edge / 1 px end).
END_WEIGHT = 0.1


def look_alikes(spec, E_guess: float, overhangs_mm=None, *, sigma_mm: float = 0.05,
                points_per_mm: float = 2.0, end_weight: float = END_WEIGHT) -> LookAlikes:
    """The look-alike matrix of the sag effects for one overhang or several fitted jointly.

    Parameters
    ----------
    spec : Specimen (its strip and material; the test kind does not matter)
    E_guess : float, Pa
    overhangs_mm : sequence of float, optional
        Free lengths fitted jointly (default: the specimen's own).
    sigma_mm : float
        Centerline noise per point, mm.
    points_per_mm : float
        Centerline points per mm of arc length.
    end_weight : float
        Weight of the tangential tip/root terms relative to the points.
    """
    if spec.setup.test != "sag":
        spec = spec.replace(setup={"test": "sag", "clamp_side": "left"})
    Ls = tuple(float(v) for v in (overhangs_mm or (spec.geometry.free_length_mm,)))
    views = [_view(spec, E_guess, L, points_per_mm, end_weight) for L in Ls]
    M0 = views[0][1]
    rows = [len(v[0]["lnE"]) for v in views]
    off = np.cumsum([0] + rows)

    def stack(name, per_view_scale=None):
        col = np.zeros(off[-1])
        for i, (cols, M) in enumerate(views):
            f = 1.0 if per_view_scale is None else per_view_scale(M)
            col[off[i]:off[i + 1]] = f * cols[name]
        return col

    nuis = [stack("lnE")]
    for i, (cols, _) in enumerate(views):            # each view has its own offset
        for n in ("offset_x_mm", "offset_y_mm"):
            c = np.zeros(off[-1])
            c[off[i]:off[i + 1]] = cols[n]
            nuis.append(c)
    k0 = TYPICAL["initial_curvature"] or 0.1 / max(Ls)
    mags = dict(TYPICAL, initial_curvature=k0)
    pname = {n: REGISTRY[n].param.name for n in SAG_EFFECTS_COMPARED}
    sig = {}
    Q, _ = np.linalg.qr(np.stack(nuis, axis=1))
    for n in SAG_EFFECTS_COMPARED:
        # the clamp's compliance is shared: root angle proportional to each view's moment
        c = stack(pname[n], (lambda M: M / M0) if n == "clamp_rotation" else None)
        sig[n] = (c - Q @ (Q.T @ c)) * mags[n] / sigma_mm
    names = SAG_EFFECTS_COMPARED
    k = len(names)
    C = np.eye(k)
    S = np.full((k, k), np.nan)
    for i in range(k):
        for j in range(k):
            if i == j:
                continue
            a, b = sig[names[i]], sig[names[j]]
            C[i, j] = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
            lost_ab = a - b * (a @ b) / (b @ b)      # A present, B fitted instead
            lost_ba = b - a * (a @ b) / (a @ a)
            S[i, j] = float(min(lost_ab @ lost_ab, lost_ba @ lost_ba))
    return LookAlikes(names, C, S, Ls, float(sigma_mm), float(points_per_mm))
