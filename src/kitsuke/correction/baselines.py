"""Baselines beside the paper's corrector, through the same interface.

- ``NoCorrection``: the raw motion.
- ``HipClampCorrector``: fixed joint-angle limits at the hip, as games do:
  the thigh's flexion/extension and abduction/adduction in the body frame
  are clamped, everything below the hip turned rigidly with it.
- Per-frame projection into K_τ is ``PaperCorrector(profile, region="current")``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from kitsuke.core.lower_body import BELOW_HIP, HIP, KNEE, LowerBody, heading_frames
from kitsuke.correction.profile import ConstraintProfile
from kitsuke.correction.result import CorrectionResult, Corrector, FrameCorrection, checked_pose


class NoCorrection:
    """Leaves every pose as it is."""

    name = "none"

    def reset(self) -> None:
        """Nothing to forget: no state."""

    def step(self, positions_m: np.ndarray) -> FrameCorrection:
        """The pose (11, 3), metres, as it is (a copy); nothing needed."""
        return FrameCorrection(checked_pose(positions_m).copy(), np.zeros((4, 3)), False, np.zeros(2, dtype=bool))

    def correct(self, lower: LowerBody) -> CorrectionResult:
        """The clip's positions (F, 11, 3), metres, as they are (a copy); no frame needed."""
        f = lower.n_frames
        return CorrectionResult(
            self.name,
            lower.positions_m.copy(),
            np.zeros((f, 4, 3)),
            np.zeros(f, dtype=bool),
            np.zeros((f, 2), dtype=bool),
        )


class HipClampCorrector:
    """Clamp each thigh's direction to fixed angle limits in the body frame.

    Angles (radians) are those of the hip->knee direction from straight down:
    flexion toward forward, abduction toward the leg's own side.

    Parameters
    ----------
    flexion_max_rad, extension_max_rad, abduction_max_rad, adduction_max_rad
        The limits; defaults 30°, 10°, 15°, 10°.
    """

    name = "clamp"

    def __init__(
        self,
        flexion_max_rad: float = math.radians(30.0),
        extension_max_rad: float = math.radians(10.0),
        abduction_max_rad: float = math.radians(15.0),
        adduction_max_rad: float = math.radians(10.0),
    ) -> None:
        for v in (flexion_max_rad, extension_max_rad, abduction_max_rad, adduction_max_rad):
            if not 0.0 <= v < math.pi / 2:
                raise ValueError("hip limits must lie in [0, 90°)")
        self.limits = (flexion_max_rad, extension_max_rad, abduction_max_rad, adduction_max_rad)

    def reset(self) -> None:
        """Nothing to forget: each pose is clamped on its own."""

    def step(self, positions_m: np.ndarray) -> FrameCorrection:
        """One pose (11, 3), metres, clamped (``correct`` on one frame)."""
        res = self.correct(LowerBody(checked_pose(positions_m)[None], np.ones(11, dtype=bool), 1.0))
        return FrameCorrection(res.positions_m[0], res.rotvec_rad[0], bool(res.needed[0]), res.unreachable[0])

    def correct(self, lower: LowerBody) -> CorrectionResult:
        """Each frame's thighs (F, 11, 3 positions, metres) clamped to the limits, the shank
        and foot turned rigidly with them; frames within the limits copied."""
        flex_max, ext_max, abd_max, add_max = self.limits
        pos = lower.positions_m.copy()
        f = pos.shape[0]
        lat, fwd = heading_frames(pos)
        up = np.array([0.0, 1.0, 0.0])
        rotvec = np.zeros((f, 4, 3))
        needed = np.zeros(f, dtype=bool)
        for row, side in enumerate("lr"):
            out_dir = lat if side == "l" else -lat
            hip = pos[:, HIP[side]]
            u = pos[:, KNEE[side]] - hip
            down = -u[:, 1]
            flex = np.arctan2(np.einsum("fi,fi->f", u, fwd), down)
            abd = np.arctan2(np.einsum("fi,fi->f", u, out_dir), down)
            flex_c = np.clip(flex, -ext_max, flex_max)
            abd_c = np.clip(abd, -add_max, abd_max)
            hit = (flex_c != flex) | (abd_c != abd)
            if not hit.any():
                continue
            v = -up + np.tan(flex_c)[:, None] * fwd + np.tan(abd_c)[:, None] * out_dir
            v /= np.linalg.norm(v, axis=1, keepdims=True)
            # each frame's shortest arc from the thigh to its clamped direction, by hand: scipy's
            # Rotation.align_vectors fits one rotation to all the pairs, not one a frame
            un = u / np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-15)  # a knee at its hip: 0, not 0/0
            axis = np.cross(un, v)
            s = np.linalg.norm(axis, axis=1)
            ang = np.arctan2(s, np.einsum("fi,fi->f", un, v))
            hit &= s > 1e-15
            rv = np.where(hit[:, None], axis / np.maximum(s, 1e-15)[:, None] * ang[:, None], 0.0)
            rot = Rotation.from_rotvec(rv)
            for slot in BELOW_HIP[side]:
                pos[hit, slot] = hip[hit] + rot[hit].apply(pos[hit, slot] - hip[hit])
            rotvec[:, row] = rv
            needed |= hit
        return CorrectionResult(self.name, pos, rotvec, needed, np.zeros((f, 2), dtype=bool))


def make_corrector(method: str, profile: ConstraintProfile) -> Corrector:
    """Corrector by CLI name: ``paper``, ``paper-no-reach``, ``paper-literal``, ``per-frame``, ``clamp``, ``none``."""
    from kitsuke.correction.paper import PaperCorrector

    if method == "paper":
        return PaperCorrector(profile)
    if method == "paper-no-reach":
        return PaperCorrector(profile, reach=False)
    if method == "paper-literal":
        return PaperCorrector(profile, own_region=False, sticky_target=False)
    if method == "per-frame":
        return PaperCorrector(profile, region="current")
    if method == "clamp":
        return HipClampCorrector()
    if method == "none":
        return NoCorrection()
    raise ValueError(f"unknown method {method!r} ({', '.join(METHODS)})")


METHODS = ("paper", "paper-no-reach", "paper-literal", "per-frame", "clamp", "none")
