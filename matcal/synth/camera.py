"""Pinhole camera with perspective tilt and radial distortion for synthetic scenes.

Frames
------
Paper frame (mm): ``u`` to the right, ``v`` up along the graph paper as the
untilted camera sees it; the grid lines sit at integer multiples of the pitch.
A point may lie ``h_mm`` *in front of* the paper (towards the camera): the
strip and the clamp sit in a plane at ``h = strip_depth_mm`` (parallax).

Internally the world frame is OpenCV-like and right-handed: ``X = u``,
``Y = -v``, ``Z = -h`` (``Z`` points away from the camera, into the paper),
so the strip plane is ``Z = -strip_depth_mm``. The camera looks at the paper
point ``look_at_mm`` from ``distance_mm``; the tilts rotate the camera about
that point (an orbit), so ``look_at_mm`` stays on the optical axis.

Projection (the OpenCV model, so ``cv2.projectPoints`` with
:meth:`SynthCamera.opencv` reproduces it)::

    Xc = R (X - C),  x = Xc/Zc, y = Yc/Zc,  r2 = x^2 + y^2,
    d = 1 + k1 r2 + k2 r2^2,  px = (fx x d + cx, fy y d + cy)
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError

__all__ = ["SynthCamera", "rotation_matrix"]


def rotation_matrix(tilt_x_deg: float, tilt_y_deg: float, roll_deg: float) -> np.ndarray:
    """World-to-camera rotation ``R = Rz(roll) @ Ry(tilt_y) @ Rx(tilt_x)``, (3, 3)."""
    ax, ay, az = np.deg2rad([tilt_x_deg, tilt_y_deg, roll_deg])
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class SynthCamera:
    """A pinhole camera looking at graph paper.

    Parameters
    ----------
    width_px, height_px : int
        Image size.
    focal_px : float
        Focal length in pixels (square pixels).
    distance_mm : float
        Distance from the centre of projection to the paper along the optical axis.
    look_at_mm : (2,) tuple, mm
        Paper point on the optical axis (paper frame).
    tilt_x_deg, tilt_y_deg, roll_deg : float
        Camera rotation about the paper point (perspective tilt about the
        image x and y axes, roll about the optical axis).
    k1, k2 : float
        Radial distortion (OpenCV convention, normalised coordinates).
    principal_px : (2,) tuple or None
        Principal point; image centre ``((W-1)/2, (H-1)/2)`` when None.
    """

    width_px: int = 1280
    height_px: int = 720
    focal_px: float = 4000.0
    distance_mm: float = 400.0
    look_at_mm: tuple = (0.0, 0.0)
    tilt_x_deg: float = 0.0
    tilt_y_deg: float = 0.0
    roll_deg: float = 0.0
    k1: float = 0.0
    k2: float = 0.0
    principal_px: tuple | None = field(default=None)

    def __post_init__(self):
        if self.width_px < 16 or self.height_px < 16:
            raise InputError(f"camera image size too small: {self.width_px}x{self.height_px}")
        if not self.focal_px > 0 or not self.distance_mm > 0:
            raise InputError("camera focal_px and distance_mm must be > 0")
        if max(abs(self.tilt_x_deg), abs(self.tilt_y_deg)) >= 60:
            raise InputError("camera tilt must be below 60 degrees")
        object.__setattr__(self, "look_at_mm", tuple(float(v) for v in self.look_at_mm))
        if self.principal_px is not None:
            object.__setattr__(self, "principal_px", tuple(float(v) for v in self.principal_px))

    # ------------------------------------------------------------ constructors
    @classmethod
    def from_scale(cls, mm_per_px: float, distance_mm: float = 400.0, **kw) -> "SynthCamera":
        """Camera whose untilted scale at the paper is ``mm_per_px``."""
        if not mm_per_px > 0:
            raise InputError(f"mm_per_px must be > 0, got {mm_per_px}")
        return cls(focal_px=distance_mm / mm_per_px, distance_mm=distance_mm, **kw)

    def replace(self, **kw) -> "SynthCamera":
        return replace(self, **kw)

    # ------------------------------------------------------------ matrices
    @property
    def principal(self) -> np.ndarray:
        if self.principal_px is None:
            return np.array([(self.width_px - 1) / 2.0, (self.height_px - 1) / 2.0])
        return np.asarray(self.principal_px, float)

    @property
    def K(self) -> np.ndarray:
        """Intrinsic matrix, (3, 3), px."""
        cx, cy = self.principal
        return np.array([[self.focal_px, 0, cx], [0, self.focal_px, cy], [0, 0, 1.0]])

    @property
    def R(self) -> np.ndarray:
        """World-to-camera rotation, (3, 3)."""
        return rotation_matrix(self.tilt_x_deg, self.tilt_y_deg, self.roll_deg)

    @property
    def center_mm(self) -> np.ndarray:
        """Centre of projection in the world frame, (3,), mm."""
        u0, v0 = self.look_at_mm
        look = np.array([u0, -v0, 0.0])
        return look + self.R.T @ np.array([0.0, 0.0, -self.distance_mm])

    @property
    def tvec(self) -> np.ndarray:
        """OpenCV translation ``t = -R C``, (3,), mm."""
        return -self.R @ self.center_mm

    @property
    def dist_coeffs(self) -> np.ndarray:
        """OpenCV distortion vector ``(k1, k2, p1, p2, k3)``."""
        return np.array([self.k1, self.k2, 0.0, 0.0, 0.0])

    def opencv(self) -> dict:
        """``K``, ``dist``, ``rvec``, ``tvec`` for ``cv2.projectPoints`` on world points."""
        import cv2

        rvec, _ = cv2.Rodrigues(self.R)
        return {"K": self.K, "dist": self.dist_coeffs, "rvec": rvec.ravel(), "tvec": self.tvec}

    def homography(self, h_mm: float = 0.0) -> np.ndarray:
        """Plane ``(u, v)`` mm at height ``h_mm`` -> *undistorted* pixels, (3, 3), H[2,2] = 1."""
        R, t = self.R, self.tvec
        H = self.K @ np.column_stack([R[:, 0], -R[:, 1], t - h_mm * R[:, 2]])
        return H / H[2, 2]

    # ------------------------------------------------------------ projection
    def _distort(self, xn: np.ndarray) -> np.ndarray:
        r2 = np.sum(xn * xn, axis=-1, keepdims=True)
        return xn * (1.0 + self.k1 * r2 + self.k2 * r2 * r2)

    def _undistort(self, xd: np.ndarray, iters: int = 8) -> np.ndarray:
        """Invert the radial model: Newton on the radius, (..., 2) normalised coords."""
        if self.k1 == 0.0 and self.k2 == 0.0:
            return xd
        rd = np.hypot(xd[..., 0], xd[..., 1])
        r = rd.copy()
        for _ in range(iters):
            r2 = r * r
            f = r * (1.0 + self.k1 * r2 + self.k2 * r2 * r2) - rd
            r = r - f / (1.0 + 3.0 * self.k1 * r2 + 5.0 * self.k2 * r2 * r2)
        scale = np.divide(r, rd, out=np.ones_like(rd), where=rd > 0)
        return xd * scale[..., None]

    def project(self, uv_mm, h_mm: float = 0.0) -> np.ndarray:
        """Paper-frame points at height ``h_mm`` in front of the paper -> pixels.

        Parameters
        ----------
        uv_mm : (..., 2) array_like, mm (paper frame)
        h_mm : float, mm towards the camera (0: on the paper)

        Returns
        -------
        (..., 2) ndarray, px (distorted, as in the image)
        """
        uv = np.asarray(uv_mm, float)
        X = np.stack([uv[..., 0], -uv[..., 1], np.full(uv.shape[:-1], -float(h_mm))], axis=-1)
        Xc = (X - self.center_mm) @ self.R.T
        if np.any(Xc[..., 2] <= 0):
            raise InputError("a point lies behind the camera")
        xn = self._distort(Xc[..., :2] / Xc[..., 2:3])
        return xn * self.focal_px + self.principal

    def unproject(self, px, h_mm: float = 0.0) -> np.ndarray:
        """Pixels -> paper-frame points on the plane at height ``h_mm``, (..., 2) mm."""
        p = np.asarray(px, float)
        xn = self._undistort((p - self.principal) / self.focal_px)
        ray_c = np.concatenate([xn, np.ones(xn.shape[:-1] + (1,))], axis=-1)
        ray_w = ray_c @ self.R          # R^T applied to row vectors
        C = self.center_mm
        lam = (-float(h_mm) - C[2]) / ray_w[..., 2]
        Xw = C + lam[..., None] * ray_w
        return np.stack([Xw[..., 0], -Xw[..., 1]], axis=-1)

    def apparent_on_paper(self, uv_mm, h_mm: float) -> np.ndarray:
        """Where a point at height ``h_mm`` appears on the paper (parallax), (..., 2) mm."""
        uv = np.asarray(uv_mm, float)
        C = self.center_mm
        X = np.stack([uv[..., 0], -uv[..., 1], np.full(uv.shape[:-1], -float(h_mm))], axis=-1)
        lam = (0.0 - C[2]) / (X[..., 2] - C[2])
        Xw = C + lam[..., None] * (X - C)
        return np.stack([Xw[..., 0], -Xw[..., 1]], axis=-1)

    def mm_per_px(self, uv_mm=None, h_mm: float = 0.0) -> float:
        """Local scale (sqrt of the area ratio) at a paper point, mm/px.

        ``uv_mm`` defaults to ``look_at_mm``; ``h_mm`` selects the plane.
        """
        uv = np.asarray(self.look_at_mm if uv_mm is None else uv_mm, float)
        e = 1e-3
        pts = np.array([uv, uv + [e, 0.0], uv + [0.0, e]])
        p = self.project(pts, h_mm)
        J = np.column_stack([p[1] - p[0], p[2] - p[0]]) / e
        return float(1.0 / np.sqrt(abs(np.linalg.det(J))))

    def parallax_factor(self, h_mm: float) -> float:
        """Apparent length scale of the plane at ``h_mm`` on the optical axis: D/(D-h)."""
        return self.distance_mm / (self.distance_mm - float(h_mm))

    def depth_for_parallax(self, factor: float) -> float:
        """Strip depth (mm in front of the paper) giving the scale ``factor`` >= 1."""
        if not factor >= 1.0:
            raise InputError(f"parallax factor must be >= 1 (strip in front of the paper), got {factor}")
        return self.distance_mm * (1.0 - 1.0 / factor)

    def to_dict(self) -> dict:
        cv = self.opencv()
        return {
            "image_size_px": [self.width_px, self.height_px],
            "focal_px": self.focal_px, "principal_px": self.principal.tolist(),
            "distance_mm": self.distance_mm, "look_at_paper_mm": list(self.look_at_mm),
            "tilt_x_deg": self.tilt_x_deg, "tilt_y_deg": self.tilt_y_deg,
            "roll_deg": self.roll_deg, "k1": self.k1, "k2": self.k2,
            "K": self.K.tolist(), "dist_coeffs": self.dist_coeffs.tolist(),
            "rvec": cv["rvec"].tolist(), "tvec_mm": cv["tvec"].tolist(),
            "homography_paper_mm_to_px": self.homography(0.0).tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict) -> "SynthCamera":
        return cls(width_px=int(d["image_size_px"][0]), height_px=int(d["image_size_px"][1]),
                   focal_px=d["focal_px"], distance_mm=d["distance_mm"],
                   look_at_mm=tuple(d["look_at_paper_mm"]), tilt_x_deg=d["tilt_x_deg"],
                   tilt_y_deg=d["tilt_y_deg"], roll_deg=d["roll_deg"], k1=d["k1"],
                   k2=d["k2"], principal_px=tuple(d["principal_px"]))
