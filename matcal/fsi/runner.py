"""The time loop and the per-step CSV writers shared by the FSI cases (fin, bell).

:func:`run_steps` advances a :class:`~matcal.fsi.coupling.MonolithicFSI`
step by step. It turns a failed step into a :class:`ConvergenceError` that
names the time reached and the output folder, calls the case's observer after
every step and its frame writer every ``every`` steps, and reports progress.
:class:`CsvSeries` holds a case's CSV files, each flushed per row, so a run
that stops keeps valid files.
"""
from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path

from ..errors import ConvergenceError, MatcalError

__all__ = ["CsvSeries", "run_steps", "close_frames"]


class CsvSeries:
    """CSV files with a header each, a row written and flushed at a time.

    Parameters
    ----------
    out : Path
        Output directory.
    headers : dict of str -> list of str
        File name -> column names.
    """

    def __init__(self, out, headers: dict):
        self.files = {k: open(Path(out) / k, "w", newline="") for k in headers}
        self.writers = {k: csv.writer(f) for k, f in self.files.items()}
        for k, cols in headers.items():
            self.writers[k].writerow(cols)

    def row(self, name: str, cells, flush: bool = True) -> None:
        """Append one row (already formatted cells) to file ``name``."""
        self.writers[name].writerow(cells)
        if flush:
            self.files[name].flush()

    def close(self) -> None:
        for f in self.files.values():
            f.close()


def run_steps(fsi, n_steps: int, every: int, out, observe, frame, progress=None) -> None:
    """Advance ``fsi`` by ``n_steps`` steps: observe each, write a frame every ``every``.

    Parameters
    ----------
    fsi : MonolithicFSI
    n_steps : int
    every : int
        Frame ``k // every`` is written after step k when ``k % every == 0``
        (frame 0 before the first step).
    out : Path
        Named in the error message (files written up to the stop stay valid).
    observe : callable
        ``observe(step_info) -> tuple`` after every step (rows, series); the
        tuple is passed on to ``progress``.
    frame : callable
        ``frame(fsi, k)`` writes output frame k.
    progress : callable, optional
        ``progress(step_info with step/n_steps, *observed)`` after every step.

    Raises
    ------
    ConvergenceError
        A step failed (non-convergence, mesh-quality guard): the time reached and ``out``.
    """
    frame(fsi, 0)
    for k in range(1, n_steps + 1):
        try:
            info = fsi.step()
        except MatcalError as exc:
            raise ConvergenceError(f"{exc}; outputs up to t = {fsi.t:.4f} s kept in {out}") from None
        seen = observe(info)
        if k % every == 0:
            frame(fsi, k // every)
        if progress is not None:
            progress(replace(info, step=k, n_steps=n_steps), *seen)


def close_frames(out, frames, fps: int = 10) -> None:
    """The vorticity movie of the frame PNGs (when there are at least two)."""
    from .output import frames_to_mp4

    if len(frames) > 1:
        frames_to_mp4(Path(out) / "vorticity.mp4", frames, fps=fps)
