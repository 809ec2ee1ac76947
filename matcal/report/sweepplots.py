"""Summary plots of a sweep's results table: one figure per swept parameter.

Each figure has one panel per key figure (E, damping ratio, tip amplitude,
...) against the parameter; numeric parameters on a numeric axis, others
(media files, labels) as categories. A figure with a ``<name>_ci95_lo`` /
``_hi`` column gets its 95 % interval as error bars. Failed tasks are left
out (they are in the table with their error line).
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .style import COLORS, _figure, _rc

__all__ = ["plot_sweep", "plot_against", "summary_name", "UNITS"]

#: units of the figures whose names do not end in one
UNITS = {"E": "Pa", "alpha": "1/s", "beta": "s", "tau": "s", "G_1": "Pa", "tau_1": "s",
         "damping_ratio": "1", "poisson": "1"}


def summary_name(param: str) -> str:
    """File name of the summary figure of a parameter."""
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in param)
    return f"summary_{safe}.png"


def _label(v) -> str:
    s = str(v)
    return Path(s).name if ("/" in s or "\\" in s) else s


def _numeric(values) -> np.ndarray | None:
    try:
        x = np.array([float(v) for v in values])
    except (TypeError, ValueError):
        return None
    return x if np.all(np.isfinite(x)) else None


def plot_against(table, x: str, ys, path) -> Path | None:
    """One PNG: each column of ``ys`` (that has numbers) against column ``x``.

    Parameters
    ----------
    table : pandas.DataFrame      the results table (rows with ``status == "done"`` drawn)
    x : str                       column on the horizontal axis
    ys : sequence of str          figure columns, one panel each
    path : str or Path            PNG written atomically

    Returns
    -------
    Path, or None when there is nothing to draw.
    """
    from ..atomic import atomic_write_bytes

    done = table[table["status"] == "done"] if "status" in table else table
    if x not in done or done.empty:
        return None
    panels = []
    for y in ys:
        if y in done and y != x:
            v = np.array([np.nan if val is None else float(val) for val in done[y]], float)
            if np.isfinite(v).any():
                panels.append((y, v))
    if not panels:
        return None
    xs = _numeric(done[x])
    cats = None
    if xs is None:
        cats = list(dict.fromkeys(_label(v) for v in done[x]))
        xs = np.array([cats.index(_label(v)) for v in done[x]], float)
    order = np.argsort(xs, kind="stable")
    with _rc():
        fig, axes = _figure(4.2 * len(panels), 3.2, ncols=len(panels))
        for ax, (y, v) in zip(axes[0], panels):
            lo, hi = (f"{y}_ci95_lo", f"{y}_ci95_hi")
            if lo in done and hi in done:
                a = np.array([np.nan if t is None else float(t) for t in done[lo]])
                b = np.array([np.nan if t is None else float(t) for t in done[hi]])
                err = np.vstack([v - a, b - v])
                ok = np.isfinite(err).all(axis=0)
                ax.errorbar(xs[ok], v[ok], yerr=err[:, ok], fmt="none", ecolor=COLORS["before"],
                            capsize=3, lw=1, label="95 % interval")
            ax.plot(xs[order], v[order], "o" if cats else "o-", color=COLORS["model"], ms=5)
            ax.set_xlabel(x)
            ax.set_ylabel(f"{y} ({UNITS[y]})" if y in UNITS else y)
            fin = v[np.isfinite(v)]
            if fin.size > 1 and fin.min() > 0 and fin.max() / fin.min() > 20:
                ax.set_yscale("log")
            if cats is not None:
                ax.set_xticks(range(len(cats)), cats, rotation=30, ha="right")
        fig.suptitle(f"{', '.join(y for y, _ in panels)} against {x}")
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
    p = atomic_write_bytes(path, buf.getvalue(), force=True)
    p.chmod(0o644)                       # the atomic writer's temp files are private
    return p


def plot_sweep(table, swept, figures, out_dir, x: str | None = None, ys=()) -> list:
    """The summary figures of a sweep: one per swept parameter, plus ``x`` if chosen.

    Returns
    -------
    list of Path written (``out_dir/summary_<param>.png``).
    """
    ys = tuple(ys) or tuple(figures)
    params = list(swept) + ([x] if x and x not in swept else [])
    out = []
    for p in params:
        path = plot_against(table, p, ys, Path(out_dir) / summary_name(p))
        if path is not None:
            out.append(path)
    return out
