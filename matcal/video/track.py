"""Tip trace of a decay video: ``t_s, x_mm, y_mm, quality`` in the lab frame.

Algorithm (:func:`track_tip`)
-----------------------------
1. On the first frame: the grid gives the camera model (unless one is
   passed in), :func:`matcal.video.strip.measure_strip` gives the clamp edge
   (lab origin), the strip look, its apparent width and the tip.
2. The paper model and the grid-ink colour direction are computed once
   (the paper does not move); each frame only a small window around the
   predicted tip (constant-velocity prediction) is turned into the ink-free
   darkness ``E``.
3. In that window a few stations are measured across the strip just above
   the tip (sub-pixel edges, as in :mod:`matcal.video.strip`), a straight line
   is fitted through their centres and the tip is the end edge along it
   (half level / end rim). Motion blur smears the band sideways; the band
   centre is still the exposure-average position.
4. Optional stations at fixed arc lengths are read along their first-frame
   normals (small-amplitude reading: the lateral band position at that station).

``quality`` (0..1) is the fraction of stations found times the edge
contrast relative to the first frame; a frame where the tip is lost gets
NaN positions and quality 0, and the next frame searches wider.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, MeasurementError
from .io import MediaReader, open_media
from .strip import (_fit_line, _ink_direction, _measure_at, _sample, _tip, lab_axes,
                    measure_strip)

__all__ = ["track_tip", "save_trace", "TipTracker"]

log = logging.getLogger(__name__)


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

    def __init__(self, image, camera, spec, stations_mm=None):
        import cv2
        self.camera, self.spec = camera, spec
        m = measure_strip(image, camera, spec)
        self.first = m
        self.look = m.look
        mmpp = camera.mm_per_px
        self.w = float(np.median(m.width_mm)) / mmpp          # apparent width, px
        k = int(max(2.5 * self.w, 2.2 * camera.pitch_mm / mmpp, 9)) | 1
        img = image.astype(np.float32)
        paper = cv2.morphologyEx(img, cv2.MORPH_CLOSE,
                                 cv2.getStructuringElement(cv2.MORPH_RECT, (k, k)))
        self.paper = cv2.GaussianBlur(paper, (0, 0), k / 4.0) + 1.0
        D = 1.0 - (img + 1.0) / self.paper
        self.ink = _ink_direction(D, img, paper).astype(np.float32)
        self.origin_mm = camera.px_to_mm(m.origin_px[None])[0]
        self.axes = lab_axes(spec.setup.clamp_side)
        c = m.centerline_px
        t = c[-1] - c[-4]
        self.state = _State(tip=m.tip_px.copy(), vel=np.zeros(2), t=t / np.linalg.norm(t))
        self.con0 = None
        self.stations = self._setup_stations(m, stations_mm)
        self.half = int(np.ceil(3.5 * self.w + 6))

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
    def _window(self, image, centre, half):
        h, w = image.shape[:2]
        x0 = int(np.clip(round(centre[0]) - half, 0, w - 1))
        y0 = int(np.clip(round(centre[1]) - half, 0, h - 1))
        x1 = int(np.clip(round(centre[0]) + half + 1, 1, w))
        y1 = int(np.clip(round(centre[1]) + half + 1, 1, h))
        sub = image[y0:y1, x0:x1].astype(np.float32)
        D = 1.0 - (sub + 1.0) / self.paper[y0:y1, x0:x1]
        perp = D - (D @ self.ink)[..., None] * self.ink
        return np.sqrt(np.sum(perp * perp, axis=2)), np.array([x0, y0], float)

    def _locate(self, image, pred, t, half):
        """Tip (px), tangent and quality in a window around ``pred``; None if lost."""
        E, off = self._window(image, pred, half)
        cs, cons = [], []
        for k in (3.0, 2.5, 2.0, 1.5, 1.0):
            p = pred - k * self.w * t - off
            st = _measure_at(E, p, t, self.w, self.look)
            if st is None or not (0.6 < st.width / self.w < 1.5) or st.contrast <= 0:
                continue
            cs.append(st.c)
            cons.append(st.contrast)
        if len(cs) < 3:
            return None
        c, d = _fit_line(np.array(cs))
        d = d if d @ t > 0 else -d
        last = np.array(cs[-1])
        # re-centre the last station on the fitted line, then find the end edge
        from .strip import _Station
        a = (last - c) @ d
        st = _Station(c=c + a * d, t=d, left=last, right=last, width=self.w, contrast=cons[-1])
        try:
            tip = _tip(E, st, self.w, self.look)
        except MeasurementError:
            return None
        if not np.all(np.isfinite(tip)):
            return None
        con = float(np.median(cons))
        if self.con0 is None:
            self.con0 = con
        q = len(cs) / 5.0 * min(con / self.con0, 1.0)
        return tip + off, d, q

    def _stations_at(self, image):
        """Band centre of each station on its first-frame normal line (followed frame to frame)."""
        vals = []
        for j, (s, p0, t) in enumerate(self.stations):
            p = self._st_pos[j]
            for _ in range(2):                    # measure, then re-centre once
                E, off = self._window(image, p, int(np.ceil(2.5 * self.w + 4)))
                st = _measure_at(E, p - off, t, self.w, self.look)
                if st is None:
                    break
                n = np.array([-t[1], t[0]])
                p = p0 + ((st.c + off - p0) @ n) * n      # stay on the station's normal
            ok = st is not None and 0.6 < st.width / self.w < 1.5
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
        pred = s.tip + s.vel
        r = self._locate(image, pred, s.t, self.half)
        if r is None:                         # lost: search wider around the last tip
            r = self._locate(image, s.tip, s.t, 2 * self.half)
        if r is None:
            s.vel = np.zeros(2)
            return np.full(2, np.nan), 0.0, self._stations_at(image)
        if np.hypot(*(r[0] - pred)) > 0.2 * self.w:   # prediction was off: re-centre once
            r = self._locate(image, r[0], r[1], self.half) or r
        tip, t, q = r
        s.vel, s.tip, s.t = tip - s.tip, tip, t
        return tip, q, self._stations_at(image)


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
        then the station columns. ``df.attrs`` holds the camera summary and the
        timing report (dropped / duplicated frames).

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
    lab[ok] = tracker.to_lab(tips[ok])
    df = pd.DataFrame({"t_s": t, "x_mm": lab[:, 0], "y_mm": lab[:, 1], "quality": q})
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
                     "look": tracker.look})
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
