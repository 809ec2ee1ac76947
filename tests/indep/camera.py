"""Pinhole camera of the independent generator: ray casting from image pixels to planes.

World frame: the graph paper is the plane Z = 0 with paper coordinates
(u right, v up) in mm; Z points towards the camera. A plane parallel to the
paper at Z = h (h > 0: nearer the camera) holds the clamp and the strip.

The image is formed by *inverse mapping*: every observed pixel is first
undistorted (radial polynomial about the principal point in OpenCV's
normalised radius, radius / focal length; inverted by Newton), then its ray is
intersected with the plane wanted. Forward projection only serves to bound the
pixels an object may cover and to report truths in pixels.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Camera", "make_camera", "rotation"]


def rotation(axis: str, ang_rad: float) -> np.ndarray:
    """(3, 3) right-handed rotation about x, y or z."""
    c, s = np.cos(ang_rad), np.sin(ang_rad)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@dataclass(frozen=True)
class Camera:
    """A distorting pinhole camera looking at the paper.

    Attributes
    ----------
    size : (int, int)
        (width, height), px.
    f_px : float
        Focal length, px.
    c_px : (2,) ndarray
        Principal point (= distortion centre), px.
    R : (3, 3) ndarray
        World -> camera rotation (camera x right, y down, z forward).
    C : (3,) ndarray
        Camera centre in the world, mm.
    k1, k2 : float
        Radial distortion: observed = c + (p - c)(1 + k1 rho^2 + k2 rho^4),
        rho = |p - c| / f_px (OpenCV's normalised radius) with p the ideal pixel.
    """

    size: tuple
    f_px: float
    c_px: np.ndarray
    R: np.ndarray
    C: np.ndarray
    k1: float
    k2: float

    @property
    def r0(self) -> float:
        """Distortion normalising radius: the focal length, px (OpenCV convention)."""
        return float(self.f_px)

    @property
    def distance_mm(self) -> float:
        """Camera-paper distance along the optical axis, mm."""
        d = self.R.T @ np.array([0.0, 0.0, 1.0])
        return float(-self.C[2] / d[2])

    # ------------------------------------------------------------ lens
    def distort(self, p) -> np.ndarray:
        """Ideal px (n, 2) -> observed px (n, 2)."""
        q = np.asarray(p, float) - self.c_px
        r2 = np.sum(q * q, axis=-1, keepdims=True) / self.r0 ** 2
        return self.c_px + q * (1 + self.k1 * r2 + self.k2 * r2 * r2)

    def undistort(self, p) -> np.ndarray:
        """Observed px (..., 2) -> ideal px, Newton on the normalised radius."""
        q = np.asarray(p, float) - self.c_px
        rd = np.sqrt(np.sum(q * q, axis=-1)) / self.r0
        ru = rd.copy()
        if self.k1 or self.k2:
            for _ in range(5):
                r2 = ru * ru
                g = ru * (1 + r2 * (self.k1 + self.k2 * r2)) - rd
                ru -= g / (1 + r2 * (3 * self.k1 + 5 * self.k2 * r2))
        scale = np.where(rd > 0, ru / np.maximum(rd, 1e-300), 1.0)
        return self.c_px + q * scale[..., None]

    # ------------------------------------------------------------ geometry
    def project(self, uvz) -> np.ndarray:
        """World points (n, 3) mm -> observed px (n, 2)."""
        X = (np.asarray(uvz, float) - self.C) @ self.R.T
        p = self.f_px * X[:, :2] / X[:, 2:3] + self.c_px
        return self.distort(p)

    def cast(self, px_obs, z_mm: float) -> np.ndarray:
        """Observed px (..., 2) -> (u, v) mm on the plane Z = z_mm (ray casting)."""
        p = self.undistort(px_obs)
        ray = np.stack([(p[..., 0] - self.c_px[0]) / self.f_px,
                        (p[..., 1] - self.c_px[1]) / self.f_px,
                        np.ones(p.shape[:-1])], axis=-1) @ self.R      # camera -> world
        lam = (z_mm - self.C[2]) / ray[..., 2]
        return self.C[:2] + lam[..., None] * ray[..., :2]

    def mm_per_px(self, z_mm: float = 0.0) -> float:
        """Scale at the principal point on the plane Z = z_mm, mm/px."""
        a = self.cast(np.array([self.c_px, self.c_px + [1.0, 0.0], self.c_px + [0.0, 1.0]]),
                      z_mm)
        return float(np.sqrt(abs(np.linalg.det(np.column_stack([a[1] - a[0], a[2] - a[0]])))))

    def to_dict(self) -> dict:
        return {"size": list(self.size), "f_px": self.f_px, "c_px": self.c_px.tolist(),
                "R": self.R.tolist(), "C_mm": self.C.tolist(), "k1": self.k1, "k2": self.k2,
                "r0_px": self.r0, "distance_mm": self.distance_mm,
                "mm_per_px_paper": self.mm_per_px(0.0),
                "distortion": "observed = c + (p - c)(1 + k1 rho^2 + k2 rho^4), rho = |p - c|/f_px"}


def make_camera(size, mm_per_px: float, look_at_mm, distance_mm: float = 400.0,
                roll_deg: float = 0.0, tilt_deg=(0.0, 0.0), k1: float = 0.0,
                k2: float = 0.0) -> Camera:
    """Camera at ``distance_mm`` whose optical axis meets the paper at ``look_at_mm``.

    ``mm_per_px`` is the paper scale at the principal point for the untilted
    camera (sets the focal length); ``roll_deg`` turns the image about the
    optical axis, ``tilt_deg`` = (about the paper's u, about its v axis).
    """
    w, h = size
    R0 = np.diag([1.0, -1.0, -1.0])                     # square-on: x=u, y=-v, z=-Z
    R = rotation("x", np.radians(tilt_deg[0])) @ rotation("y", np.radians(tilt_deg[1])) \
        @ rotation("z", np.radians(roll_deg)) @ R0
    d = R.T @ np.array([0.0, 0.0, 1.0])                 # viewing direction in the world
    P = np.array([look_at_mm[0], look_at_mm[1], 0.0])
    C = P - distance_mm * d
    return Camera((int(w), int(h)), distance_mm / mm_per_px,
                  np.array([(w - 1) / 2.0, (h - 1) / 2.0]), R, C, float(k1), float(k2))
