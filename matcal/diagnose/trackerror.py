"""How much of a decay effect's residual signature a tracker's systematic error can mimic.

Naming rule (c) (:func:`matcal.diagnose.loop._matters`) holds an effect
against the measurement's systematic error scale ``e`` (RMS, residual unit:
for a video, :data:`matcal.video.accuracy.RESOLUTION_PX` times mm/px). A
tracker error ``g`` fitted with the effect fakes it by ``<g, s> / <s, s>``
(``s``: the effect's signature, what its refit removes from the residual, at
its fitted size). If ``g`` could take any shape of RMS ``e``, the worst case
is ``g`` along ``s``, and the effect is resolved only when
``rms(s) > e``. But a tracker's error takes the forms of
:func:`matcal.video.accuracy.tip_error_shapes` (offset, scale, speed and
position forms): the worst ``g`` of RMS ``e`` in their span fakes
``e rms(P s) / rms(s)^2`` of the effect, ``P`` the projection onto the
span of those shapes after the plain fit's own parameters (offset,
amplitude, phase, frequency, damping) absorbed what they can of them. The
effect is resolved against the tracker when that is below 1:

    rms(s)^2 > e rms(P s)

-- the old rule where the shapes can mimic all of ``s``; no constraint
where they cannot mimic any of it (the rest of ``s`` is the effect's own
evidence, held against the noise only).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["mimicked_rms", "resolved_against"]


def mimicked_rms(t_s, fitted, jacobian, signature) -> float:
    """RMS of the part of ``signature`` the tracker's error shapes can mimic.

    Parameters
    ----------
    t_s : (n,) ndarray, s
    fitted : (n,) ndarray
        The plain fit's model trace (the tip's motion the shapes are made of).
    jacobian : (n, k) ndarray or None
        The plain fit's Jacobian: what its parameters absorb of any shape.
    signature : (n,) ndarray
        What the effect's refit removes from the residual (residual unit).

    Returns
    -------
    float
        ``rms(P signature)`` (residual unit); ``rms(signature)`` when the
        shapes cannot be formed (then every shape counts, as before).
    """
    from ..video.accuracy import tip_error_shapes

    s = np.asarray(signature, float)
    B = tip_error_shapes(t_s, fitted)
    if B.shape[0] != s.size:
        return _rms(s)
    if jacobian is not None and np.shape(jacobian)[0] == s.size:
        J = np.asarray(jacobian, float)
        J = J[:, np.all(np.isfinite(J), axis=0)]
        if J.size:
            Q, _ = np.linalg.qr(J)
            B = B - Q @ (Q.T @ B)
    U, sv, _ = np.linalg.svd(B, full_matrices=False)
    if not sv.size or not sv[0] > 0:
        return _rms(s)
    U = U[:, sv > 1e-8 * sv[0]]
    return _rms(U @ (U.T @ s))


def resolved_against(explained: float, mimicked: float, systematic: float) -> bool:
    """``explained^2 > systematic * mimicked`` (module docstring); False when nothing is explained."""
    if not explained > 0:
        return False
    return bool(explained * explained > systematic * min(mimicked, explained))


def _rms(a: np.ndarray) -> float:
    return math.sqrt(float(np.mean(a * a))) if a.size else 0.0
