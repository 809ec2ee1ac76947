"""Measurement from video: frames, graph-paper camera model, strip centerline, tip trace.

``cv2`` is imported only inside the functions that need it.

>>> from matcal.video import open_media, calibrate_grid, measure_strip, track_tip  # doctest: +SKIP
"""
from .accuracy import END_PX, RESOLUTION_PX, tip_error_shapes
from .io import Frame, MediaReader, open_media
from .grid import CameraModel, calibrate_grid
from .strip import StripMeasurement, measure_strip
from .track import TipTracker, save_trace, track_tip

__all__ = ["Frame", "MediaReader", "open_media", "CameraModel", "calibrate_grid",
           "StripMeasurement", "measure_strip", "track_tip", "save_trace", "TipTracker",
           "RESOLUTION_PX", "END_PX", "tip_error_shapes"]
