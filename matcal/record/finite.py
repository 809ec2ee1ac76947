"""No NaN in a record: non-finite numbers found, named by their key path, and left out.

A calibration record is JSON without NaN/Infinity (:func:`matcal.record.io.record_to_json`
refuses them). A sub-estimate that failed (a diagnostic statistic of a
degenerate fit, a backbone point of a zero extremum) must not cost the whole
run at the last step: :func:`drop_nonfinite` replaces such numbers by
``None`` (JSON ``null``) and returns where they were, for one warning line.
Required numbers are checked by the schema afterwards, so a non-finite
period or damping ratio still fails, with the key's name.
"""
from __future__ import annotations

import math
from typing import Any

__all__ = ["drop_nonfinite"]


def drop_nonfinite(obj: Any, path: str = "") -> tuple[Any, list[str]]:
    """A copy of ``obj`` with every non-finite float replaced by None, and their paths.

    Parameters
    ----------
    obj : dict, list, tuple, float or anything else
        Nested record blocks; numpy scalars count as floats, numpy arrays are
        walked like lists.
    path : str
        Prefix of the reported key paths.

    Returns
    -------
    (clean, paths) : (same structure, list of str)
        ``paths`` like ``"diagnosis.tried[2].max_correlation"``.

    Examples
    --------
    >>> drop_nonfinite({"a": [1.0, float("nan")], "b": {"c": float("inf")}})
    ({'a': [1.0, None], 'b': {'c': None}}, ['a[1]', 'b.c'])
    """
    bad: list[str] = []
    return _walk(obj, path, bad), bad


def _walk(o, path, bad):
    if isinstance(o, dict):
        return {k: _walk(v, f"{path}.{k}" if path else str(k), bad) for k, v in o.items()}
    if isinstance(o, (list, tuple)) or type(o).__name__ == "ndarray":
        out = [_walk(v, f"{path}[{i}]", bad) for i, v in enumerate(list(o))]
        return tuple(out) if isinstance(o, tuple) else out
    if isinstance(o, bool) or o is None or isinstance(o, (str, int)):
        return o
    try:
        v = float(o)
    except (TypeError, ValueError):
        return o
    if math.isfinite(v):
        return o
    bad.append(path)
    return None
