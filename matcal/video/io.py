"""Stream frames with timestamps from a video, a still image or an image sequence.

Frames are decoded one at a time (the whole video is never held in memory).
Video timestamps come from the container (``CAP_PROP_POS_MSEC``) when it gives
them, else from the nominal frame rate; gaps and repeats in the timestamps are
flagged as dropped / duplicated frames in :attr:`MediaReader.report`.

Example
-------
>>> reader = open_media("decay.mp4")                      # doctest: +SKIP
>>> for frame in reader:                                   # doctest: +SKIP
...     frame.index, frame.t_s, frame.image.shape          # BGR uint8 (h, w, 3)
"""
from __future__ import annotations

import contextlib
import glob
import logging
import os
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np

from ..errors import InputError

__all__ = ["Frame", "TimingReport", "MediaReader", "open_media", "mean_frame", "IMAGE_SUFFIXES"]

log = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")
#: frame rate assumed for an image sequence when none is given, frames/s
DEFAULT_SEQUENCE_FPS = 60.0


@dataclass(frozen=True)
class Frame:
    """One decoded frame.

    Attributes
    ----------
    index : int
        0-based frame number in the media.
    t_s : float
        Time stamp, s (0 for the first frame).
    image : (h, w, 3) ndarray of uint8
        BGR pixels.
    """

    index: int
    t_s: float
    image: np.ndarray


@dataclass
class TimingReport:
    """Timestamp anomalies found while reading (filled as frames stream).

    Attributes
    ----------
    source : str
        ``"container"`` (timestamps from the file) or ``"nominal"`` (index / fps).
    dropped : list of int
        Indices of frames after which the time gap exceeds 1.5 nominal periods.
    duplicated : list of int
        Indices of frames whose timestamp repeats (or goes back from) the previous one.
    n_read : int
        Frames decoded so far.
    """

    source: str = "nominal"
    dropped: list = field(default_factory=list)
    duplicated: list = field(default_factory=list)
    n_read: int = 0

    @property
    def ok(self) -> bool:
        """True when no dropped or duplicated frame was seen."""
        return not (self.dropped or self.duplicated)


class MediaReader:
    """Iterable over :class:`Frame` s of one medium; build it with :func:`open_media`.

    Attributes
    ----------
    path : pathlib.Path
    kind : str
        ``"video"``, ``"image"`` or ``"sequence"``.
    fps : float
        Nominal frame rate, frames/s.
    n_frames : int
        Number of frames (the container's count for a video; may be approximate).
    size : (int, int)
        ``(width, height)`` in px.
    report : TimingReport
        Dropped / duplicated frames seen by the last full iteration.
    """

    def __init__(self, path: Path, kind: str, files: list[Path] | None, fps: float,
                 n_frames: int, size: tuple[int, int]):
        self.path, self.kind, self._files = path, kind, files
        self.fps, self.n_frames, self.size = float(fps), int(n_frames), size
        self.report = TimingReport()

    def __len__(self) -> int:
        return self.n_frames

    def __repr__(self) -> str:
        return (f"MediaReader({str(self.path)!r}, kind={self.kind!r}, fps={self.fps:g}, "
                f"n_frames={self.n_frames}, size={self.size})")

    def __iter__(self) -> Iterator[Frame]:
        if self.kind == "video":
            return self._iter_video()
        return self._iter_files()

    def first(self) -> Frame:
        """The first frame (a fresh decode; does not disturb other iterations)."""
        for fr in self:
            return fr
        raise InputError(f"no frame could be read from {self.path}")

    # ----------------------------------------------------------- private
    def _iter_files(self) -> Iterator[Frame]:
        import cv2
        self.report = TimingReport(source="nominal")
        for i, f in enumerate(self._files):
            img = cv2.imread(str(f), cv2.IMREAD_COLOR)
            if img is None:
                raise InputError(f"cannot read image {f}")
            self.report.n_read += 1
            yield Frame(i, i / self.fps, img)

    def _iter_video(self) -> Iterator[Frame]:
        import cv2
        with _native_stderr_to_log(self.path):
            cap = cv2.VideoCapture(str(self.path), cv2.CAP_FFMPEG)
        if not cap.isOpened():
            raise InputError(f"cannot open video {self.path}")
        rep = self.report = TimingReport(source="container")
        dt_nom = 1.0 / self.fps
        t0 = t_prev = None
        i = 0
        try:
            while True:
                ok, img = cap.read()
                if not ok or img is None:
                    break
                t_ms = cap.get(cv2.CAP_PROP_POS_MSEC)
                t = self._timestamp(t_ms, i, t_prev, rep, dt_nom)
                if t0 is None:
                    t0 = t
                if t_prev is not None:
                    self._check_gap(i, t - t_prev, dt_nom, rep)
                t_prev = t
                rep.n_read += 1
                yield Frame(i, t - t0, img)
                i += 1
        finally:
            cap.release()
        if i == 0:
            raise InputError(f"no frame could be decoded from {self.path}")

    @staticmethod
    def _timestamp(t_ms: float, i: int, t_prev, rep: TimingReport, dt_nom: float) -> float:
        """Container time in s, or nominal time when the container gives none."""
        usable = np.isfinite(t_ms) and t_ms >= 0 and not (i > 0 and t_ms == 0)
        if rep.source == "container" and usable:
            return t_ms * 1e-3
        if rep.source == "container" and i > 0:
            log.warning("video timestamps unusable at frame %d; using nominal fps", i)
        rep.source = "nominal"
        return i * dt_nom

    @staticmethod
    def _check_gap(i: int, dt: float, dt_nom: float, rep: TimingReport) -> None:
        if dt <= 0.25 * dt_nom:
            rep.duplicated.append(i)
            log.warning("frame %d repeats the previous timestamp", i)
        elif dt > 1.5 * dt_nom:
            rep.dropped.append(i - 1)
            log.warning("%.0f frame(s) missing after frame %d", dt / dt_nom - 1, i - 1)


