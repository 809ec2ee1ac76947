"""What the tracker's systematic error can look like: its scale and its shapes on a tip trace.

matcal finds the strip's edges to sub-pixel precision on compressed video.
Their *systematic* error -- what averaging many frames does not remove --
is of the order of :data:`RESOLUTION_PX` (0.1 px) across the strip and
:data:`END_PX` (1 px) along it (tip face, clamp edge). In mm it scales with
the camera's ``mm_per_px``.

On a decay's tip trace ``x(t)`` that error is not arbitrary: it comes from
how an edge is found, so it takes the forms :func:`tip_error_shapes` lists,
each a function of the tip's own position and speed:

- a constant offset and a scale error (px -> mm);
- a bias tied to the speed: the frame's exposure smears a moving edge (a lag
  ``~ v``, a blur width ``~ |v|``, an asymmetric smear ``~ v |v|``, a
  threshold edge that jumps with the direction of motion ``~ sign(v)``);
- a bias tied to the position: the camera model's residual distortion and
  perspective over the swing (``~ x^2``, ``~ x^3``); a phase-locked
  harmonic ``k f1`` of the swing is of this kind.

A diagnosis holds against the systematic scale only the part of an effect's
residual signature these shapes can mimic (:mod:`matcal.diagnose.trackerror`).
"""
from __future__ import annotations

import numpy as np

__all__ = ["RESOLUTION_PX", "END_PX", "SHAPES", "tip_error_shapes"]

#: the smallest noise floor the diagnosis believes: systematic sub-pixel edge error
#: of compressed video (0.1 px); residual structure below it is not reported.
RESOLUTION_PX = 0.1
#: accuracy of the strip's ends along the strip (tip face, clamp edge), px: an order worse
#: than its edges across the strip; weights the tangential end terms of the fit.
END_PX = 1.0
#: the shapes of :func:`tip_error_shapes`, in column order.
SHAPES = ("offset", "scale", "speed", "|speed|", "speed|speed|", "sign(speed)",
          "position^2", "position^3")


def tip_error_shapes(t_s: np.ndarray, x_mm: np.ndarray) -> np.ndarray:
    """The forms a tracker's systematic error takes on a tip trace, one column each.

    Parameters
    ----------
    t_s : (n,) ndarray, s
        Sample times (increasing).
    x_mm : (n,) ndarray
        The tip's true (e.g. fitted, noise-free) trace; any unit.

    Returns
    -------
    (n, len(SHAPES)) ndarray
        Columns in :data:`SHAPES` order, each of unit RMS (a flat trace gives
        zero columns for the shapes it cannot form). ``sign(speed)`` is
        smoothed over 5 % of the RMS speed.
    """
    t = np.asarray(t_s, float)
    x = np.asarray(x_mm, float)
    c = x - np.mean(x)
    v = np.gradient(c, t) if t.size > 1 else np.zeros_like(c)
    cs, vs = _unit(c), _unit(v)
    cols = [np.ones_like(c), cs, vs, np.abs(vs), vs * np.abs(vs), np.tanh(vs / 0.05),
            cs * cs, cs ** 3]
    return np.column_stack([_unit(col) for col in cols])


def _unit(a: np.ndarray) -> np.ndarray:
    r = float(np.sqrt(np.mean(a * a))) if a.size else 0.0
    return a / r if r > 0 else np.zeros_like(a)
