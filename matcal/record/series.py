"""Arrays and the camera mapping a record carries for its report.

The report of a record is re-rendered from the record alone, so a record
keeps downsampled arrays (``series``, keys in
:data:`~matcal.record.schema.SERIES_KEYS`) and the mapping of lab-frame mm
onto the reference frame (``camera``):

- :func:`sag_series`, :func:`decay_series`, :func:`modal_series` collect the
  arrays of a sag fit, a decay analysis and a damping fit;
- :func:`downsample_series` thins long arrays (min/max decimation keeps a
  decay's envelope) and rounds them to 7 significant digits;
- :func:`camera_block` and :func:`fit_lab_to_paper` place the lab frame on
  the frame image.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from ..errors import InputError
from .schema import to_plain

__all__ = ["decay_series", "sag_series", "modal_series", "camera_block", "fit_lab_to_paper",
           "downsample_series", "MAX_POINTS"]

#: default row limit of a series array (:func:`downsample_series`).
MAX_POINTS = 1500


def decay_series(analysis, before=None) -> dict:
    """Report series of a decay from a :class:`matcal.fit.trace.DecayAnalysis`.

    Parameters
    ----------
    analysis : DecayAnalysis-like
        ``t_s``, ``signal``, ``fitted``, ``unit``, ``x0``, ``damping_ratio``,
        ``omega_rad_s``, ``offset``, ``log_decrement``, ``log_decrement_amplitude``.
    before : (nt,) array_like, optional
        Fitted signal before the diagnosis, at ``analysis.t_s``.
    """
    out = {"t_s": analysis.t_s, "trace": analysis.signal, "trace_fit": analysis.fitted,
           "trace_unit": analysis.unit,
           "envelope": {"x0": float(analysis.x0), "zeta": float(analysis.damping_ratio),
                        "omega_rad_s": float(analysis.omega_rad_s),
                        "t0_s": float(analysis.t_s[0]), "offset": float(analysis.offset)},
           "cycle_amplitude": analysis.log_decrement_amplitude,
           "log_decrement": analysis.log_decrement}
    if before is not None:
        out["before_trace_fit"] = before
    return out


def sag_series(fit, measured_centerline_mm, before=None, noise_mm=None, frame: int = 0) -> dict:
    """Report series of a sag fit from a :class:`matcal.fit.modulus.SagFit`.

    Parameters
    ----------
    fit, before : SagFit-like
        ``s_mm``, ``residuals``, ``curves`` (per measurement); ``before`` is
        the fit without the diagnosis effects.
    measured_centerline_mm : (n, 2) array_like, mm
        The measured points of measurement ``frame``.
    noise_mm : float, optional
        Noise floor (1 sigma), mm.
    """
    out = {"s_mm": fit.s_mm[frame], "measured_centerline_mm": measured_centerline_mm,
           "model_centerline_mm": fit.curves[frame], "residual_mm": fit.residuals[frame]}
    if before is not None:
        out["before_model_centerline_mm"] = before.curves[frame]
        out["before_residual_mm"] = before.residuals[frame]
    if noise_mm is not None:
        out["noise_mm"] = float(noise_mm)
    return out


def modal_series(points, zeta_model=None) -> dict:
    """Report series of a damping fit: the decays placed on the modal model.

    Parameters
    ----------
    points : sequence of ModalPoint-like
        ``label``, ``free_length_mm``, ``zeta``, ``zeta_stderr``,
        ``omega_rad_s``, ``material_share`` (:func:`matcal.fit.damping.modal_points`).
    zeta_model : (k,) array_like, optional
        The fitted damping model's zeta at each point
        (:func:`matcal.fit.damping.predicted_zeta`).

    Returns
    -------
    dict
        ``{"modal_points": {...}}`` to merge into ``series``.
    """
    pts = list(points)
    block = {"label": [str(p.label) for p in pts],
             **{k: [float(getattr(p, k)) for p in pts]
                for k in ("free_length_mm", "zeta", "zeta_stderr", "omega_rad_s",
                          "material_share")}}
    if zeta_model is not None:
        block["zeta_model"] = [float(z) for z in np.asarray(zeta_model, float)]
    return {"modal_points": block}


def camera_block(homography_mm_to_px, image_size_px=None, distortion=None,
                 lab_to_paper=None) -> dict:
    """The record's ``camera`` key: how lab-frame mm map onto the reference frame.

    Parameters
    ----------
    homography_mm_to_px : (3, 3) array_like or CameraModel
        Maps homogeneous lab-frame mm ``(x, y, 1)`` to *undistorted* pixels.
        A :class:`matcal.video.grid.CameraModel` (paper mm -> px, with its
        ``k``, ``center_px``, ``r0_px``, ``image_size``) is accepted too;
        then ``lab_to_paper`` (3, 3), the homogeneous map of lab-frame mm to
        paper mm (default identity), is composed in and the distortion and
        image size are taken from the camera.
    image_size_px : (2,) int, optional
        ``(width, height)`` of the reference frame.
    distortion : dict, optional
        ``{"center_px": [cx, cy], "k1": .., "k2": .., "norm_px": r0}``: a
        point at undistorted radius r from the centre is drawn at
        ``r * (1 + k1 (r/r0)^2 + k2 (r/r0)^4)`` (the convention of
        :mod:`matcal.video.grid`).
    """
    if hasattr(homography_mm_to_px, "H") and hasattr(homography_mm_to_px, "k"):
        cam = homography_mm_to_px
        A = np.eye(3) if lab_to_paper is None else np.asarray(lab_to_paper, float)
        homography_mm_to_px = np.asarray(cam.H, float) @ A
        image_size_px = image_size_px if image_size_px is not None else cam.image_size
        if distortion is None:
            distortion = {"center_px": [float(c) for c in cam.center_px],
                          "k1": float(cam.k[0]), "k2": float(cam.k[1]),
                          "norm_px": float(cam.r0_px)}
    H = np.asarray(homography_mm_to_px, float)
    if H.shape != (3, 3):
        raise InputError("calibration record: camera.homography_mm_to_px must be 3x3")
    out = {"homography_mm_to_px": H.tolist(),
           "image_size_px": None if image_size_px is None else [int(v) for v in image_size_px],
           "distortion": None if distortion is None else to_plain(dict(distortion))}
    return out


def fit_lab_to_paper(lab_mm, paper_mm) -> np.ndarray:
    """Affine map lab-frame mm -> paper mm from corresponding points (least squares).

    Parameters
    ----------
    lab_mm, paper_mm : (n, 2) array_like, mm, n >= 3
        The same points in the lab frame (a measured centerline) and on the
        paper (``camera.px_to_mm`` of its pixels).

    Returns
    -------
    (3, 3) ndarray
        Homogeneous matrix for :func:`camera_block`'s ``lab_to_paper``.
    """
    a, b = np.asarray(lab_mm, float).reshape(-1, 2), np.asarray(paper_mm, float).reshape(-1, 2)
    ok = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(b), axis=1)
    if ok.sum() < 3:
        raise InputError("calibration record: need >= 3 finite point pairs to place the lab frame")
    X = np.column_stack([a[ok], np.ones(ok.sum())])
    coef, *_ = np.linalg.lstsq(X, b[ok], rcond=None)
    return np.vstack([coef.T, [0.0, 0.0, 1.0]])


def downsample_series(series: Mapping, max_points: int = MAX_POINTS,
                      envelope_keys: tuple = ("trace", "residual_mm")) -> dict:
    """Thin every array longer than ``max_points`` rows to at most that many rows.

    Arrays of the same length get the same row selection (first and last row
    always kept), so ``t_s`` and ``trace`` stay aligned. When one of
    ``envelope_keys`` is in a group, the rows are chosen by min/max decimation
    of that array (its smallest and largest value in each of
    ``max_points / 2`` equal buckets), so an oscillation of many cycles keeps
    its envelope instead of aliasing; other groups are thinned at a uniform
    stride. Scalars, strings, dicts and lists of dicts pass through (a block
    per decay is thinned on its own). Floats are kept to 7 significant digits.
    """
    arrays = {k: v for k, v in series.items()
              if not isinstance(v, (str, Mapping)) and not _is_blocks(v) and np.ndim(v) >= 1}
    picks = {}
    for key in [k for k in envelope_keys if k in arrays] + list(arrays):
        n = len(arrays[key])
        if n > max_points and n not in picks:
            picks[n] = (_minmax_rows(np.asarray(arrays[key], float), max_points)
                        if key in envelope_keys and np.ndim(arrays[key]) == 1
                        else np.unique(np.linspace(0, n - 1, max_points).round().astype(int)))
    out = {}
    for k, v in series.items():
        if k in arrays:
            a = np.asarray(v, float)
            if len(a) in picks:
                a = a[picks[len(a)]]
            out[k] = _nan_to_none(_round(a).tolist())
        else:
            out[k] = to_plain(v)
    return out


def _is_blocks(v) -> bool:
    """A list of dicts (e.g. ``series["decays"]``, one block per decay): passed through."""
    return isinstance(v, (list, tuple)) and len(v) > 0 and isinstance(v[0], Mapping)


def _minmax_rows(a: np.ndarray, max_points: int) -> np.ndarray:
    """Row indices: first, last, and the argmin/argmax of ``a`` in each bucket."""
    n = len(a)
    edges = np.linspace(0, n, max(max_points // 2 - 1, 1) + 1).round().astype(int)
    rows = [0, n - 1]
    filled = np.where(np.isfinite(a), a, np.nan)
    for lo, hi in zip(edges[:-1], edges[1:]):
        seg = filled[lo:hi]
        if hi > lo and np.isfinite(seg).any():
            rows += [lo + int(np.nanargmin(seg)), lo + int(np.nanargmax(seg))]
    return np.unique(rows)[:max_points]


def _round(a: np.ndarray) -> np.ndarray:
    """Round to 7 significant digits (keeps the JSON small)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        mag = np.where(np.isfinite(a) & (a != 0), np.floor(np.log10(np.abs(a))), 0)
    scale = 10.0 ** (6 - mag)
    return np.where(np.isfinite(a), np.round(a * scale) / scale, a)


def _nan_to_none(v):
    """Replace NaN/inf in nested lists by None (JSON null)."""
    if isinstance(v, list):
        return [_nan_to_none(x) for x in v]
    return v if math.isfinite(v) else None
