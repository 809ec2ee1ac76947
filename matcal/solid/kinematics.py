"""Kinematics of the 2D strip models: plane and axisymmetric deformation gradients.

All tensors are carried as 3x3 arrays of shape ``(3, 3, nel, nqp)`` so one
set of material laws serves every kinematic model:

* ``"strain"`` (plane strain) and ``"stress"`` (plane stress, see
  :mod:`matcal.solid.materials` for how its constants are formed): the
  out-of-plane displacement gradient is zero, ``F33 = 1``;
* ``"axisymmetric"``: coordinates ``(r, z)``, the hoop stretch is
  ``F33 = 1 + u_r / r`` and every integral carries the weight ``r``
  (forces are per radian of revolution).
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["PLANES", "check_plane", "gradient3", "weight", "identity3",
           "mul", "tr", "ddot", "inv3", "det3"]

#: Kinematic models understood by the solid module.
PLANES = ("strain", "stress", "axisymmetric")


def check_plane(plane: str) -> str:
    """Return ``plane`` if it is a known kinematic model, else raise InputError."""
    if plane not in PLANES:
        raise InputError(f"plane must be one of {list(PLANES)}, got {plane!r}")
    return plane


def gradient3(field, x: np.ndarray, axisymmetric: bool) -> np.ndarray:
    """Displacement gradient of a vector field as a 3x3 tensor.

    Parameters
    ----------
    field : DiscreteField
        value (2, nel, nqp) and ``field.grad`` (2, 2, nel, nqp).
    x : (2, nel, nqp) ndarray
        Reference coordinates of the quadrature points, m.
    axisymmetric : bool
        Add the hoop term ``u_r / r`` in the (2, 2) slot.

    Returns
    -------
    G : (3, 3, nel, nqp) ndarray
    """
    g = field.grad
    G = np.zeros((3, 3) + g.shape[2:])
    G[:2, :2] = g
    if axisymmetric:
        G[2, 2] = np.asarray(field)[0] / x[0]
    return G


def weight(x: np.ndarray, axisymmetric: bool):
    """Integration weight: ``r`` for axisymmetric models, else 1."""
    return x[0] if axisymmetric else 1.0


def identity3(like: np.ndarray) -> np.ndarray:
    """Identity broadcast to the shape of a (3, 3, ...) tensor field."""
    out = np.zeros_like(like)
    for i in range(3):
        out[i, i] = 1.0
    return out


def mul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Matrix product of (3, 3, ...) tensor fields."""
    return np.einsum("ij...,jk...->ik...", A, B)


def tr(A: np.ndarray) -> np.ndarray:
    """Trace of a (3, 3, ...) tensor field."""
    return A[0, 0] + A[1, 1] + A[2, 2]


def ddot(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Double contraction ``A : B`` of (3, 3, ...) tensor fields."""
    return np.einsum("ij...,ij...->...", A, B)


def det3(A: np.ndarray) -> np.ndarray:
    """Determinant of a (3, 3, ...) tensor field."""
    return (A[0, 0] * (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1])
            - A[0, 1] * (A[1, 0] * A[2, 2] - A[1, 2] * A[2, 0])
            + A[0, 2] * (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]))


def inv3(A: np.ndarray) -> np.ndarray:
    """Inverse of a (3, 3, ...) tensor field (adjugate / determinant)."""
    d = det3(A)
    inv = np.empty_like(A)
    for i in range(3):
        for j in range(3):
            i1, i2 = (j + 1) % 3, (j + 2) % 3
            j1, j2 = (i + 1) % 3, (i + 2) % 3
            inv[i, j] = A[i1, j1] * A[i2, j2] - A[i1, j2] * A[i2, j1]
    return inv / d
