"""Tip trace of a decay video: ``t_s, x_mm, y_mm, quality`` in the lab frame.

Algorithm (:func:`track_tip`)
-----------------------------
1. On the first frame: the grid gives the camera model (unless one is
   passed in), :func:`matcal.video.strip.measure_strip` gives the clamp edge
   (lab origin), the strip look, its apparent width and the tip.
2. The paper model and the grid-ink colour direction are computed once
   (the paper does not move); each frame, the frame itself is sampled
   bilinearly only where needed and turned into the ink-free darkness ``E``
   at those points.
3. Eight stations one strip width apart above the predicted tip
   (constant-velocity prediction) are measured across the strip in one
   batch (sub-pixel half-level edges, as in :mod:`matcal.video.strip`; rim
   pairs for a translucent strip), a straight line is fitted through their
   centres and the tip is the end edge along it. Motion blur smears the band
   sideways; the band centre is still the exposure-average position. A tip
   that jumps along the strip by more than half a width is rejected.
   A translucent strip's stations are its two refracting rims on ``E``
   (rim pair of the expected width, within 20 %); where fewer than half the
   stations show them, the lightening image
   (:func:`matcal.video.strip.lightening`, box match of the known width,
   grid-line mask computed once) is used -- or, for a strip followed on its
   band whose first frame shows it better there, the grid lines'
   attenuation (:func:`matcal.video.translucent.attenuation`: the share of
   the lines' darkness the strip takes away, strip-free paper computed
   once). Its tip is the end rim
   (:func:`matcal.video.march.end_rim`: darker inside the band than beside
   it, so a grid line crossing the strip is not taken for it), rejected
   when off the first frame's clamp-to-tip distance by more than half a width.
4. Optional stations at fixed arc lengths are read along their first-frame
   normals (small-amplitude reading: the lateral band position at that station).

``quality`` (0..1) is the fraction of stations found times the edge
contrast relative to the first frame; a frame where the tip is lost gets
NaN positions and quality 0, and the next frame searches from the last tip.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, MeasurementError
from .io import MediaReader, open_media
from .clamp import fit_line
from .march import edges_box, edges_rims, end_rim, sample_image
from .strip import lab_axes, measure_strip, paper_model
from .translucent import (attenuation, attenuation_model, grid_line_mask, lightening,
                          tip_translucent)

__all__ = ["track_tip", "save_trace", "TipTracker"]

log = logging.getLogger(__name__)


#: narrowest translucent strip (px) followed on its rims frame by frame; a
#: narrower one is followed on its lightened band. Each rim's centroid window
#: is +-1.5 px and a rim with blur ~3 px wide: at 9 px (matcal.synth, 800x450)
#: the rim trace carried a motion-correlated bias (period -0.14 %, band: -0.02 %),
#: at 20 px (independent generator, 1280x720) it is the better one (tip +-0.04 mm).
RIM_MIN_PX = 16.0

#: smallest first-frame followed length, share of the free length, read as
#: reaching the tip (the length tolerance and a strip's bend over the clamp
#: edge stay within 3 %); a shorter one is warned about (``attrs["followed_fraction"]``)
FOLLOWED_MIN = 0.97


@dataclass
class _State:
    tip: np.ndarray        # px
    vel: np.ndarray        # px / frame
    t: np.ndarray          # unit tangent towards the tip


class TipTracker:
    """Per-frame tip localisation set up on a first frame (see module doc).

    Parameters
    ----------
    image : (h, w, 3) uint8 BGR
        First frame (strip visible, clamp visible).
    camera : CameraModel
    spec : Specimen
    stations_mm : sequence of float, optional
        Arc lengths (mm from the clamp edge) whose lateral position is also read.
    """

    def __init__(self, image, camera, spec, stations_mm=None, reach_w: float = 8.0):
        self.camera, self.spec = camera, spec
        m = measure_strip(image, camera, spec)
        self.first = m
        self.look = m.look
        mmpp = camera.mm_per_px
        self.w = float(np.median(m.width_mm)) / mmpp          # apparent width, px
        #: translucent: followed on its rims when the first frame was and the strip
        #: is resolved (RIM_MIN_PX), else on the lightened band
        self.rims = m.look != "opaque" and not m.band and self.w >= RIM_MIN_PX
        paper, self.ink = paper_model(image.astype(np.float32), camera.pitch_mm / mmpp, self.w)
        self.paper = np.ascontiguousarray(paper + 1.0)
        # translucent: grid-line pixels (static paper) for the lightening image
        self.lines = None if self.look == "opaque" else grid_line_mask(image, camera, self.w)
        #: a band-followed strip's per-frame feature: the lightening, or the grid
        #: lines' attenuation where that shows the first frame's strip better
        self._amodel = None
        if m.band:
            amodel = attenuation_model(image, camera, self.w)
            feats = [lightening(image, self.w, line_mask=self.lines),
                     attenuation(image, camera, self.w, model=amodel)]
            snr = [_band_snr(f, m.centerline_px, self.w) for f in feats]
            if snr[1] > snr[0]:
                self._amodel = amodel
        self.origin_mm = camera.px_to_mm(m.origin_px[None])[0]
        self.axes = lab_axes(spec.setup.clamp_side)
        c = m.centerline_px
        t = c[-1] - c[-4]
        self.state = _State(tip=m.tip_px.copy(), vel=np.zeros(2), t=t / np.linalg.norm(t))
        self.con0 = None
        self.stations = self._setup_stations(m, stations_mm)
        self.reach = float(reach_w)
        #: station spacing along the strip, in strip widths
        self.station_step = 1.0
        #: smallest accepted quality (stations found x contrast relative to the
        #: first frame; motion blur over twice the strip width still gives ~0.3)
        self.min_quality = 0.15
        #: largest tip move along the strip between frames, px (larger: rejected)
        self.max_along_px = 0.5 * self.w
        #: translucent: first-frame clamp-to-tip distance, px (an inextensible
        #: hanging strip keeps it; a tip drifting along the strip is rejected)
        self.reach0 = float(np.hypot(*(m.tip_px - m.origin_px)))
        #: first frame's followed arc length over the free length: an inextensible
        #: strip, at paper scale (parallax can only lengthen it), reads >= ~1
        self.followed = float(m.s_mm[-1] / spec.geometry.free_length_mm)

    def _setup_stations(self, m, stations_mm):
        if not stations_mm:
            return []
        out = []
        for s in stations_mm:
            if not 0 < s < m.s_mm[-1]:
                raise InputError(f"station {s} mm is outside the strip (0..{m.s_mm[-1]:.1f} mm)")
            p = np.array([np.interp(s, m.s_mm, m.centerline_px[:, i]) for i in range(2)])
            q = np.array([np.interp(s + 0.5, m.s_mm, m.centerline_px[:, i]) for i in range(2)])
            t = (q - p) / np.linalg.norm(q - p)
            out.append((float(s), p, t))
        self._st_pos = [p.copy() for _, p, _ in out]
        return out

    # ------------------------------------------------------------ per frame
    def _E_at(self, image, pts):
        """Ink-free darkness at sub-pixel points (..., 2) px (bilinear image, then E)."""
        import cv2
        m = np.ascontiguousarray(pts.reshape(-1, 1, 2), dtype=np.float32)
        img = cv2.remap(image, m[..., 0], m[..., 1], cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REPLICATE).astype(np.float32)
        pap = cv2.remap(self.paper, m[..., 0], m[..., 1], cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REPLICATE)
        D = 1.0 - (img + 1.0) / pap
        perp = D - (D @ self.ink)[..., None] * self.ink
        return np.sqrt(np.sum(perp * perp, axis=-1)).reshape(pts.shape[:-1])

    def _profiles(self, image, P, t, rims=False):
        """Feature across the strip at stations P (m, 2) (normal to t), averaged over 5 px along.

        Opaque: ink-free darkness E; translucent: the lightening image of
        the current frame (set by :meth:`step`).
        """
        n = np.array([-t[1], t[0]])
        o = np.arange(-1.6 * self.w, 1.6 * self.w + 0.125, 0.25)
        along = np.arange(-2.0, 2.5, 1.0)
        pts = (P[:, None, None, :] + along[None, :, None, None] * t
               + o[None, None, :, None] * n)
        if self.look == "opaque" or rims:
            return o, self._E_at(image, pts).mean(axis=1)
        return o, sample_image(self._L, pts).mean(axis=1)

    def _centres(self, image, P, t):
        """Band centres (m, 2), valid (m,), contrast (m,) at stations P across direction t."""
        if self.rims:
            o, V = self._profiles(image, P, t, rims=True)
            lo, hi, con = _stack([edges_rims(o, v, self.w) for v in V])
            wid = hi - lo
            ok = np.isfinite(wid) & (np.abs(wid / self.w - 1) < 0.2) & (con > 0)
            n = np.array([-t[1], t[0]])
            cs = P + (0.5 * (lo + hi))[:, None] * n
            if ok.sum() >= max(3, 0.75 * len(P)) and _straight(cs[ok], 0.1 * self.w):
                return cs, ok, con
        o, V = self._profiles(image, P, t)
        if self.look == "opaque":
            lo, hi, con = _edges_opaque_batch(o, V, self.w)
        else:
            lo, hi, con = _stack([edges_box(o, v, self.w) for v in V])
        wid = hi - lo
        ok = np.isfinite(wid) & (wid > 0.6 * self.w) & (wid < 1.5 * self.w) & (con > 0)
        n = np.array([-t[1], t[0]])
        return P + (0.5 * (lo + hi))[:, None] * n, ok, con

    def _end(self, image, c, d):
        """Tip along d from the centre point c near the end (opaque: half level; translucent: end rim)."""
        if self.look != "opaque":
            return self._end_translucent(image, c, d)
        n = np.array([-d[1], d[0]])
        o = np.arange(-1.0 * self.w, 3.0 * self.w, 0.25)
        lat = np.linspace(-0.3, 0.3, 5) * self.w
        pts = c + o[None, :, None] * d + lat[:, None, None] * n
        v = self._E_at(image, pts).mean(axis=0)
        inner, outer = np.median(v[o < 0]), np.median(v[o > 2.2 * self.w])
        half = 0.5 * (inner + outer)
        k = np.nonzero((o > 0) & (v < half))[0]
        if len(k) == 0 or inner - outer <= 0:
            return None
        k = k[0]
        return c + (o[k - 1] + 0.25 * (v[k - 1] - half) / (v[k - 1] - v[k])) * d

    def _end_translucent(self, image, c, d):
        """Tip of a translucent strip: of the end rim on ``E`` (:func:`end_rim`, when
        followed on its rims) and the lightened band's end (:func:`tip_translucent`),
        the one nearer the first frame's clamp-to-tip distance (the strip does not
        stretch); None if neither."""
        s = end_rim(lambda q: self._E_at(image, q), c, d, self.w) if self.rims else None
        cands = [] if s is None else [c + s * d]
        band = tip_translucent(lambda q: sample_image(self._L, q),
                               lambda q: self._E_at(image, q), c, d, self.w)
        if band is not None:
            cands.append(band)
        if not cands:
            return None
        gap = [abs(np.hypot(*(p - self.first.origin_px)) - self.reach0) for p in cands]
        return cands[int(np.argmin(gap))]

    def _shift(self, image, P, t, half_w: float = 4.0):
        """Lateral offset (px) of the band from stations P (m, 2) across t, searched
        within ``half_w`` widths: box match of the strip's width on each
        station's profile, median over the stations; 0 when none is found."""
        from .root import band_score
        n = np.array([-t[1], t[0]])
        o = np.arange(-half_w * self.w, half_w * self.w + 0.25, 0.5)
        along = np.arange(-2.0, 2.5, 2.0)
        pts = (P[:, None, None, :] + along[None, :, None, None] * t
               + o[None, None, :, None] * n)
        V = (self._E_at(image, pts) if self.look == "opaque"
             else sample_image(self._L, pts)).mean(axis=1)
        best = []
        for v in V:
            sc = band_score(v, 0.5, 0.5 * self.w)
            if np.isfinite(sc).any() and np.nanmax(sc) > 0:
                best.append(o[int(np.nanargmax(sc))])
        return float(np.median(best)) if len(best) >= max(3, len(P) // 2) else 0.0

    def _locate(self, image, pred, t):
        """Tip (px), tangent and quality around the predicted tip; None if lost.

        The band is first searched across the strip within four widths of
        the prediction (:meth:`_shift`), then measured sub-pixel there.
        """
        ks = np.arange(self.reach, 0.99, -self.station_step)
        P = pred - (ks * self.w)[:, None] * t
        sh = self._shift(image, P, t) * np.array([-t[1], t[0]])
        P, pred = P + sh, pred + sh
        cs, ok, con = self._centres(image, P, t)
        if ok.sum() < max(3, len(ks) // 2):
            return None
        c, d = fit_line(cs[ok])
        d = d if d @ t > 0 else -d
        last = cs[ok][-1]
        tip = self._end(image, c + ((last - c) @ d) * d, d)
        if tip is None or not np.all(np.isfinite(tip)):
            return None
        cm = float(np.median(con[ok]))
        if self.con0 is None:
            self.con0 = cm
        return tip, d, ok.sum() / len(ks) * min(cm / self.con0, 1.0)

    def _stations_at(self, image):
        """Band centre of each station on its first-frame normal line (followed frame to frame)."""
        vals = []
        for j, (s, p0, t) in enumerate(self.stations):
            p, ok = self._st_pos[j], False
            n = np.array([-t[1], t[0]])
            for _ in range(2):                    # measure, then re-centre once
                c, good, _ = self._centres(image, p[None], t)
                ok = bool(good[0])
                if not ok:
                    break
                p = p0 + ((c[0] - p0) @ n) * n    # stay on the station's normal
            vals.append(p if ok else np.full(2, np.nan))
            if ok:
                self._st_pos[j] = p
        return vals

    def to_lab(self, px) -> np.ndarray:
        """Image px (n, 2) -> lab mm (n, 2)."""
        mm = self.camera.px_to_mm(np.asarray(px, float).reshape(-1, 2)) - self.origin_mm
        return mm @ self.axes.T

    def step(self, image):
        """Tip of one frame -> (tip px (2,), quality, station px list)."""
        s = self.state
        if self._amodel is not None:
            self._L = attenuation(image, self.camera, self.w, model=self._amodel)
        elif self.look != "opaque":
            self._L = lightening(image, self.w, line_mask=self.lines)
        pred = s.tip + s.vel
        r = self._locate(image, pred, s.t)
        if r is None:                         # lost: search wider around the last tip
            r = self._locate(image, s.tip, s.t)
        if r is None:
            s.vel = np.zeros(2)
            return np.full(2, np.nan), 0.0, self._stations_at(image)
        if np.hypot(*(r[0] - pred)) > 0.2 * self.w:   # prediction was off: re-centre once
            r = self._locate(image, r[0], r[1]) or r
        tip, t, q = r
        if q < self.min_quality:              # a faint look-alike (an occluder's edge)
            s.vel = np.zeros(2)
            return np.full(2, np.nan), 0.0, self._stations_at(image)
        if self.look != "opaque":
            return self._accept_translucent(image, tip, t, q, pred)
        if abs((tip - s.tip) @ s.t) > self.max_along_px:
            # a hanging tip moves sideways; a jump along the strip is a false end edge
            s.vel = np.zeros(2)
            s.tip = s.tip + ((tip - s.tip) @ np.array([-s.t[1], s.t[0]])) * np.array([-s.t[1], s.t[0]])
            return np.full(2, np.nan), 0.0, self._stations_at(image)
        s.vel, s.tip, s.t = tip - s.tip, tip, t
        return tip, q, self._stations_at(image)


    def _accept_translucent(self, image, tip, t, q, pred):
        """Accept a translucent tip unless it is off the first frame's clamp-to-tip
        distance (a false end: the state follows its direction at that distance,
        the frame is NaN) or far from the prediction (another feature)."""
        s = self.state
        rel = tip - self.first.origin_px
        dist = float(np.hypot(*rel))
        if np.hypot(*(tip - pred)) > 1.5 * self.w and abs(dist - self.reach0) <= self.max_along_px:
            s.vel = np.zeros(2)
            return np.full(2, np.nan), 0.0, self._stations_at(image)
        if abs(dist - self.reach0) > self.max_along_px:
            fixed = self.first.origin_px + self.reach0 * rel / dist
            if np.hypot(*(fixed - pred)) <= 1.5 * self.w:
                s.vel, s.tip = fixed - s.tip, fixed
            else:
                s.vel = np.zeros(2)
            return np.full(2, np.nan), 0.0, self._stations_at(image)
        s.vel, s.tip, s.t = tip - s.tip, tip, t
        return tip, q, self._stations_at(image)


def _band_snr(F, centre_px, w) -> float:
    """Contrast of the band in feature image ``F`` along a mid-line (n, 2) px over
    the feature's scatter beside it: median box-minus-flank score across the
    mid-line's stations (one width apart) over 1.48 MAD of the score two
    to three widths beside the strip."""
    from .root import band_score
    c = np.asarray(centre_px, float)
    seg = np.hypot(*np.diff(c, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    at = np.arange(2.0 * w, s[-1] - 1.0 * w, w)
    if len(at) < 4:
        return 0.0
    P = np.column_stack([np.interp(at, s, c[:, i]) for i in range(2)])
    T = np.column_stack([np.interp(at + 1.0, s, c[:, i]) for i in range(2)]) - P
    T /= np.linalg.norm(T, axis=1, keepdims=True)
    N = np.column_stack([-T[:, 1], T[:, 0]])
    o = np.arange(-4.25 * w, 4.25 * w + 0.25, 0.5)
    v = sample_image(F, P[:, None, :] + o[None, :, None] * N[:, None, :])
    sc = np.array([band_score(r, 0.5, 0.5 * w) for r in np.nan_to_num(v)])
    on = sc[:, np.argmin(np.abs(o))]
    off = sc[:, (np.abs(o) >= 2.0 * w) & (np.abs(o) <= 3.0 * w)].ravel()
    off = off[np.isfinite(off)]
    if len(off) < 10:
        return 0.0
    mad = 1.4826 * np.median(np.abs(off - np.median(off)))
    return float((np.median(on) - np.median(off)) / max(mad, 1e-6))


def _straight(pts, tol_px) -> bool:
    """True when the points (m, 2) px lie within ``tol_px`` rms of their fitted line."""
    c, d = fit_line(pts)
    r = (pts - c) @ np.array([-d[1], d[0]])
    return bool(np.sqrt(np.mean(r * r)) < tol_px)


def _stack(found):
    """(left, right, contrast) arrays (m,) from a list of edge-finder results (None: NaN)."""
    return tuple(np.array([x[i] if x else np.nan for x in found]) for i in range(3))


def _edges_opaque_batch(o, V, w):
    """Half-level crossings of plateau profiles V (m, n_o) -> left, right, contrast (m,)."""
    inner = np.median(V[:, np.abs(o) < 0.25 * w], axis=1)
    outer = np.median(V[:, np.abs(o) > 0.8 * w], axis=1)
    half = 0.5 * (inner + outer)
    above = V > half[:, None]
    c0 = int(np.argmin(np.abs(o)))
    idx = np.arange(len(o))
    below_l = np.where(~above & (idx < c0), idx, -1).max(axis=1)
    below_r = np.where(~above & (idx > c0), idx, len(o)).min(axis=1)
    ok = above[:, c0] & (below_l >= 0) & (below_r < len(o))
    kl, kr = np.clip(below_l, 0, len(o) - 2), np.clip(below_r, 1, len(o) - 1)
    r = np.arange(len(V))
    step = o[1] - o[0]
    fl = (V[r, kl + 1] - half) / (V[r, kl + 1] - V[r, kl] + 1e-12)
    fr = (V[r, kr - 1] - half) / (V[r, kr - 1] - V[r, kr] + 1e-12)
    lo = np.where(ok, o[kl + 1] - fl * step, np.nan)
    hi = np.where(ok, o[kr - 1] + fr * step, np.nan)
    return lo, hi, inner - outer


def _reader(media) -> MediaReader:
    if isinstance(media, MediaReader):
        return media
    return open_media(media)


def track_tip(media, camera=None, spec=None, stations_mm=None, progress=None,
              max_frames: int | None = None):
    """Track the strip tip through a decay video.

    Parameters
    ----------
    media : path or MediaReader
        Video, image sequence (see :func:`matcal.video.io.open_media`).
    camera : CameraModel, optional
        Camera model; when None the grid is calibrated on the first frame.
    spec : Specimen
        Strip thickness/length and clamp side (``"top"`` for a decay).
    stations_mm : sequence of float, optional
        Extra arc lengths from the clamp edge to read (columns ``x_s<S>_mm``, ``y_s<S>_mm``).
    progress : callable(done, total), optional
        Called after each frame (for a progress bar).
    max_frames : int, optional
        Stop after this many frames.

    Returns
    -------
    pandas.DataFrame
        Columns ``t_s`` (s), ``x_mm``, ``y_mm`` (lab frame: origin at the clamp
        edge on the mid-line, y up; paper-plane scale), ``quality`` (0..1),
        ``lost`` (1 where the tip was not found: positions NaN, quality 0;
        a warning says how many), then the station columns. ``df.attrs`` holds the camera summary and the
        timing report (dropped / duplicated frames), ``attrs["camera"]``
        (:meth:`CameraModel.to_dict`) and ``attrs["followed_fraction"]`` (the
        first frame's followed arc length over the free length; below
        :data:`FOLLOWED_MIN` a warning says the traced point is short of the tip).

    Raises
    ------
    InputError
        Missing spec, bad media.
    MeasurementError
        No grid, no clamp or strip in the first frame, or the tip lost in
        more than half of the frames.
    """
    import pandas as pd
    from .grid import calibrate_grid
    if spec is None:
        raise InputError("track_tip needs the specimen (strip thickness, length, clamp side)")
    reader = _reader(media)
    total = reader.n_frames if max_frames is None else min(reader.n_frames, max_frames)
    rows, tracker = [], None
    for fr in reader:
        if max_frames is not None and fr.index >= max_frames:
            break
        if tracker is None:
            if camera is None:
                camera = calibrate_grid(fr.image, pitch_mm=spec.setup.grid_pitch_mm)
            tracker = TipTracker(fr.image, camera, spec, stations_mm)
        tip, q, st = tracker.step(fr.image)
        rows.append((fr.t_s, tip, q, st))
        if progress is not None:
            progress(len(rows), total)
    if tracker is None:
        raise InputError(f"no frame in {reader.path}")
    return _frame(rows, tracker, reader, camera, pd)


def _frame(rows, tracker, reader, camera, pd):
    t = np.array([r[0] for r in rows])
    tips = np.array([r[1] for r in rows])
    q = np.array([r[2] for r in rows])
    lab = np.full_like(tips, np.nan)
    ok = np.all(np.isfinite(tips), axis=1)
    if ok.sum() < 0.5 * len(rows):
        raise MeasurementError(f"strip tip lost in {np.sum(~ok)} of {len(rows)} frames")
    if not ok.all():
        log.warning("strip tip lost in %d of %d frames (%.1f %%): flagged in column 'lost', "
                    "their positions left empty (a fit leaves them out and resamples "
                    "across them)", np.sum(~ok), len(rows), 100.0 * np.mean(~ok))
    if tracker.followed < FOLLOWED_MIN:
        log.warning("the first frame's strip was followed over %.0f %% of its free length: "
                    "the traced point is short of the tip (its amplitude smaller than the "
                    "tip's)", 100.0 * tracker.followed)
    lab[ok] = tracker.to_lab(tips[ok])
    df = pd.DataFrame({"t_s": t, "x_mm": lab[:, 0], "y_mm": lab[:, 1], "quality": q,
                       "lost": (~ok).astype(np.int8)})
    for j, (s, _, _) in enumerate(tracker.stations):
        pts = np.array([r[3][j] for r in rows])
        good = np.all(np.isfinite(pts), axis=1)
        xy = np.full_like(pts, np.nan)
        if good.any():
            xy[good] = tracker.to_lab(pts[good])
        df[f"x_s{s:g}_mm"], df[f"y_s{s:g}_mm"] = xy[:, 0], xy[:, 1]
    df.attrs.update({"mm_per_px": camera.mm_per_px, "mm_per_px_std": camera.mm_per_px_std,
                     "fps": reader.fps, "timestamps": reader.report.source,
                     "dropped_frames": list(reader.report.dropped),
                     "duplicated_frames": list(reader.report.duplicated),
                     "look": tracker.look, "camera": camera.to_dict(),
                     "frames_lost": int(np.sum(~ok)), "followed_fraction": tracker.followed})
    return df


def save_trace(df, path, force: bool = True) -> None:
    """Write a trace DataFrame as CSV (atomic; ``.parquet`` suffix -> Parquet)."""
    from pathlib import Path

    from ..atomic import atomic_write_text
    p = Path(path)
    if p.suffix.lower() == ".parquet":
        import io
        buf = io.BytesIO()
        df.to_parquet(buf, index=False)
        tmp = p.with_name(p.name + ".tmp")
        tmp.write_bytes(buf.getvalue())
        tmp.replace(p)
        return
    atomic_write_text(p, df.to_csv(index=False, float_format="%.6f"), force=force)
