"""Records on disk and what a simulation takes from one.

:func:`write_record` validates and writes ``calibration.json`` atomically
(never over an existing file without ``force``), :func:`load_record` reads
and validates one with one-line errors naming the file and the key,
:func:`record_to_json` is the text written (indented blocks, one line per
``series`` array). :func:`material_from_record` (the material boundary,
:mod:`matcal.record.materials`) is re-exported here.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping

from ..atomic import atomic_write_text, check_writable
from ..errors import InputError
from .materials import RecordMaterial, material_from_record  # noqa: F401 (re-exported)
from .schema import validate_record

__all__ = ["record_to_json", "write_record", "load_record", "RecordMaterial",
           "material_from_record"]


def record_to_json(rec: Mapping) -> str:
    """The record as indented JSON text (no NaN/Infinity allowed).

    Every block is indented for reading, except the arrays of ``series``,
    which are written one array per line.
    """
    try:
        head = {k: v for k, v in rec.items() if k != "series"}
        text = json.dumps(head, indent=1, allow_nan=False)
        series = rec.get("series")
        if series is None:
            return text + "\n"
        body = ",\n".join(f"  {json.dumps(str(k))}: "
                          f"{json.dumps(v, separators=(',', ':'), allow_nan=False)}"
                          for k, v in series.items())
        sep = ",\n" if head else "\n"
        return text[:-2] + sep + ' "series": {\n' + body + "\n }\n}\n"
    except (TypeError, ValueError) as exc:
        raise InputError(f"calibration record: not JSON-serialisable ({exc})") from None


def write_record(rec: Mapping, path: str | Path, force: bool = False) -> Path:
    """Validate and atomically write a record; never overwrite without ``force``.

    Raises
    ------
    InputError
        Invalid record (nothing written) or ``path`` exists and not ``force``.
    """
    p = check_writable(path, force)
    validate_record(rec)
    return atomic_write_text(p, record_to_json(rec), force=force)


def load_record(path: str | Path) -> dict:
    """Read and validate a record; one-line errors name the file and the key."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"calibration record not found: {p}")
    try:
        rec = json.loads(p.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise InputError(f"{p}: not a calibration record (not UTF-8 text)") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{p}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot read ({exc.strerror})") from None
    try:
        return validate_record(rec)
    except InputError as exc:
        raise InputError(f"{p}: {exc}") from None
