"""The calibration record (``calibration.json``): build, validate, write, load.

A record is a plain JSON-ready ``dict`` with the keys fixed by the project
contract (schema ``"matcal.calibration/1"``): ``specimen``, ``test``,
``model``, ``parameters``, ``fit``, ``measurement``, ``diagnosis`` and
``provenance``. Extra keys are welcome; matcal itself adds

- ``series``: downsampled arrays for re-rendering the report (see
  :data:`SERIES_KEYS`),
- ``camera``: the mm -> px mapping of the reference frame (see
  :func:`camera_block`),
- ``frame_image``: the reference video frame, a PNG path relative to the
  record's directory,
- ``specimens``: every specimen when several were fitted jointly (``specimen``
  then holds the first).

The schema is checked by hand (:func:`validate_record`) on write and on read;
the first bad key is named in a one-line :class:`~matcal.errors.InputError`,
e.g. ``calibration record: parameters.E.stderr must be a number``.

Modules: :mod:`~matcal.record.schema` (contract constants,
:func:`validate_record`), :mod:`~matcal.record.build` (:func:`build_record`
and the blocks from fit results), :mod:`~matcal.record.series` (report
arrays, camera mapping), :mod:`~matcal.record.io` (write, load),
:mod:`~matcal.record.materials` (the one record -> material/damping boundary:
:func:`material_from_record`, :func:`record_parameters`, :func:`override_material`). Everything is importable from
``matcal.record`` itself.

Example
-------
>>> rec = build_record(None, "decay", model={}, parameters={},
...                    fit={"residual_rms_mm": None, "n_points": 480},
...                    measurement={"period_s": 0.425, "damping_ratio": 0.0138},
...                    command="matcal fit-damping trace.csv")
>>> validate_record(rec) is rec
True
"""
from __future__ import annotations

from .build import build_record, fit_from_fit, parameters_from_fit, sha256_file
from .io import load_record, record_to_json, write_record
from .materials import (Quantity, RecordMaterial, material_from_record, override_material,
                        record_parameters)
from .schema import (DAMPING_MODELS, EFFECT_NAMES, PARAMETER_UNITS, SCHEMA, SERIES_KEYS,
                     validate_record)
from .series import (camera_block, decay_series, downsample_series, fit_lab_to_paper,
                     modal_series, sag_series)

__all__ = [
    "SCHEMA", "EFFECT_NAMES", "DAMPING_MODELS", "PARAMETER_UNITS", "SERIES_KEYS",
    "build_record", "validate_record", "write_record", "load_record",
    "record_to_json", "sha256_file", "parameters_from_fit", "fit_from_fit",
    "decay_series", "sag_series", "modal_series", "fit_lab_to_paper", "camera_block", "downsample_series",
    "RecordMaterial", "material_from_record", "Quantity", "record_parameters", "override_material",
]
