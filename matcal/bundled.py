"""Bundled files: the specimens, synthetic media and calibration records shipped with matcal.

They live in the checkout's ``data/`` and ``calibrations/`` folders; the
package reaches them as ``matcal/data`` and ``matcal/calibrations`` (links in
a checkout, copies in a wheel, see ``pyproject.toml``'s package data), always
through :mod:`importlib.resources`, so a checkout (``PYTHONPATH`` or
``pip install -e``) and a plain ``pip install .`` find the same files.
"""
from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from .errors import InputError

__all__ = ["bundled_path", "data_dir", "calibrations_dir"]


def bundled_path(*parts: str) -> Path:
    """File system path of a bundled file or folder.

    Parameters
    ----------
    *parts : str
        Path components below the package, e.g. ``("data", "specimens")``.

    Returns
    -------
    Path

    Raises
    ------
    InputError
        The file is not part of this installation (one line naming it).
    """
    res = files("matcal").joinpath(*parts)
    if not (res.is_dir() or res.is_file()):
        raise InputError(f"bundled file matcal/{'/'.join(parts)} not found in this "
                         f"installation of matcal ({files('matcal')})")
    path = Path(str(res))
    if path.exists():
        path = path.resolve()  # a checkout: the real data/, calibrations/ (as in the README)
    else:                    # a zip import: resources without a file system path
        raise InputError(f"bundled file matcal/{'/'.join(parts)} is not on the file system "
                         "(install matcal unzipped)")
    return path


def data_dir() -> Path:
    """The bundled ``data/`` folder (specimens, synthetic media, ``manifest.json``)."""
    return bundled_path("data")


def calibrations_dir() -> Path:
    """The bundled ``calibrations/`` folder (records the FSI cases read by default)."""
    return bundled_path("calibrations")
