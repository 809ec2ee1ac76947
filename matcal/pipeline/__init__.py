"""matcal's pipelines as library calls: media -> record, record -> FSI result.

``calibrate_modulus(media, specimen)`` and ``calibrate_damping(media, specimens)``
return an in-memory calibration record (plus what the report draws);
``write_calibration(record, out)`` writes it with its report, all or nothing.
``run_fin(record, out_dir=...)`` and ``run_bell(record, out_dir=...)`` run the
FSI cases. The ``matcal`` command, the demo, the benchmarks and ``matcal sweep``
call these.
"""
from __future__ import annotations

from .damping import DampingResult, calibrate_damping
from .fsi import check_bell, check_fin, read_record, run_bell, run_fin
from .modulus import ModulusResult, calibrate_modulus, check_media, fit_media
from .output import RECORD_NAME, claim_calibration, write_calibration

__all__ = ["ModulusResult", "calibrate_modulus", "fit_media", "check_media",
           "DampingResult", "calibrate_damping",
           "run_fin", "run_bell", "check_fin", "check_bell", "read_record",
           "RECORD_NAME", "claim_calibration", "write_calibration"]
