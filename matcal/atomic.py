"""Write outputs atomically: a file or a directory appears whole or not at all.

``atomic_write_text`` / ``atomic_write_bytes`` write to a temporary file in
the same directory and ``os.replace`` it into place. ``OutputDir`` collects a
command's outputs (record, report, PNGs, CSVs) in a hidden staging directory
and moves them into the target only when the command succeeds; on an error the
staging directory is removed, so no half-written output is left behind.
An existing file is never overwritten unless ``force=True``.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from .errors import InputError

__all__ = ["atomic_write_text", "atomic_write_bytes", "OutputDir", "check_writable"]


def check_writable(path: str | Path, force: bool = False) -> Path:
    """Refuse to overwrite ``path`` unless ``force``; return it as a Path."""
    p = Path(path)
    if p.exists() and not force:
        raise InputError(f"{p} already exists (use --force to overwrite)")
    return p


def atomic_write_bytes(path: str | Path, data: bytes, force: bool = False) -> Path:
    p = check_writable(path, force)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return p


def atomic_write_text(path: str | Path, text: str, force: bool = False) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"), force)


class OutputDir:
    """Context manager staging a command's output files.

    >>> with OutputDir("out", force=False) as od:      # doctest: +SKIP
    ...     (od.path / "calibration.json").write_text("{}")
    # on success: out/calibration.json exists; on exception: nothing changed.

    Files already in the target directory with the same names as staged files
    are replaced only with ``force=True`` (checked before any work is done,
    via :meth:`claim`, and again on commit).
    """

    def __init__(self, target: str | Path, force: bool = False):
        self.target = Path(target)
        self.force = force
        self.path: Path | None = None

    def claim(self, *names: str) -> None:
        """Fail early if any of ``names`` already exists in the target."""
        for n in names:
            check_writable(self.target / n, self.force)

    def __enter__(self) -> "OutputDir":
        self.target.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=".matcal-staging-", dir=self.target))
        return self

    def __exit__(self, exc_type, exc, tb):
        assert self.path is not None
        try:
            if exc_type is None:
                self._commit()
        finally:
            shutil.rmtree(self.path, ignore_errors=True)
        return False

    def _commit(self) -> None:
        staged = sorted(p for p in self.path.rglob("*") if p.is_file())
        for src in staged:
            check_writable(self.target / src.relative_to(self.path), self.force)
        for src in staged:
            dst = self.target / src.relative_to(self.path)
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dst)
