"""Writing a calibration result: record + report + PNGs, all or nothing.

:func:`claim_calibration` checks before any work that the outputs may be
written (an existing record is never overwritten without ``force``);
:func:`write_calibration` stages ``calibration.json``, ``report.html`` and
the figures and moves them into place together. A directory created for a
run that fails is removed again, so a failure leaves nothing behind.
"""
from __future__ import annotations

from pathlib import Path

from ..atomic import OutputDir
from ..errors import InputError

__all__ = ["RECORD_NAME", "claim_calibration", "write_calibration"]

#: the record's file name in an output directory
RECORD_NAME = "calibration.json"


def _names() -> tuple[str, ...]:
    from ..report import FIGURE_NAMES, REPORT_NAME

    return (RECORD_NAME, REPORT_NAME, "frame.png", *FIGURE_NAMES)


def claim_calibration(out, force: bool = False) -> Path:
    """Fail early (InputError) when ``out`` cannot take a calibration's outputs."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a directory")
    OutputDir(out, force=force).claim(*_names())
    return out


def write_calibration(record: dict, out, frame_image=None, force: bool = False) -> Path:
    """Validate and write ``out/calibration.json`` + ``out/report.html`` (+ PNGs) atomically.

    Parameters
    ----------
    record : dict
        A calibration record (validated before anything is moved into place).
    out : str or Path
        Output directory (created if missing; removed again if the write fails
        and it was created here, empty).
    frame_image : (h, w, 3) uint8 ndarray, optional
        The reference frame of a sag record (saved as ``frame.png``, drawn under the overlay).
    force : bool
        Replace existing outputs.

    Returns
    -------
    Path of the record.
    """
    from ..record import write_record
    from ..report import write_report

    out = claim_calibration(out, force)
    created = not out.exists()
    try:
        with OutputDir(out, force=force) as od:
            write_record(record, od.path / RECORD_NAME, force=True)
            write_report(record, od.path, frame_image=frame_image, force=True)
    except BaseException:
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        raise
    return out / RECORD_NAME
