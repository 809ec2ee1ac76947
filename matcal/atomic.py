"""Write outputs atomically: a file or a directory appears whole or not at all.

``atomic_write_text`` / ``atomic_write_bytes`` write to a temporary file in
the same directory and ``os.replace`` it into place. ``OutputDir`` collects a
command's outputs (record, report, PNGs, CSVs) in a hidden staging directory
and moves them into the target only when the command succeeds; on an error the
staging directory is removed, so no half-written output is left behind.
``StagedRun`` does the same for a long run that writes while it goes (the FSI
cases): a run that stops keeps what it wrote in ``DIR/.matcal-partial`` for a
look, and the next run replaces that, so a stopped run never blocks a re-run.
An existing file is never overwritten unless ``force=True``.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from .errors import InputError

__all__ = ["atomic_write_text", "atomic_write_bytes", "OutputDir", "StagedRun", "check_writable",
           "check_output_path", "umask_mode"]


def umask_mode(directory: bool = False) -> int:
    """Permission bits a plain ``open()`` / ``mkdir()`` would give here: 0o666 (0o777) & ~umask.

    Temporary files and folders (``mkstemp``, ``mkdtemp``) are private (0o600,
    0o700); a finished output gets these bits before it is moved into place.
    """
    mask = None
    try:                                     # Linux: read it without changing it
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                mask = int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    if mask is None:
        mask = os.umask(0o022)
        os.umask(mask)
    return (0o777 if directory else 0o666) & ~mask


def check_writable(path: str | Path, force: bool = False) -> Path:
    """Refuse to overwrite ``path`` unless ``force``; return it as a Path."""
    p = Path(path)
    if p.exists() and not force:
        raise InputError(f"{p} already exists (use --force to overwrite)")
    return p


def check_output_path(path: str | Path, kind: str = "dir", option: str = "--out") -> Path:
    """Fail early (one line) when ``path`` cannot become an output directory or file.

    Checks only what can be known before any work: a directory target must not
    be an existing file, a file target must not be an existing directory, and
    the nearest existing ancestor must be a writable directory (so creating
    the missing part cannot fail on a file in the way). Whether an existing
    output may be replaced is :func:`check_writable`'s / :meth:`OutputDir.claim`'s.

    Parameters
    ----------
    path : str or Path
    kind : {"dir", "file"}
    option : str
        The option's name, for the message (``"--out"``, ``"--json"``).

    Returns
    -------
    Path

    Raises
    ------
    InputError
    """
    p = Path(path)
    if kind == "dir" and p.exists() and not p.is_dir():
        raise InputError(f"{option} {p} exists and is not a directory")
    if kind == "file" and p.is_dir():
        raise InputError(f"{option} {p} is a directory; give a file name")
    anc = p if (kind == "dir" and p.is_dir()) else p.parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if anc.exists() and not anc.is_dir():
        raise InputError(f"{option} {p}: {anc} is a file, not a directory")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise InputError(f"{option} {p}: directory {anc} is not writable")
    return p


def atomic_write_bytes(path: str | Path, data: bytes, force: bool = False) -> Path:
    p = check_writable(path, force)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        os.fchmod(fd, umask_mode())          # mkstemp's file is private; outputs follow the umask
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


class StagedRun:
    """Context manager staging a long run's outputs in ``target/.matcal-partial``.

    >>> with StagedRun("fin", ("tip.csv", "vtk"), force=False) as st:   # doctest: +SKIP
    ...     run_case(out_dir=st.path)
    # on success: fin/tip.csv, fin/vtk/ ...; after an error, an interrupt or a
    # kill: fin/.matcal-partial/ holds what the run wrote (files valid up to
    # its stop) and fin/ no output; the next run starts by removing it.

    Parameters
    ----------
    target : str or Path
        Output directory (created if missing).
    names : sequence of str
        Top-level files and folders the run writes; any of them existing in
        ``target`` is refused before the run unless ``force`` (then replaced
        whole on success, folders included, so no stale frame is left).
    force : bool
    """

    PARTIAL = ".matcal-partial"
    _MARK = ".matcal-run"            # tells a staging folder made here from anything else

    def __init__(self, target: str | Path, names, force: bool = False):
        self.target = check_output_path(target, "dir")
        self.names, self.force = tuple(names), force
        self.path = self.target / self.PARTIAL

    def __enter__(self) -> "StagedRun":
        for n in self.names:
            check_writable(self.target / n, self.force)
        if self.path.exists():
            if not (self.path / self._MARK).is_file():
                raise InputError(f"{self.path} exists and was not made by matcal; move it away")
            shutil.rmtree(self.path)   # what an earlier, stopped run left
        self._created = not self.target.exists()
        self.path.mkdir(parents=True)
        (self.path / self._MARK).write_text("outputs of a matcal run that has not finished\n")
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self._commit()
        elif [p.name for p in self.path.iterdir()] == [self._MARK]:
            shutil.rmtree(self.path)       # stopped before writing anything: leave nothing
            if self._created and not any(self.target.iterdir()):
                self.target.rmdir()
        return False

    def _commit(self) -> None:
        entries = [p for p in sorted(self.path.iterdir()) if p.name != self._MARK]
        for src in entries:
            check_writable(self.target / src.name, self.force)
        for src in entries:
            dst = self.target / src.name
            if dst.is_dir() and not dst.is_symlink():
                shutil.rmtree(dst)
            elif dst.exists() or dst.is_symlink():
                dst.unlink()
            os.replace(src, dst)
        shutil.rmtree(self.path)
