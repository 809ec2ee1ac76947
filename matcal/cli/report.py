"""``matcal report CAL.json [--out DIR] [--force]``: re-render a report from a record."""
from __future__ import annotations

import logging
from pathlib import Path

from ..atomic import OutputDir
from ..errors import InputError
from ..record import load_record

__all__ = ["register", "run"]

log = logging.getLogger(__name__)


def register(sub) -> None:
    p = sub.add_parser("report", help="re-render the HTML report of a calibration record",
                       description="Re-render report.html and its PNGs from a calibration record "
                                   "(calibration.json). The reference frame named in the record "
                                   "(frame_image) is looked up beside the record.")
    p.add_argument("record", metavar="CAL.json", help="calibration record")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="output directory (default: the record's directory/report)")
    p.add_argument("--force", action="store_true", help="overwrite an existing report")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..report import FIGURE_NAMES, REPORT_NAME, write_report

    rec_path = Path(args.record)
    rec = load_record(rec_path)                      # one-line InputError on a bad record
    out = Path(args.out) if args.out else rec_path.parent / "report"
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a directory")
    created = not out.exists()
    try:
        with OutputDir(out, force=args.force) as od:
            od.claim(REPORT_NAME, *FIGURE_NAMES)
            write_report(rec, od.path, record_dir=rec_path.parent, force=args.force)
    except BaseException:
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()                              # leave nothing behind
        raise
    print(out / REPORT_NAME)
    return 0
