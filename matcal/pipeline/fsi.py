"""Calibration record -> FSI run (the ``fsi fin`` / ``fsi bell`` pipelines).

The FSI cases write their time series while they run, so these calls take
the output directory; they return the case's in-memory result
(:class:`matcal.fsi.cases.fin.FinResult`,
:class:`matcal.fsi.cases.bell.BellResult`). A bad record or an output in the
way fails before any work. The run writes into ``out_dir/.matcal-partial``
(:class:`matcal.atomic.StagedRun`): its files move into ``out_dir`` when the
run completes; a run that stops keeps them there (valid up to the stop) and
the next run starts afresh.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..atomic import StagedRun

__all__ = ["run_fin", "run_bell", "check_fin", "check_bell", "read_record"]


def read_record(record):
    """A record as a dict: a path is loaded (and validated) once, a dict passed through."""
    from ..record import load_record

    return load_record(record) if isinstance(record, (str, Path)) else record


def check_fin(record):
    """Fail (InputError) on a record the fin cannot use, before any output.

    Returns the fin's :class:`~matcal.fsi.coupling.SolidProperties` (``damping``
    None: the record has no damping, the fin runs undamped).
    """
    from ..fsi.cases.fin import solid_from_record

    return solid_from_record(record)


def check_bell(record, margin_record=None, setup=None) -> dict:
    """Fail (InputError) on records (or a bell file, ``setup.bell_file``) the bell cannot use, before any output.

    Returns ``{"centre": SolidProperties, "margin": SolidProperties}``.
    """
    from ..fsi.cases.bell import BellSetup, solids_from_records

    setup = setup if setup is not None else BellSetup()
    if setup.swim:
        from ..fsi.swim import hull_from_bell_file
        hull_from_bell_file(setup.bell_file)  # a bad [hull] table fails here too
    return solids_from_records(record, margin_record, setup)


def run_fin(record, *, out_dir, cycles: float = 1, resolution="coarse", force: bool = False,
            setup=None, progress=None):
    """Run the fin case with the material of ``record`` (path or dict).

    Parameters
    ----------
    record : str, Path or dict
        Calibration record (E, Poisson ratio, density, damping).
    out_dir : str or Path
        Where the case writes tip.csv, forces.csv, PNGs, VTK, MP4.
    cycles : float
        Servo periods (> 0).
    resolution : {"coarse", "medium", "fine"} or dict
    setup : matcal.fsi.cases.fin.FinSetup, optional
        Gait (amplitude, period), fluid, geometry (default: the thesis' fin).
    progress : callable, optional
        ``progress(step_info, tip_mm)`` after every step.

    Returns
    -------
    FinResult
    """
    from ..fsi.cases import fin

    record = read_record(record)                  # read once per run
    check_fin(record)
    with StagedRun(out_dir, fin.OUTPUTS, force) as st:
        res = fin.run(record, cycles=cycles, resolution=resolution, out_dir=st.path, force=False,
                      setup=setup if setup is not None else fin.FinSetup(), progress=progress)
    return replace(res, out_dir=Path(out_dir))


def run_bell(record, *, out_dir, margin_record=None, cycles: float = 1, resolution="coarse",
             force: bool = False, setup=None, progress=None, max_steps: int | None = None,
             swim: bool | None = None):
    """Run the bell case: centre material from ``record``, margin from ``margin_record``.

    Parameters
    ----------
    record : str, Path or dict
        Calibration record of the centre material (Mold Star 30).
    out_dir : str or Path
    margin_record : str, Path or dict, optional
        Margin material (default: the bundled Ecoflex 30 record).
    cycles : float
        Gait cycles (> 0).
    resolution : {"coarse", "medium", "fine"} or dict
    setup : matcal.fsi.cases.bell.BellSetup, optional
        Gait (period, stroke, phases), geometry, fluid.
    progress : callable, optional
        ``progress(step_info, fz_N, margin_mm)`` after every step.
    max_steps : int, optional
        Stop after this many steps (short checks).
    swim : bool, optional
        Free swimming (overrides ``setup.swim``): also ``swim.csv`` and
        ``swim.json``; the result's ``swim`` holds the summary.

    Returns
    -------
    BellResult
    """
    from ..fsi.cases import bell

    margin = margin_record if margin_record is not None else bell.default_margin_calibration()
    record, margin = read_record(record), read_record(margin)     # read once per run
    setup = setup if setup is not None else bell.BellSetup()
    if swim is not None:
        setup = replace(setup, swim=bool(swim))
    check_bell(record, margin, setup)
    with StagedRun(out_dir, bell.OUTPUTS, force) as st:
        res = bell.run(record, cycles=cycles, resolution=resolution, out_dir=st.path, force=False,
                       progress=progress, margin_calibration=margin, setup=setup, max_steps=max_steps)
    return replace(res, out_dir=Path(out_dir))
