"""Dress a whole clip: a BodyPose (raw or corrected) through the simulation.

Shared by ``kitsuke simulate``, the benchmark and the tests. Frames are
resampled to the solver's 30 fps (every k-th source frame).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Unpack

import numpy as np
from tqdm import tqdm

from kitsuke.cloth.garment import Garment
from kitsuke.cloth.mesh import MeshResolution
from kitsuke.cloth.simulation import SOLVER_FPS, ClothSimulation, FrameDiagnostics, SolverSettings
from kitsuke.core.body_pose import BodyPose, body_pose_from_motion
from kitsuke.core.lower_body import LowerBody, lower_body_from_motion
from kitsuke.core.mapping import LowerBodyMapping
from kitsuke.core.motion import Motion
from kitsuke.correction.profile import ConstraintProfile
from kitsuke.correction.result import CorrectionResult


@dataclass
class ClothRun:
    """A simulated clip.

    Attributes
    ----------
    frames
        (F,) source frame index of each simulated frame.
    positions_m
        (F, N, 3) float32 garment vertices per frame, metres.
    diagnostics
        One ``FrameDiagnostics`` per frame.
    step_ms
        (F,) wall time of each step, milliseconds.
    sim
        The simulation, at its last frame.
    """

    frames: np.ndarray
    positions_m: np.ndarray
    diagnostics: list[FrameDiagnostics]
    step_ms: np.ndarray
    sim: ClothSimulation

    def summary(self) -> dict:
        """Per-clip figures: worst strain, worst leg outside, resets and re-dressings, timing."""
        d = self.diagnostics
        out = np.array([x.leg_outside_m for x in d])
        strain = np.array([x.max_strain for x in d])
        return {
            "frames": len(d),
            "max_strain": float(strain.max()) if len(d) else 0.0,
            "max_strain_frame": int(strain.argmax()) if len(d) else None,  # a simulated-frame index
            "frames_over_strain_limit": int(sum(x.max_strain > x.strain_limit for x in d)),
            "sleeve_strain": float(max((x.sleeve_strain for x in d), default=0.0)),
            "strain_limit": d[0].strain_limit if d else None,
            "max_leg_outside_m": float(out.max()) if len(d) else 0.0,
            "max_leg_outside_frame": int(out.argmax()) if len(d) else None,  # a simulated-frame index
            "frames_outside_5mm": int((out > 0.005).sum()),
            "resets": int(sum(x.reset for x in d)),
            "redresses": int(sum(x.redressed for x in d)),
            "unstable_frames": int(sum(not x.stable for x in d)),
            "ms_per_frame_median": float(np.median(self.step_ms)) if len(d) else 0.0,
        }


def corrected_pose(
    motion: Motion, mapping: LowerBodyMapping, method: str | None, profile: ConstraintProfile | None = None
) -> BodyPose:
    """The motion's BodyPose, with its lower body corrected by ``method`` (None: raw), raised
    where the corrected feet would go under the floor (``correction.floor.floor_lift_m``)."""
    if not method:
        return body_pose_from_motion(motion, lower_body_from_motion(motion, mapping), mapping)
    return corrected_run(motion, mapping, method, profile)[0]


def corrected_run(
    motion: Motion, mapping: LowerBodyMapping, method: str, profile: ConstraintProfile | None = None
) -> tuple[BodyPose, CorrectionResult]:
    """``corrected_pose`` and the correction it came from (for its per-frame ``needed``):
    the clip corrected once. ``profile`` None: the shipped default."""
    from kitsuke.correction.baselines import make_corrector
    from kitsuke.correction.profile import load_profile

    lower = lower_body_from_motion(motion, mapping)
    result = make_corrector(method, profile or load_profile()).correct(lower)
    return lifted_pose(motion, lower, result.positions_m, mapping), result


def lifted_pose(
    motion: Motion, raw: LowerBody, corrected_positions_m: np.ndarray, mapping: LowerBodyMapping | None = None,
) -> BodyPose:
    """The BodyPose of ``motion`` with the corrected lower body, the whole body raised by the
    floor lift (metres, per frame), so that its ankles stay above the floor the raw ankles stood on;
    with the pelvis's up given ``mapping`` (``body_pose_from_motion``). The feet are not turned
    toe up as in the written BVH (``correction.floor.floor_fix``): dressed on the turned feet,
    the cloth read further out (docs/NOTEBOOK.md, "The feet turned toe up")."""
    from kitsuke.correction.floor import floor_lift_m, raised

    lift = floor_lift_m(raw.positions_m, corrected_positions_m, raw.frame_time_s)
    pose = body_pose_from_motion(motion, LowerBody(corrected_positions_m, raw.present, raw.frame_time_s), mapping)
    if not lift.any():
        return pose
    return replace(pose, keypoints_m=raised(pose.keypoints_m, lift))


def stride_for(frame_time_s: float) -> int:
    """Every how many source frames of ``frame_time_s`` seconds to take for a rate nearest
    ``SOLVER_FPS`` (30 fps): 120 fps -> 4; 75 fps -> 3 (25 fps), not 2 (37.5 fps)."""
    per = 1.0 / (frame_time_s * SOLVER_FPS)  # source frames per solver frame, not an integer
    lo = max(1, math.floor(per))
    return min((lo, lo + 1), key=lambda k: abs(1.0 / (frame_time_s * k) - SOLVER_FPS))


def solver_stride(pose: BodyPose) -> int:
    """Every how many source frames ``simulate_pose`` steps (``stride_for``: the rate nearest 30 fps)."""
    return stride_for(pose.frame_time_s)


def solver_frames(pose: BodyPose, max_frames: int | None = None) -> np.ndarray:
    """(N,) int indices of the source frames ``simulate_pose`` steps through, one each 1/30 s, at
    most ``max_frames`` of them (0: none; a negative count is refused rather than read from the
    end, as a slice would)."""
    if max_frames is not None and max_frames < 0:
        raise ValueError(f"max_frames must be 0 or more, got {max_frames}")
    frames = np.arange(0, pose.n_frames, solver_stride(pose))
    return frames if max_frames is None else frames[:max_frames]


def simulate_pose(
    garment: Garment,
    pose: BodyPose,
    body: str = "M",
    settings: SolverSettings | None = None,
    max_frames: int | None = None,
    progress: bool = False,
    keep_positions: bool = True,
    tailor: bool = False,
    **mesh_options: Unpack[MeshResolution],
) -> ClothRun:
    """Simulate ``garment`` on ``pose`` at 30 fps; every frame's vertices and diagnostics.

    ``tailor`` cuts the garment to the body's height first (``ClothSimulation.build``);
    ``mesh_options``, the mesh's resolution (``MeshResolution``).
    """
    frames = solver_frames(pose, max_frames)
    stride = solver_stride(pose)
    sim = ClothSimulation.build(garment, pose, body=body, settings=settings or SolverSettings(), tailor=tailor,
                                **mesh_options)
    dt = pose.frame_time_s * stride
    positions = np.empty((len(frames) if keep_positions else 0, sim.mesh.n_vertices, 3), dtype=np.float32)
    diags, times = [], np.empty(len(frames))
    bar = tqdm(frames, desc="kitsuke simulate", unit="frame", disable=None if progress else True, leave=False)
    for i, f in enumerate(bar):
        t0 = time.perf_counter()
        diags.append(sim.step_frame(pose, f, dt))
        times[i] = (time.perf_counter() - t0) * 1000.0
        if keep_positions:
            positions[i] = sim.positions_m
    return ClothRun(frames, positions, diags, times, sim)
