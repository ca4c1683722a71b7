"""MediaPipe Pose (0.10.21, legacy ``mp.solutions.pose``, model_complexity=1) on RGB frames.

The only configuration whose model ships inside the wheel: newer releases
ship no model, and complexity 0 and 2 download theirs at run time (offline,
they fail). Nothing here reaches the network.

MediaPipe's 33 landmarks come twice: in the image (x, y normalised to the
width and height, row 0 at the top) and in metres ("world", origin at the
hips' midpoint, axes of the camera: x right, y down, z away from the
camera). :class:`PoseObservation` keeps both, in pixels and in metres with
the camera's axes (OpenCV's: x right, y down, z forward); turning them into
kitsuke's world (Y up) is ``align.py``'s work.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Self

import numpy as np

# MediaPipe's landmark indices for the joints kitsuke uses ("left" is the person's left).
LM = {
    "nose": 0,
    "shoulder_l": 11, "shoulder_r": 12, "elbow_l": 13, "elbow_r": 14, "wrist_l": 15, "wrist_r": 16,
    "pinky_l": 17, "pinky_r": 18, "index_l": 19, "index_r": 20, "thumb_l": 21, "thumb_r": 22,
    "hip_l": 23, "hip_r": 24, "knee_l": 25, "knee_r": 26, "ankle_l": 27, "ankle_r": 28,
    "heel_l": 29, "heel_r": 30, "toe_l": 31, "toe_r": 32,
}
N_LANDMARKS = 33
LEG_LANDMARKS = tuple(LM[f"{j}_{s}"] for s in "lr" for j in ("hip", "knee", "ankle", "heel", "toe"))
HAND_LANDMARKS = {s: tuple(LM[f"{j}_{s}"] for j in ("wrist", "pinky", "index", "thumb")) for s in "lr"}  # per side


@dataclass(frozen=True)
class PoseObservation:
    """One person's landmarks in one frame.

    Attributes
    ----------
    image_px
        (33, 2) landmark pixels (u right, v down; pixel (0, 0)'s centre at 0).
    camera_m
        (33, 3) landmarks in metres relative to the hips' midpoint, with the
        camera's axes (x right, y down, z forward).
    visibility
        (33,) MediaPipe's visibility in [0, 1].
    person_prob
        (H, W) float32 segmentation, 1 where the person is; None if not asked for.
    size_px
        (W, H) of the image.
    """

    image_px: np.ndarray
    camera_m: np.ndarray
    visibility: np.ndarray
    person_prob: np.ndarray | None
    size_px: tuple[int, int]

    def __post_init__(self) -> None:
        for name, shape in (("image_px", (N_LANDMARKS, 2)), ("camera_m", (N_LANDMARKS, 3)),
                            ("visibility", (N_LANDMARKS,))):
            if getattr(self, name).shape != shape:
                raise ValueError(f"{name} must be {shape}, got {getattr(self, name).shape}")


QUIET_FRAMES = 3  # frames with a person: tracking mode starts its landmark model on the second or third
# ... but no more calls than this: stderr is the whole process's, and a camera facing an empty room
# kept it closed to every thread (the progress bar, the mirror's own lines) until someone came
QUIET_CALLS = 30


@contextlib.contextmanager
def _quiet_native_stderr() -> Iterator[None]:
    """Silence the native (C++) stderr while MediaPipe starts its graph.

    MediaPipe's absl logging prints start-up warnings (TensorFlow Lite's
    feedback tensors, the ROI projection) to file descriptor 2 whatever
    ``GLOG_minloglevel`` says; kitsuke's own messages should stand alone.
    """
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # no real stderr (captured): nothing to hide
        yield
        return
    sys.stderr.flush()
    _flush_c_stdio()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        _flush_c_stdio()  # what the C side buffered meanwhile goes to /dev/null, not out at exit
        os.dup2(saved, fd)
        os.close(saved)


def _flush_c_stdio() -> None:
    """fflush(NULL): the C library's buffered streams written out now. TensorFlow Lite's
    "Created TensorFlow Lite XNNPACK delegate" sat in stdio's buffer and reached the terminal
    at exit, after the descriptor had been put back."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).fflush(None)


class PoseEstimator:
    """MediaPipe Pose over a stream of frames (tracking) or single images.

    Parameters
    ----------
    static_image
        Detect afresh in every image (photos) instead of tracking (video).
    segmentation
        Also return the person mask (``PoseObservation.person_prob``).
    min_detection_confidence, min_tracking_confidence
        MediaPipe's thresholds.
    """

    def __init__(
        self, static_image: bool = False, segmentation: bool = True,
        min_detection_confidence: float = 0.5, min_tracking_confidence: float = 0.5,
    ) -> None:
        with _quiet_native_stderr():
            import mediapipe as mp

            self._pose = mp.solutions.pose.Pose(
                static_image_mode=static_image, model_complexity=1, smooth_landmarks=True,
                enable_segmentation=segmentation, smooth_segmentation=not static_image,
                min_detection_confidence=min_detection_confidence,
                min_tracking_confidence=min_tracking_confidence,
            )
            # The graph's threads build their TensorFlow Lite interpreters after the constructor
            # returns and log it ("Created TensorFlow Lite XNNPACK delegate"); one empty frame
            # waits for them while stderr is still quiet (strace: the line came 0.1 s after).
            self._pose.process(np.zeros((64, 64, 3), np.uint8))
        self._segmentation = segmentation
        self._quiet_left = QUIET_FRAMES
        self._quiet_calls_left = QUIET_CALLS

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Free MediaPipe's graph."""
        if self._pose is not None:
            self._pose.close()
            self._pose = None

    def estimate(self, image: np.ndarray) -> PoseObservation | None:
        """Landmarks of the person in ``image`` (H, W, 3) uint8 RGB; None when nobody is found."""
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise ValueError(f"image must be (H, W, 3) uint8 RGB, got {image.shape} {image.dtype}")
        if self._pose is None:
            raise RuntimeError("PoseEstimator is closed")
        if self._quiet_left <= 0 or self._quiet_calls_left <= 0:
            result = self._pose.process(np.ascontiguousarray(image))
        else:  # the graph's calculators start (and log) over the first images
            with _quiet_native_stderr():
                result = self._pose.process(np.ascontiguousarray(image))
            self._quiet_left -= result.pose_landmarks is not None  # the landmark model starts on a person
            self._quiet_calls_left -= 1
        if result.pose_landmarks is None or result.pose_world_landmarks is None:
            return None
        h, w = image.shape[:2]
        norm = np.array([(p.x, p.y, p.visibility) for p in result.pose_landmarks.landmark])
        world = np.array([(p.x, p.y, p.z) for p in result.pose_world_landmarks.landmark])
        image_px = norm[:, :2] * np.array([w, h]) - 0.5
        mask = None
        if self._segmentation and result.segmentation_mask is not None:
            mask = np.asarray(result.segmentation_mask, dtype=np.float32)
        return PoseObservation(image_px, world, np.clip(norm[:, 2], 0.0, 1.0), mask, (w, h))
