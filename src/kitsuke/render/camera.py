"""Pinhole camera: intrinsics in pixels, a world-to-camera pose, OpenGL matrices.

World: metres, Y up, right-handed, floor X-Z. The camera frame is the one a
webcam calibration gives (OpenCV's): x right, y down, z forward along the
optical axis, so a fitted webcam drops in unchanged. A point's pixel is
``u = fx x/z + cx``, ``v = fy y/z + cy`` with pixel (0, 0)'s centre at (0, 0)
and row 0 at the top of the image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

# OpenCV camera frame (y down, z forward) -> OpenGL eye frame (y up, z backward).
_CV_TO_GL = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics, all in pixels.

    Attributes
    ----------
    fx_px, fy_px
        Focal lengths.
    cx_px, cy_px
        Principal point; pixel (0, 0)'s centre is at (0, 0).
    width_px, height_px
        Image size.
    """

    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    width_px: int
    height_px: int

    @classmethod
    def from_fov(cls, width_px: int, height_px: int, fov_y_rad: float) -> Intrinsics:
        """Square pixels, principal point at the image centre, vertical field of view (0 to π)."""
        if not 0.0 < fov_y_rad < math.pi:
            raise ValueError(f"fov_y_rad must be in (0, pi), got {fov_y_rad}")
        f = 0.5 * height_px / np.tan(0.5 * fov_y_rad)
        return cls(f, f, (width_px - 1) / 2, (height_px - 1) / 2, width_px, height_px)

    @property
    def matrix(self) -> np.ndarray:
        """(3, 3) K, pixels."""
        return np.array(
            [[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]]
        )


@dataclass(frozen=True, eq=False)
class Camera:
    """A pinhole camera: intrinsics and a world-to-camera pose.

    ``x_cam = rotation.apply(x_world) + translation_m``, camera frame x right,
    y down, z forward.

    Attributes
    ----------
    intrinsics
        Pixels.
    rotation
        World to camera (scipy ``Rotation``).
    translation_m
        (3,) world origin in the camera frame, metres.
    near_m, far_m
        Clip distances along the optical axis, metres.
    """

    intrinsics: Intrinsics
    rotation: Rotation = field(default_factory=Rotation.identity)
    translation_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    near_m: float = 0.05
    far_m: float = 50.0

    def __post_init__(self) -> None:
        t = np.asarray(self.translation_m, dtype=float).reshape(3)
        object.__setattr__(self, "translation_m", t)
        if not 0 < self.near_m < self.far_m:
            raise ValueError(f"need 0 < near_m < far_m, got {self.near_m}, {self.far_m}")

    @classmethod
    def look_at(
        cls,
        intrinsics: Intrinsics,
        eye_m: np.ndarray,
        target_m: np.ndarray,
        up: np.ndarray | tuple[float, float, float] = (0.0, 1.0, 0.0),
        near_m: float = 0.05,
        far_m: float = 50.0,
    ) -> Camera:
        """A camera at ``eye_m`` looking at ``target_m``, ``up`` towards the image top.

        Parameters
        ----------
        eye_m, target_m
            (3,) world points, metres.
        up
            (3,) world direction that appears upwards; not parallel to the view.
        """
        eye = np.asarray(eye_m, dtype=float)
        forward = np.asarray(target_m, dtype=float) - eye
        if not np.linalg.norm(forward) > 0.0:
            raise ValueError(f"eye and target must differ, got {eye_m} for both")
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, np.asarray(up, dtype=float))
        norm = np.linalg.norm(right)
        if norm < 1e-9:
            raise ValueError("look_at: up is parallel to the viewing direction")
        right /= norm
        down = np.cross(forward, right)
        r = np.stack([right, down, forward])  # rows: camera axes in world coordinates
        return cls(intrinsics, Rotation.from_matrix(r), -r @ eye, near_m, far_m)

    @property
    def width_px(self) -> int:
        """Image width, pixels (the intrinsics')."""
        return self.intrinsics.width_px

    @property
    def height_px(self) -> int:
        """Image height, pixels (the intrinsics')."""
        return self.intrinsics.height_px

    @property
    def centre_m(self) -> np.ndarray:
        """(3,) the camera's position in the world, metres."""
        return -self.rotation.inv().apply(self.translation_m)

    def to_camera(self, points_m: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 3) camera-frame points (x right, y down, z forward), m."""
        return self.rotation.apply(np.asarray(points_m, dtype=float).reshape(-1, 3)) + (
            self.translation_m
        )

    def depth_m(self, points_m: np.ndarray) -> np.ndarray:
        """(N,) distance along the optical axis (camera z), metres."""
        return self.to_camera(points_m)[:, 2]

    def project(self, points_m: np.ndarray) -> np.ndarray:
        """(N, 3) world points, metres -> (N, 2) pixels (u right, v down); NaN behind the camera."""
        p = self.to_camera(points_m)
        z = p[:, 2]
        k = self.intrinsics
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = np.stack([k.fx_px * p[:, 0] / z + k.cx_px, k.fy_px * p[:, 1] / z + k.cy_px], 1)
        uv[z <= 0] = np.nan
        return uv

    def view_matrix(self) -> np.ndarray:
        """(4, 4) world -> OpenGL eye frame (x right, y up, looking down -z), float64."""
        m = np.eye(4)
        m[:3, :3] = _CV_TO_GL @ self.rotation.as_matrix()
        m[:3, 3] = _CV_TO_GL @ self.translation_m
        return m

    def projection_matrix(self) -> np.ndarray:
        """(4, 4) OpenGL projection from the intrinsics, float64.

        Maps pixel centres as :meth:`project` does once the rendered image is
        flipped to row 0 = top: ``x_ndc = 2 (u + 0.5) / W - 1``,
        ``y_ndc = 1 - 2 (v + 0.5) / H``; depth to [-1, 1] over [near, far].
        """
        k = self.intrinsics
        w, h, n, f = k.width_px, k.height_px, self.near_m, self.far_m
        p = np.zeros((4, 4))
        p[0, 0] = 2 * k.fx_px / w
        p[0, 2] = 1 - 2 * (k.cx_px + 0.5) / w
        p[1, 1] = 2 * k.fy_px / h
        p[1, 2] = 2 * (k.cy_px + 0.5) / h - 1
        p[2, 2] = -(f + n) / (f - n)
        p[2, 3] = -2 * f * n / (f - n)
        p[3, 2] = -1.0
        return p

    def linearise_depth(self, depth_buffer: np.ndarray) -> np.ndarray:
        """Window depth in [0, 1] -> distance along the optical axis, metres (inf at 1).

        Parameters
        ----------
        depth_buffer
            (H, W) float depth as OpenGL stores it with :meth:`projection_matrix`.
        """
        n, f = self.near_m, self.far_m
        d = np.asarray(depth_buffer, dtype=np.float64)
        z_ndc = 2.0 * d - 1.0
        with np.errstate(divide="ignore"):
            z = 2.0 * f * n / (f + n - z_ndc * (f - n))
        z[d >= 1.0] = np.inf
        return z.astype(np.float32)
