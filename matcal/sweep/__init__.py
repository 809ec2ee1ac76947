"""``matcal sweep``: a grid or list of pipeline runs as Dask distributed tasks.

:func:`load_spec` reads and checks a ``SPEC.toml`` (:mod:`matcal.sweep.spec`)
into :class:`Task` s of one kind (:mod:`matcal.sweep.kinds`: ``modulus``,
``damping``, ``fin``, ``bell``); :func:`run_sweep` runs the unfinished ones on
a LocalCluster or a scheduler, one output folder per task, and writes the
results table and the summary figures (:mod:`matcal.sweep.engine`).
"""
from __future__ import annotations

from .engine import (SweepProgress, SweepResult, execute_task, open_client, results_table,
                     run_sweep, write_results)
from .kinds import KINDS, Kind, Param, calibration_figures
from .spec import SweepSpec, Task, load_spec, parse_spec

__all__ = ["load_spec", "parse_spec", "SweepSpec", "Task", "run_sweep", "execute_task",
           "open_client", "SweepProgress", "SweepResult", "results_table", "write_results",
           "KINDS", "Kind", "Param", "calibration_figures"]
