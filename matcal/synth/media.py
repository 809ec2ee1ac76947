"""Writing rendered frames: one image, a video container or a directory of PNGs.

A :class:`MediaWriter` takes frames one at a time and writes them to a
temporary file (or directory) beside the target; :meth:`MediaWriter.commit`
moves it into place, :meth:`MediaWriter.abort` removes it, so a failed or
interrupted render leaves nothing behind (:func:`run_frames`). The kind
follows the suffix: ``.png``/``.jpg``/... -> one image, ``.mp4``/``.mkv``/
``.avi``/``.mov`` -> a video (codec :data:`VIDEO_CODECS` unless
``RenderOptions.codec``), no suffix -> ``frame_NNNNN.png`` files.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from ..atomic import check_writable, umask_mode
from ..errors import InputError
from .scene import RenderOptions
from .truth import truth_path

__all__ = ["MediaWriter", "run_frames", "check_outputs", "IMAGE_SUFFIXES", "VIDEO_CODECS"]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
VIDEO_CODECS = {".mp4": "mp4v", ".mkv": "FFV1", ".avi": "FFV1", ".mov": "mp4v"}


class MediaWriter:
    """Writes frames one at a time to an image, a video or a PNG directory; atomic."""

    def __init__(self, out_path: Path, fps: float, opts: RenderOptions, size, n_expected: int):
        self.out, self.fps, self.opts, self.size = out_path, fps, opts, size
        suf = out_path.suffix.lower()
        if suf in IMAGE_SUFFIXES:
            if n_expected != 1:
                raise InputError(f"{out_path}: an image holds one frame; use .mp4/.mkv/.avi "
                                 "or a directory for a video")
            self.kind = "image"
        elif suf in VIDEO_CODECS:
            self.kind = "video"
        elif suf == "":
            self.kind = "frames"
        else:
            raise InputError(f"{out_path}: unknown media type {suf!r} (use .png/.jpg, "
                             ".mp4/.mkv/.avi, or a directory name for PNG frames)")
        out_path.parent.mkdir(parents=True, exist_ok=True)
        self.n = 0
        self._vw = None
        if self.kind == "frames":
            self.tmp = Path(tempfile.mkdtemp(prefix=f".{out_path.name}.", dir=out_path.parent))
            os.chmod(self.tmp, umask_mode(directory=True))   # mkdtemp's folder is private
        else:
            fd, tmp = tempfile.mkstemp(prefix=f".{out_path.stem}.", suffix=suf, dir=out_path.parent)
            os.fchmod(fd, umask_mode())                       # mkstemp's file is private
            os.close(fd)
            self.tmp = Path(tmp)

    def write(self, frame: np.ndarray) -> None:
        import cv2

        if self.kind == "image":
            params = ([cv2.IMWRITE_JPEG_QUALITY, int(self.opts.jpeg_quality)]
                      if self.out.suffix.lower() in (".jpg", ".jpeg") else [])
            if not cv2.imwrite(str(self.tmp), frame, params):
                raise InputError(f"{self.out}: could not write the image")
        elif self.kind == "frames":
            cv2.imwrite(str(self.tmp / f"frame_{self.n:05d}.png"), frame)
        else:
            if self._vw is None:
                code = self.opts.codec or VIDEO_CODECS[self.out.suffix.lower()]
                self._vw = cv2.VideoWriter(str(self.tmp), cv2.VideoWriter_fourcc(*code),
                                           float(self.fps), self.size)
                if not self._vw.isOpened():
                    raise InputError(f"{self.out}: OpenCV cannot encode {code!r} video here")
            self._vw.write(frame)
        self.n += 1

    def commit(self, force: bool) -> None:
        import shutil

        if self._vw is not None:
            self._vw.release()
        check_writable(self.out, force)
        if self.out.exists() and (self.out.is_dir() != (self.kind == "frames")):
            raise InputError(f"refusing to replace {self.out}: it is a "
                             f"{'directory' if self.out.is_dir() else 'file'}")
        if self.kind == "frames" and self.out.exists():
            _check_frame_dir(self.out)
            shutil.rmtree(self.out)
        os.replace(self.tmp, self.out)

    def abort(self) -> None:
        import shutil

        if self._vw is not None:
            self._vw.release()
        if self.tmp.is_dir():
            shutil.rmtree(self.tmp, ignore_errors=True)
        elif self.tmp.exists():
            self.tmp.unlink()


def _check_frame_dir(path: Path) -> None:
    """Only a directory of matcal frames (``frame_NNNNN.png``) may be replaced."""
    import re

    other = [p.name for p in path.iterdir() if not re.fullmatch(r"frame_\d{5}\.png", p.name)]
    if other:
        raise InputError(f"refusing to replace {path}: it holds other files ({other[0]}, ...)")


def check_outputs(out: Path, force: bool) -> None:
    """Before any work: media and truth are new, or ``force`` and replaceable."""
    check_writable(out, force)
    check_writable(truth_path(out), force)
    if out.is_dir():
        _check_frame_dir(out)


def run_frames(composer, writer, frame_subs, force, fps=1.0, row_weights=None):
    """Render and write each frame from an iterator of sub-frame centerline lists."""
    try:
        for i, subs in enumerate(frame_subs):
            writer.write(composer.frame(subs, i, t_s=i / fps, row_weights=row_weights))
        writer.commit(force)
    except BaseException:
        writer.abort()
        raise
