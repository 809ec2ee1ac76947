"""One rigid axial degree of freedom of a free body in the monolithic FSI system.

A free swimmer (the bell with its hull) or a falling sphere is a rigid frame
moving along the axis with velocity ``U`` (m/s) and position ``Z`` (m). The
frame carries the dofs of some prescribed motions (the bell's apex and
string, the sphere's surface): their velocity is ``U`` plus the prescribed
velocity relative to the frame, their displacement ``Z`` plus the prescribed
one. With ``translate_mesh`` the whole mesh translates with the frame (the
outer boundaries' mesh displacement is ``Z`` along the axis): the tank window
follows the body, while the velocity prescribed on the outer walls stays the
lab-frame one (fluid at rest there). The equations stay those of the inertial
lab frame, so no fictitious force is needed.

The extra Newton row is the frame's momentum balance,

    m (U - U_old)/dt - F_ext + sum_{d carried, axial} R_d = 0,

where ``R_d`` are the coupled (fluid + solid) momentum residuals of the
carried dofs: the force the frame must apply to keep them on their
prescribed track, i.e. minus the force they apply to the frame. Its column
is the sum of the Newton matrix columns of the carried dofs (dv_d/dU = 1);
the mesh translation's effect on the forms is left out of the matrix, as the
rest of the mesh dependence is (:mod:`matcal.fsi.coupling`).

Position ``Z = Z_old + dt (theta U + (1 - theta) U_old)``, the one-leg theta
rule of the solid. In axisymmetry the rows are per radian, so the frame's
mass and force enter divided by 2 pi.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import InputError

__all__ = ["AxialBody", "BodyState", "augment", "carried_dofs"]


@dataclass(frozen=True)
class AxialBody:
    """A rigid frame free to move along the axis (y = z).

    Attributes
    ----------
    mass_kg : float
        Rigid mass moving with the frame that is not meshed (hull, sphere), kg
        (full body, not per radian; >= 0).
    force_N : float
        Constant external axial force on that mass (net weight: gravity minus
        buoyancy), N, + towards +z.
    carried : tuple of str
        ``motion`` keys whose dofs move with the frame.
    translate_mesh : bool
        The whole mesh translates with the frame (tank window following the body).
    u0 : float, m/s
        Initial velocity.
    """

    mass_kg: float
    force_N: float
    carried: tuple
    translate_mesh: bool = True
    u0: float = 0.0

    def check(self, motion: dict, shape_derivative: bool) -> None:
        """One-line InputError on a body the solver cannot use."""
        if not (np.isfinite(self.mass_kg) and self.mass_kg >= 0):
            raise InputError(f"body mass must be >= 0 kg, got {self.mass_kg}")
        if not (np.isfinite(self.force_N) and np.isfinite(self.u0)):
            raise InputError("body force and initial velocity must be finite numbers")
        if not self.carried:
            raise InputError("a free body needs at least one carried motion (its surface or its holders)")
        for k in self.carried:
            if k not in motion:
                raise InputError(f"body carries motion {k!r}, which is not prescribed (has {sorted(motion)})")
        if shape_derivative:
            raise InputError("a free body is not available with shape_derivative=True")


@dataclass
class BodyState:
    """Frame velocity ``U`` (m/s) and position ``Z`` (m) at the last converged step."""

    U: float
    Z: float = 0.0


def carried_dofs(motion_dofs: dict, carried) -> np.ndarray:
    """Axial (odd) velocity dofs of the carried motion keys, sorted."""
    d = np.unique(np.concatenate([motion_dofs[k] for k in carried]))
    return d[d % 2 == 1]


def augment(R: np.ndarray, K, nv: int, cdofs: np.ndarray, inertia: float, force: float,
            U: float, U_old: float, dt: float):
    """Append the frame's row to the residual (and its row/column to the Newton matrix).

    Parameters
    ----------
    R : (n,) ndarray      coupled residual over (v, p[, ps])
    K : (n, n) sparse or None
    nv : int              velocity dofs (the carried dofs index into them)
    cdofs : (k,) int ndarray
    inertia, force : float  the frame's mass and external force in the problem's units
                            (per radian in axisymmetry), kg and N
    U, U_old : float, m/s
    dt : float, s

    Returns
    -------
    R : (n + 1,) ndarray
    K : (n + 1, n + 1) csc matrix or None
    """
    r_u = float(R[cdofs].sum()) + inertia * (U - U_old) / dt - force
    Rb = np.append(R, r_u)
    if K is None:
        return Rb, None
    K = K.tocsc()
    col = sp.csc_matrix(K[:, cdofs].sum(axis=1))
    Kr = K.tocsr()
    row = sp.csr_matrix(Kr[cdofs].sum(axis=0))
    corner = float(Kr[cdofs][:, cdofs].sum()) + inertia / dt
    return Rb, sp.bmat([[K, col], [row, sp.csr_matrix([[corner]])]], format="csc")
