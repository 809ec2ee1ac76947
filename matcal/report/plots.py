"""The report's figures: each function takes arrays, saves one PNG, returns its path.

matplotlib is imported inside the functions and used through its
object-oriented API on an Agg canvas (no pyplot, no global backend switch).
Lengths in mm in the lab frame (origin at the clamp edge, y up), times in s.
The figures live in :mod:`~matcal.report.sagplots`, :mod:`~matcal.report.decayplots`
and :mod:`~matcal.report.fitplots` (canvas and colours: :mod:`~matcal.report.style`);
this module gathers them under their old names.

Functions
---------
- :func:`mm_to_px` -- lab-frame mm -> reference-frame px with the record's
  ``camera`` block (homography, then radial distortion).
- :func:`plot_overlay` -- curves drawn over the video frame.
- :func:`plot_centerlines` -- measured vs model centerline.
- :func:`plot_residual` -- residual vs arc length with the noise band.
- :func:`plot_decay` -- decay trace, fitted curve and envelope.
- :func:`plot_log_decrement` -- log decrement vs amplitude.
- :func:`plot_backbone` -- frequency and damping ratio vs amplitude.
- :func:`plot_modal_damping` -- measured and model damping ratio per decay.
- :func:`plot_budget` -- variance shares of each parameter's uncertainty.
- :func:`plot_diagnosis` -- before/after side by side (shape or trace, residuals).
"""
from __future__ import annotations

from .decayplots import (envelope_curve, plot_backbone, plot_decay, plot_decays,
                         plot_log_decrement, plot_modal_damping)
from .fitplots import _shares, plot_budget, plot_diagnosis  # noqa: F401  (_shares: text, html)
from .sagplots import mm_to_px, plot_centerlines, plot_overlay, plot_residual
from .style import COLORS

__all__ = ["mm_to_px", "plot_overlay", "plot_centerlines", "plot_residual", "plot_decay", "plot_decays",
           "plot_log_decrement", "plot_backbone", "plot_modal_damping", "plot_budget",
           "plot_diagnosis",
           "envelope_curve", "COLORS"]

