"""Structured quadratic mesh of the free part of a strip.

The mesh covers the FREE length only: reference coordinates ``X`` from the
clamp edge (``X = 0``, boundary ``"clamp"``, all displacements fixed) to the
tip (``X = L``, boundary ``"tip"``), ``Y`` across the thickness with the
mid-line at ``Y = 0``. The number of elements across the thickness is even,
so the mid-line is a line of nodes and its deformed shape is read off the
nodal displacements without interpolation error.

Elements are 9-node biquadratic quadrilaterals (``MeshQuad2``), so an
optional uniform initial curvature ``kappa0`` (1/m) maps the reference
configuration exactly onto circular arcs (isoparametric geometry):
``x = (R - Y) sin(X/R)``, ``y = R - (R - Y) cos(X/R)``, ``R = 1/kappa0``;
``kappa0 > 0`` curls the strip toward +y of the model frame.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from skfem import MeshQuad1, MeshQuad2

from ..errors import InputError

__all__ = ["StripMesh", "strip_mesh", "default_divisions", "graded_divisions"]


@dataclass(frozen=True)
class StripMesh:
    """A meshed strip.

    Attributes
    ----------
    mesh : skfem.MeshQuad2
        Boundaries ``"clamp"`` and ``"tip"``; coordinates in m (model frame).
    length_m, thickness_m : float
        Free length and thickness, m.
    nx, ny : int
        Elements along the length and across the thickness (ny even).
    kappa0 : float
        Initial (stress-free) curvature, 1/m.
    x0 : float
        Model-frame X of the clamp edge, m (0, or the inner radius of an
        axisymmetric annulus).
    s_m : (n,) ndarray
        Reference arc length of the mid-line nodes from the clamp edge, m
        (element vertices and edge midpoints, n = 2 nx + 1).
    """

    mesh: MeshQuad2
    length_m: float
    thickness_m: float
    nx: int
    ny: int
    kappa0: float
    s_m: np.ndarray
    x0: float = 0.0

    def reference_midline(self) -> np.ndarray:
        """Undeformed mid-line at ``s_m``, (n, 2) ndarray, m (model frame)."""
        mid = np.stack(_arc_map(self.s_m, np.zeros_like(self.s_m), self.kappa0), axis=1)
        mid[:, 0] += self.x0
        return mid


def default_divisions(length_m: float, thickness_m: float,
                      element_size_m: float | None = None, ny: int = 2):
    """Default element vertices along the strip and ``ny``: ``(X, ny)``.

    Element length ``element_size_m`` (default twice the thickness) away from
    the clamp, graded down to a quarter of the thickness at the clamp (see
    :func:`graded_divisions`); measured accuracy in docs/solid.md.
    """
    if element_size_m is None:
        element_size_m = 2.0 * thickness_m
    if not element_size_m > 0:
        raise InputError(f"element size must be > 0, got {element_size_m}")
    h_root = min(0.25 * thickness_m, element_size_m)
    return graded_divisions(length_m, element_size_m, h_root), ny


def graded_divisions(length_m: float, h_max: float, h_root: float,
                     ratio: float = 1.3) -> np.ndarray:
    """Element vertex positions along the strip, refined toward the clamp, (nx + 1,).

    Element lengths grow geometrically from ``h_root`` at the clamp by ``ratio``
    up to ``h_max``; the whole sequence is scaled to end exactly at ``length_m``.
    The clamp (fully fixed face) has a stress boundary layer about one
    thickness long that a uniform coarse mesh under-resolves.
    """
    if not (h_max > 0 and h_root > 0 and ratio >= 1.0):
        raise InputError(f"element size must be > 0, got {h_max}, {h_root}")
    sizes, total = [], 0.0
    h = min(h_root, h_max)
    while total < length_m * (1 - 1e-9):
        sizes.append(h)
        total += h
        h = min(h * ratio, h_max)
    sizes = np.array(sizes) * length_m / total
    return np.concatenate([[0.0], np.cumsum(sizes)])


def strip_mesh(length_m: float, thickness_m: float, nx, ny: int = 2,
               kappa0: float = 0.0, clamp_edge=None, x0: float = 0.0) -> StripMesh:
    """Mesh the free part of a strip.

    Parameters
    ----------
    length_m, thickness_m : float
        Free length and thickness, m (> 0).
    nx : int or (nx + 1,) array_like
        Elements along the length (>= 1, uniform), or the element vertex
        positions along the length from 0 to ``length_m`` (e.g.
        :func:`graded_divisions`).
    ny : int
        Elements across the thickness (even, >= 2).
    kappa0 : float
        Uniform initial curvature, 1/m; ``|kappa0| * length_m`` must stay
        below pi and ``|kappa0| * thickness_m / 2`` below 1.
    clamp_edge : callable or None
        ``c(Y) -> X`` offset of the clamp face (m) for a curved root, e.g. a
        flag attached to a cylinder of radius r: ``sqrt(r**2 - Y**2) - r``.
        The mid-line must start at the clamp edge (``c(0) = 0``); reference
        points are stretched linearly, ``X' = c(Y) + X (L - c(Y)) / L``.
    x0 : float
        Shift of the whole mesh along X, m: in axisymmetry the clamp face sits
        at radius ``x0`` (an annulus ``x0 <= r <= x0 + length_m``).

    Returns
    -------
    StripMesh
    """
    if not (length_m > 0 and thickness_m > 0):
        raise InputError(f"strip length and thickness must be > 0, got {length_m}, {thickness_m}")
    if np.ndim(nx) == 1:
        X = np.asarray(nx, float)
        if X.size < 2 or not (np.all(np.diff(X) > 0) and np.isclose(X[0], 0.0)
                              and np.isclose(X[-1], length_m)):
            raise InputError("element vertex positions must increase from 0 to the length")
        X[0], X[-1] = 0.0, length_m
        nx = X.size - 1
    elif int(nx) >= 1:
        X = np.linspace(0.0, length_m, int(nx) + 1)
    if int(nx) < 1 or int(ny) < 2 or int(ny) % 2:
        raise InputError(f"need nx >= 1 and an even ny >= 2 elements, got nx={nx}, ny={ny}")
    if abs(kappa0) * length_m >= np.pi or abs(kappa0) * thickness_m / 2 >= 1.0:
        raise InputError(f"initial curvature {kappa0} 1/m is too large for this strip")
    nx, ny = int(nx), int(ny)
    Y = np.linspace(-thickness_m / 2, thickness_m / 2, ny + 1)
    base = MeshQuad2.from_mesh(MeshQuad1.init_tensor(X, Y))
    tol = 1e-9 * length_m
    base = base.with_boundaries({
        "clamp": lambda x: np.abs(x[0]) < tol,
        "tip": lambda x: np.abs(x[0] - length_m) < tol,
    })
    if clamp_edge is not None:
        c = np.asarray(clamp_edge(base.doflocs[1]), float)
        if abs(float(np.asarray(clamp_edge(np.zeros(1)))[0])) > tol or np.any(np.abs(c) >= length_m):
            raise InputError("clamp_edge must give 0 at the mid-line and stay within the strip length")
        xs = c + base.doflocs[0] * (length_m - c) / length_m
        base = dataclasses.replace(base, doflocs=np.vstack([xs, base.doflocs[1]]))
    if kappa0 != 0.0:
        xs, ys = _arc_map(base.doflocs[0], base.doflocs[1], kappa0)
        base = dataclasses.replace(base, doflocs=np.vstack([xs, ys]))
    if x0 != 0.0:
        base = dataclasses.replace(base, doflocs=base.doflocs + np.array([[float(x0)], [0.0]]))
    s = np.empty(2 * nx + 1)
    s[0::2], s[1::2] = X, 0.5 * (X[:-1] + X[1:])
    return StripMesh(base, float(length_m), float(thickness_m), nx, ny, float(kappa0), s,
                     float(x0))


def _arc_map(X, Y, kappa0):
    """Map straight reference coordinates onto arcs of curvature kappa0."""
    if kappa0 == 0.0:
        return np.asarray(X, float), np.asarray(Y, float)
    R = 1.0 / kappa0
    return (R - Y) * np.sin(X / R), R - (R - Y) * np.cos(X / R)