def _sequence_files(path: Path | str) -> list[Path]:
    """Image files of a directory or a glob pattern, sorted by name."""
    p = Path(path)
    if p.is_dir():
        files = [f for f in sorted(p.iterdir()) if f.suffix.lower() in IMAGE_SUFFIXES]
    else:
        files = [Path(f) for f in sorted(glob.glob(str(path)))
                 if Path(f).suffix.lower() in IMAGE_SUFFIXES]
    return files


def _open_images(path, files: list[Path], kind: str, fps: float) -> MediaReader:
    import cv2
    first = cv2.imread(str(files[0]), cv2.IMREAD_COLOR)
    if first is None:
        raise InputError(f"cannot read image {files[0]} (not an image or corrupt)")
    h, w = first.shape[:2]
    return MediaReader(Path(path), kind, files, fps, len(files), (w, h))


@contextlib.contextmanager
def _native_stderr_to_log(what: Path):
    """Route what the native decoders (FFmpeg, OpenCV) print on fd 2 to the debug log.

    Scoped to the ``with`` block (the open of one video): a corrupt file then
    gets matcal's own one-line error only; ``-v -v`` shows the decoder's words.
    """
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):          # no fd 2 to redirect
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            text = tmp.read().decode("utf-8", "replace").strip()
            if text:
                log.debug("%s: decoder said: %s", what, " | ".join(text.splitlines()))


def _open_video(p: Path) -> MediaReader:
    import cv2
    with _native_stderr_to_log(p):
        cap = cv2.VideoCapture(str(p), cv2.CAP_FFMPEG)
    try:
        if not cap.isOpened():
            raise InputError(f"cannot open {p}: not a video OpenCV/FFmpeg can read")
        with _native_stderr_to_log(p):
            ok, img = cap.read()
        if not ok or img is None:
            raise InputError(f"no frame could be decoded from {p} (empty or corrupt video)")
        fps = cap.get(cv2.CAP_PROP_FPS)
        n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    finally:
        cap.release()
    if not (np.isfinite(fps) and 0 < fps < 10000):
        log.warning("%s gives no frame rate; assuming %g fps", p, DEFAULT_SEQUENCE_FPS)
        fps = DEFAULT_SEQUENCE_FPS
    h, w = img.shape[:2]
    return MediaReader(p, "video", None, fps, max(n, 1), (w, h))


def open_media(path, fps: float | None = None) -> MediaReader:
    """Open a video, a still image, or an image sequence (directory or glob).

    Parameters
    ----------
    path : str or path-like
        A video file (anything OpenCV's FFmpeg back-end reads), an image file,
        a directory of images, or a glob pattern such as ``"frames/*.png"``.
    fps : float, optional
        Frame rate for an image sequence, frames/s (default 60). Ignored for video.

    Returns
    -------
    MediaReader
        Iterate it for :class:`Frame` objects; ``.fps``, ``.n_frames``, ``.size``.

    Raises
    ------
    InputError
        Missing, empty, unreadable or not-a-video/image file.
    """
    if fps is not None and not fps > 0:
        raise InputError(f"fps must be > 0, got {fps}")
    seq_fps = float(fps) if fps else DEFAULT_SEQUENCE_FPS
    p = Path(path)
    if any(ch in str(path) for ch in "*?[") and not p.exists():
        files = _sequence_files(path)
        if not files:
            raise InputError(f"no image matches {path}")
        return _open_images(path, files, "sequence", seq_fps)
    if not p.exists():
        raise InputError(f"media file not found: {p}")
    if p.is_dir():
        files = _sequence_files(p)
        if not files:
            raise InputError(f"no image files in directory {p}")
        return _open_images(p, files, "sequence", seq_fps)
    if p.stat().st_size == 0:
        raise InputError(f"media file is empty: {p}")
    if p.suffix.lower() in IMAGE_SUFFIXES:
        return _open_images(p, [p], "image", seq_fps)
    return _open_video(p)


def mean_frame(reader: MediaReader, max_frames: int = 30) -> np.ndarray:
    """Average of the first ``max_frames`` frames (a still scene: sensor noise averaged).

    Parameters
    ----------
    reader : MediaReader
    max_frames : int

    Returns
    -------
    (h, w, 3) ndarray, uint8
        Streamed (one frame in memory at a time), rounded back to uint8.
    """
    acc, n = None, 0
    for fr in reader:
        if n >= max_frames:
            break
        acc = fr.image.astype(np.float64) if acc is None else acc + fr.image
        n += 1
    if acc is None:
        raise InputError(f"no frame in {reader.path}")
    return np.clip(np.rint(acc / n), 0, 255).astype(np.uint8)
