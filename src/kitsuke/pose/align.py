"""The camera and kitsuke's world: where the skeleton stands so that it matches the image.

MediaPipe's metric landmarks have the camera's axes (x right, y down, z
forward) and their origin at the hips. Two things place them:

* per frame, the translation ``t`` that carries them into the camera frame so
  that their projection matches the 2-D landmarks: linear least squares
  (each landmark gives two equations linear in ``t``), weighted by visibility;
* once, from standing frames, the rig: how the camera is tilted (the legs of
  a standing person are vertical) and how high it is (the soles are on the
  floor). The world is the levelled camera frame turned to Y up
  (X right, Y up, Z towards the camera: right-handed), with the floor at Y = 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from kitsuke.render.camera import Camera, Intrinsics

# Levelled camera frame (x right, y down, z forward) -> world (X right, Y up, Z back to the camera).
_TO_WORLD = Rotation.from_rotvec([np.pi, 0.0, 0.0])
MAX_TILT_RAD = np.radians(35.0)
SOLE_ABOVE_FLOOR_M = 0.02  # MediaPipe's heel and toe landmarks sit this far above the ground


def solve_translation_m(
    points_m: np.ndarray, image_px: np.ndarray, intrinsics: Intrinsics, weights: np.ndarray | None = None,
) -> np.ndarray:
    """The translation ``t`` (3,) that best projects ``points_m + t`` onto ``image_px``.

    Parameters
    ----------
    points_m
        (N, 3) points in the camera's axes, metres, N >= 2.
    image_px
        (N, 2) their pixels (u right, v down).
    intrinsics
        The camera.
    weights
        (N,) non-negative weights (visibility); equal if None.

    Returns
    -------
    (3,) metres; the points end up in front of the camera.

    Raises
    ------
    ValueError
        Fewer than two usable points, or a solution behind the camera.
    """
    p = np.asarray(points_m, dtype=float)
    uv = np.asarray(image_px, dtype=float)
    w = np.ones(len(p)) if weights is None else np.asarray(weights, dtype=float)
    ok = np.isfinite(p).all(1) & np.isfinite(uv).all(1) & (w > 0)
    if ok.sum() < 2:
        raise ValueError(f"need at least two visible landmarks to place the body, got {int(ok.sum())}")
    p, uv, w = p[ok], uv[ok], np.sqrt(w[ok])
    k = intrinsics
    du, dv = uv[:, 0] - k.cx_px, uv[:, 1] - k.cy_px
    n = len(p)
    a = np.zeros((2 * n, 3))
    b = np.empty(2 * n)
    # fx (x + tx) = du (z + tz)  and  fy (y + ty) = dv (z + tz), both linear in t.
    a[:n, 0], a[:n, 2], b[:n] = k.fx_px, -du, du * p[:, 2] - k.fx_px * p[:, 0]
    a[n:, 1], a[n:, 2], b[n:] = k.fy_px, -dv, dv * p[:, 2] - k.fy_px * p[:, 1]
    ww = np.concatenate([w, w])
    t, *_ = np.linalg.lstsq(a * ww[:, None], b * ww, rcond=None)
    if np.min(p[:, 2] + t[2]) <= 0.05:
        raise ValueError("the fitted body lies behind the camera")
    return t


@dataclass(frozen=True, eq=False)
class CameraRig:
    """The camera in kitsuke's world.

    ``x_world = _TO_WORLD · level · x_cam + (0, height_m, 0)``.

    Attributes
    ----------
    intrinsics
        Pixels.
    level
        Camera frame -> levelled camera frame (undoes the camera's tilt).
    height_m
        The camera's height above the floor, metres.
    """

    intrinsics: Intrinsics
    level: Rotation = field(default_factory=Rotation.identity)
    height_m: float = 1.0

    @classmethod
    def calibrate(
        cls, intrinsics: Intrinsics, joints_cam_m: np.ndarray, soles_cam_m: np.ndarray, standing: bool = True,
    ) -> CameraRig:
        """The rig from a few frames of a person standing in view.

        Parameters
        ----------
        intrinsics
            Pixels.
        joints_cam_m
            (F, 2, 3) per frame the ankles' midpoint and the neck, camera frame, metres.
        soles_cam_m
            (F, 4, 3) per frame heels and toes, camera frame, metres.
        standing
            Take the ankle-to-neck direction as vertical (tilt, up to 35°);
            otherwise assume a level camera (a single photo of someone moving).
        """
        j = np.asarray(joints_cam_m, dtype=float)
        level = Rotation.identity()
        if standing:
            up = np.mean(j[:, 1] - j[:, 0], axis=0)
            up /= np.linalg.norm(up)
            rot, _ = Rotation.align_vectors([[0.0, -1.0, 0.0]], [up])
            if rot.magnitude() <= MAX_TILT_RAD:
                level = rot
        soles = level.apply(np.asarray(soles_cam_m, dtype=float).reshape(-1, 3)).reshape(-1, 4, 3)
        lowest = np.median(soles[:, :, 1].max(axis=1))  # y down: the largest y is the lowest
        return cls(intrinsics, level, float(lowest + SOLE_ABOVE_FLOOR_M))

    def to_world(self, points_cam_m: np.ndarray) -> np.ndarray:
        """(..., 3) camera-frame points -> kitsuke world (metres, Y up, floor Y = 0)."""
        p = np.asarray(points_cam_m, dtype=float)
        out = (_TO_WORLD * self.level).apply(p.reshape(-1, 3)).reshape(p.shape)
        out[..., 1] += self.height_m
        return out

    def camera(self, near_m: float = 0.05, far_m: float = 50.0) -> Camera:
        """The render camera that sees the world as this camera saw the frame."""
        rot = (_TO_WORLD * self.level).inv()
        return Camera(self.intrinsics, rot, -rot.apply([0.0, self.height_m, 0.0]), near_m, far_m)
