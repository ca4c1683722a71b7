"""One frame of try-on: landmarks -> skeleton -> correction -> cloth -> render -> erase -> composite.

:class:`TryOn` dresses a frame in two halves, so that they can run on
two threads after the pose estimator's (``threads.run_stages``):

* :meth:`TryOn.step`: filter, skeleton, camera placement, correction,
  cloth. It keeps the state that lives across frames: the landmark filter,
  the calibration (bone lengths and the camera rig, from the first frames
  with the whole body in view), the corrector's previous frame, the cloth.
* :meth:`TryOn.draw`: render, erase, composite; it keeps the renderer and
  the background plate, and must run on the thread that owns the OpenGL
  context.

:meth:`TryOn.process` is both in turn. Settings changed from another
thread (garment, correction on/off, calibrate again) take a lock that
``step`` holds while it works.

After the paper's correction (§3.2) the knees bend where a corrected foot
would go under the floor (``correction/floor.py``).

Calibration: the first ``calibration_frames`` frames with both legs visible
(half a second) fix the bone lengths, the camera's tilt and height; until
then the frame passes through unchanged with a note. A cut to another scene
(the background plate sees its background unlike what it learnt: another
person, or the camera moved, whose rig the calibration measured) calibrates
again on the frames after it. A single photo
(``static=True``) calibrates on itself (the camera's tilt only when both
knees are straight, else a level camera), and walks
the cloth from a standing pose into the photo's (corrected) pose.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Self

import cv2
import numpy as np

from kitsuke.cloth.garment import Garment, load_garment
from kitsuke.cloth.simulation import SOLVER_FRAME_S, ClothSimulation
from kitsuke.core.body_pose import KP, BodyPose, legs_straightened
from kitsuke.correction.baselines import make_corrector
from kitsuke.correction.floor import keep_feet_above_floor
from kitsuke.correction.profile import ConstraintProfile, profile_for
from kitsuke.errors import KitsukeInputError
from kitsuke.pose.align import CameraRig, solve_translation_m
from kitsuke.pose.filter import LandmarkSmoother
from kitsuke.pose.fit import BONES, J, SkeletonFit, body_keypoints, lower_body_row
from kitsuke.pose.mediapipe_pose import HAND_LANDMARKS, LEG_LANDMARKS, LM, PoseObservation
from kitsuke.render.camera import Intrinsics
from kitsuke.render.clip import label
from kitsuke.render.composite import composite_over
from kitsuke.render.erase import BackgroundPlate, erase
from kitsuke.render.renderer import Renderer
from kitsuke.render.scene import Look, body_layers, kimono_layers, skeleton_layer

if TYPE_CHECKING:
    import moderngl

# Joints placed by their own landmark (the rest are derived): used to place the body.
_PLACED = [n for n in LM if n in J]
_PLACED_J = np.array([J[n] for n in _PLACED])
_PLACED_LM = np.array([LM[n] for n in _PLACED])
DEBUG_SKELETON_KEY = "skeletons: red raw, green corrected"  # at the foot of a debug frame
AVATAR_LAYERS = ("legs", "tabi", "zori")  # the real head and hands are in the video
HAND_RADIUS_M = 0.10
# MediaPipe's visibility every leg landmark needs to calibrate a stream on a frame, and a
# photo's knees and ankles to be dressed: the shared photos' knees and ankles read 0.72-0.99,
# a photo cut off at the waist 0.33-0.78 (its heels and toes, 0.43-0.55 even with the feet
# just at the edge, are not asked for).
MIN_LEG_VISIBILITY = 0.5
_KNEES_ANKLES = [LM[f"{j}_{s}"] for s in "lr" for j in ("knee", "ankle")]
# nobody in view this many frames in a row: the frame is background (3, 0.1 s, took in a person
# MediaPipe lost for a moment, who was then pasted back over their own erased legs)
NO_PERSON_FRAMES = 10
RAMP_FRAMES = 12  # a photo: frames from standing into its pose
PLATE_EVERY = 3  # learn the background from every third frame with a person (1.9 ms an update)


@dataclass
class TryOnFrame:
    """What one frame of try-on produced.

    Attributes
    ----------
    image
        (H, W, 3) uint8 the composited frame (mirrored when asked).
    status
        ``"dressed"``, ``"calibrating"``, ``"no person"``, ``"legs not in view"`` (a photo
        whose knees or ankles MediaPipe does not see), ``"not upright"`` (upside down or on their
        side in the picture: ``turned_in_picture``) or ``"error: ..."``.
    needed
        The correction changed this frame's legs.
    raw_keypoints_m, keypoints_m
        (17, 3) the user's and the corrected pose, world metres; None unless dressed.
    masks
        (H, W) bool, unmirrored: ``drawn`` (the render); with ``keep_masks``
        also ``erased`` (raw body replaced by background) and layer name ->
        visible pixels.
    leg_outside_m
        The cloth's diagnostic: deepest leg point outside the kimono, metres
        (measured for photos, with ``keep_masks`` or ``debug``; NaN otherwise,
        and on a frame nobody is dressed in).
    legs_outside_m
        The same per leg (left, right), metres; photos only (NaN in a stream).
    timings_ms
        Stage -> milliseconds for this frame.
    uncorrected_legs_outside_m
        ``legs_outside_m`` of the uncorrected kimono beside it, metres: a photo dressed
        with ``compare`` (``Dresser`` fills it in); NaN otherwise.
    """

    image: np.ndarray
    status: str
    needed: bool = False
    raw_keypoints_m: np.ndarray | None = None
    keypoints_m: np.ndarray | None = None
    masks: dict[str, np.ndarray] = field(default_factory=dict)
    leg_outside_m: float = float("nan")
    legs_outside_m: tuple[float, float] = (float("nan"), float("nan"))
    timings_ms: dict[str, float] = field(default_factory=dict)
    uncorrected_legs_outside_m: tuple[float, float] = (float("nan"), float("nan"))


@dataclass
class Stepped:
    """What :meth:`TryOn.step` hands to :meth:`TryOn.draw` (it owns its arrays).

    Attributes
    ----------
    image, t_s, obs
        The frame, its time (seconds) and its landmarks (None: nobody).
    status
        ``"dressed"`` when the rest is filled in, else as ``TryOnFrame.status``.
    raw_keypoints_m, keypoints_m, joints_m
        (17, 3) raw and corrected keypoints, (19, 3) the fitted skeleton; world metres.
    needed
        The correction changed the legs.
    sim, rig
        The cloth and camera this frame was stepped with.
    positions_m
        (N, 3) the garment's vertices after this frame's step (a copy).
    leg_outside_m, legs_outside_m
        Diagnostics as in ``TryOnFrame``.
    timings_ms
        Stage -> milliseconds so far.
    """

    image: np.ndarray
    t_s: float
    obs: PoseObservation | None
    status: str
    raw_keypoints_m: np.ndarray | None = None
    keypoints_m: np.ndarray | None = None
    joints_m: np.ndarray | None = None
    needed: bool = False
    sim: ClothSimulation | None = None
    rig: CameraRig | None = None
    positions_m: np.ndarray | None = None
    leg_outside_m: float = float("nan")
    legs_outside_m: tuple[float, float] = (float("nan"), float("nan"))
    timings_ms: dict[str, float] = field(default_factory=dict)


def _edge_scale(height_px: int, width_px: int) -> float:
    """How much wider the person mask's soft edge is than at 640 px (1 at least): MediaPipe
    segments at 256 px and the mask is scaled up, so its edge widens with the picture, and a
    2192 x 1368 photo kept its erased leg's outline, the person grown by 4 px."""
    return max(1.0, max(height_px, width_px) / 640.0)


def legs_in_view(obs: PoseObservation) -> bool:
    """Every leg landmark seen well enough to calibrate on (``MIN_LEG_VISIBILITY``)."""
    return bool(np.all(obs.visibility[list(LEG_LANDMARKS)] >= MIN_LEG_VISIBILITY))


def turned_in_picture(obs: PoseObservation) -> str | None:
    """How a picture's person is turned when their trunk (hips to shoulders) and their legs (ankles
    to hips) both point more than 45 degrees from up in the picture, within 60 degrees of each
    other: "upside down in the picture", "on their side in the picture (turned 90 degrees
    clockwise)"; None otherwise (a deep bow turns the trunk alone, a kick a leg). A video's
    frame so turned is not dressed (``"not upright"``): the kimono went on upright across the
    body, and ``image`` refused the same frame.
    """
    lm = obs.image_px

    def angle_deg(lower: np.ndarray, upper: np.ndarray) -> float:
        dx, dy = upper - lower  # image pixels, y down: upright is (0, -1)
        return math.degrees(math.atan2(dx, -dy))  # 0 upright, +90: the head to the right

    hips = 0.5 * (lm[LM["hip_l"]] + lm[LM["hip_r"]])
    trunk = angle_deg(hips, 0.5 * (lm[LM["shoulder_l"]] + lm[LM["shoulder_r"]]))
    legs = angle_deg(0.5 * (lm[LM["ankle_l"]] + lm[LM["ankle_r"]]), hips)
    apart = abs((trunk - legs + 180.0) % 360.0 - 180.0)
    if min(abs(trunk), abs(legs)) <= 45.0 or apart > 60.0:
        return None
    body = math.degrees(math.atan2(math.sin(math.radians(trunk)) + math.sin(math.radians(legs)),
                                   math.cos(math.radians(trunk)) + math.cos(math.radians(legs))))
    if abs(body) >= 135.0:
        return "upside down in the picture"
    return f"on their side in the picture (turned 90 degrees {'clockwise' if body > 0 else 'anticlockwise'})"


def standing_keypoints(keypoints_m: np.ndarray, fit: SkeletonFit) -> np.ndarray:
    """(17, 3) the same body standing straight, metres, with the calibrated bone lengths."""
    return legs_straightened(keypoints_m, dict(zip(BONES, fit.lengths_m)))


class TryOn:
    """Stage B of the try-on: dress each frame's person.

    Parameters
    ----------
    garment
        A preset name or a TOML path (``cloth/data``).
    pattern
        Overrides the garment's pattern (a name or an image path).
    body
        Body preset (S, M, L), scaled to the user's calibrated leg length.
    correct
        Correct the posture (False: the raw pose, for comparison).
    profile
        The constraint profile (default: the one shipped for this garment and body, else komon M;
        ``correction.profile.profile_for``).
    fov_y_deg
        The camera's vertical field of view, degrees.
    mirror
        Flip the output left-right (the mirror view); masks stay unflipped.
    erase_raw
        Replace the raw body outside the render, below the waist, with background.
    static
        Single photos: calibrate on the photo, assume a level camera, walk the cloth into the pose.
    calibration_frames
        Frames with both legs visible that fix the skeleton and the rig.
    debug
        Draw the raw and corrected skeletons over the frame.
    keep_masks
        Return every layer's mask and the erased pixels (tests, figures; costs a read-back).
    ctx
        The OpenGL context to render with (a window's); a headless one by default.
    tailor
        Cut the garment to the person's height (``garment.tailored``, the collision body's
        height) instead of refusing a person it is too small for.
    """

    def __init__(
        self, garment: str | Garment = "komon", pattern: str | None = None, body: str = "M",
        correct: bool = True, profile: ConstraintProfile | None = None, fov_y_deg: float = 55.0,
        mirror: bool = False, erase_raw: bool = True, static: bool = False,
        calibration_frames: int = 15, debug: bool = False, keep_masks: bool = False,
        ctx: moderngl.Context | None = None, tailor: bool = False,
    ) -> None:
        self.garment = garment if isinstance(garment, Garment) else load_garment(garment)
        self.look = Look.of(self.garment, pattern)
        self.body = body
        self.correct = correct
        self.profile = profile or profile_for(self.garment, body)
        self.fov_y_rad = math.radians(fov_y_deg)
        self.mirror, self.erase_raw, self.static, self.debug = mirror, erase_raw, static, debug
        self.keep_masks, self.tailor = keep_masks, tailor
        self.calibration_frames = 1 if static else calibration_frames
        self._ctx, self._own_ctx = ctx, ctx is None
        self._renderer: Renderer | None = None
        self._lock = threading.Lock()  # held by step(); setters from other threads wait
        self._plate: BackgroundPlate | None = None
        self._missing = 0
        self._seen = 0
        self._cut = False  # set by draw() where the plate saw another scene; step() forgets the user
        self.reset()

    # ------------------------------------------------------------------ state

    def reset(self) -> None:
        """Forget the user: calibrate again on the next frames (the background plate stays)."""
        with self._lock:
            self._forget()

    def _forget(self) -> None:
        """``reset`` with the lock held."""
        self._smoother = LandmarkSmoother()
        self._t_smoother = LandmarkSmoother()
        self._corrector = make_corrector("paper" if self.correct else "none", self.profile)
        self._calib: list[PoseObservation] = []
        self.fit: SkeletonFit | None = None
        self.rig: CameraRig | None = None
        self.sim: ClothSimulation | None = None
        self._last_t: float | None = None

    def calibrate(self, observations: list[PoseObservation], width_px: int, height_px: int,
                  min_frames: int | None = None) -> bool:
        """Calibrate ahead of the stream on ``observations`` (a video file's first frames, read
        ahead), so that its first frame is dressed: on the first ``calibration_frames`` of them
        with the legs in view, or as few as ``min_frames`` (a clip shorter than that).

        Returns False, with nothing set, when too few show the legs or the calibration fails
        (the stream then calibrates on its own frames, as a camera's does).
        """
        usable = [o for o in observations if legs_in_view(o)][: self.calibration_frames]
        if not usable or len(usable) < (self.calibration_frames if min_frames is None else min_frames):
            return False
        with self._lock:
            self._calib = usable
            try:
                self._calibrate(width_px, height_px)
            except ValueError:
                self._calib = []
                return False
        return True

    def set_garment(self, garment: str | Garment, pattern: str | None = None) -> None:
        """Dress another garment from the next frame (the cloth is cut again)."""
        g = garment if isinstance(garment, Garment) else load_garment(garment)
        look = Look.of(g, pattern)
        with self._lock:
            self.garment, self.look, self.sim = g, look, None

    def set_pattern(self, pattern: str | None) -> None:
        """Another pattern on the same garment."""
        self.look = Look.of(self.garment, pattern)

    def set_correct(self, correct: bool) -> None:
        """Turn the posture correction on or off (the cloth goes on from where it is)."""
        corrector = make_corrector("paper" if correct else "none", self.profile)
        with self._lock:
            self.correct, self._corrector = correct, corrector

    def close(self) -> None:
        """Free the renderer (and the context, when this object made it)."""
        if self._renderer is not None:
            self._renderer.release()
            self._renderer = None
        if self._own_ctx and self._ctx is not None:
            self._ctx.release()
            self._ctx = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ one frame

    def process(self, image: np.ndarray, t_s: float, obs: PoseObservation | None) -> TryOnFrame:
        """Dress the person of ``obs`` in ``image`` (H, W, 3) uint8 RGB taken at ``t_s`` seconds."""
        return self.draw(self.step(image, t_s, obs))

    def step(self, image: np.ndarray, t_s: float, obs: PoseObservation | None) -> Stepped:
        """The first half: landmarks to the corrected pose and the stepped cloth (any thread)."""
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise ValueError(f"image must be (H, W, 3) uint8 RGB, got {image.shape} {image.dtype}")
        with self._lock:
            return self._step(image, t_s, obs)

    def _step(self, image: np.ndarray, t_s: float, obs: PoseObservation | None) -> Stepped:
        h, w = image.shape[:2]
        timings: dict[str, float] = {}
        clock = time.perf_counter()
        if self._cut and not self.static:  # another scene: another person, or the camera moved (its rig)
            self._cut = False
            self._forget()
        if obs is None:
            return Stepped(image, t_s, None, "no person")
        if turned_in_picture(obs) is not None:  # before the filter and the calibration: neither may take it
            return Stepped(image, t_s, obs, "not upright")
        lm = self._smoother(obs.camera_m, t_s, obs.visibility)
        if self.static and np.any(obs.visibility[_KNEES_ANKLES] < MIN_LEG_VISIBILITY):
            return Stepped(image, t_s, obs, "legs not in view")  # a photo cut off above the feet: legs guessed
        if self.fit is None:
            if legs_in_view(obs) or self.static:
                self._calib.append(obs)
            if len(self._calib) < self.calibration_frames:
                return Stepped(image, t_s, obs, "calibrating")
            try:
                self._calibrate(w, h)
            except ValueError as exc:
                self._calib = []
                return Stepped(image, t_s, obs, f"error: {exc}")
        fit, rig = self.fit, self.rig
        if fit is None or rig is None:
            raise RuntimeError("calibration set no skeleton fit or no camera rig")
        timings["filter"] = _lap(clock)
        clock = time.perf_counter()
        joints = fit.follow(lm)
        try:
            t = solve_translation_m(joints[_PLACED_J], obs.image_px[_PLACED_LM], rig.intrinsics,
                                    obs.visibility[_PLACED_LM])
        except ValueError as exc:
            return Stepped(image, t_s, obs, f"error: {exc}")
        if not self.static:
            t = self._t_smoother(t[None], t_s)[0]
        world = rig.to_world(joints + t)
        raw_kp = body_keypoints(world)
        timings["fit"] = _lap(clock)
        clock = time.perf_counter()
        corr = self._corrector.step(lower_body_row(world))
        lower = corr.positions_m
        if self.correct:
            lower, _ = keep_feet_above_floor(lower)
        kp = body_keypoints(world, lower)
        timings["correct"] = _lap(clock)
        clock = time.perf_counter()
        try:
            sim, leg_out = self._step_cloth(kp, t_s, fit)
        except KitsukeInputError as exc:
            return Stepped(image, t_s, obs, f"error: {exc.problem}")
        sides = (sim.leg_outside_m(side="l"), sim.leg_outside_m(side="r")) if self.static else (
            float("nan"), float("nan"))
        timings["cloth"] = _lap(clock)
        return Stepped(image, t_s, obs, "dressed", raw_kp, kp, world, bool(corr.needed), sim, rig,
                       sim.positions_m.copy(), leg_out, sides, timings)

    def draw(self, stepped: Stepped) -> TryOnFrame:
        """The second half: render, erase, composite (on the thread that owns the OpenGL context)."""
        image, obs = stepped.image, stepped.obs
        h, w = image.shape[:2]
        if self._plate is None or self._plate.shape != (h, w):
            self._plate = BackgroundPlate(h, w, dilate_px=round(6 * _edge_scale(h, w)))
        if obs is None:
            self._missing += 1
            if self._missing >= NO_PERSON_FRAMES:
                self._cut |= self._plate.capture(image)  # a cut to an empty set: no update would tell
            return self._plain(image, stepped.status)
        self._missing = 0
        self._seen += 1
        if obs.person_prob is not None and self._seen % PLATE_EVERY == 1 % PLATE_EVERY:
            self._cut |= self._plate.update(image, obs.person_prob)
        if stepped.status != "dressed":
            return self._plain(image, stepped.status)
        clock = time.perf_counter()
        out, masks = self._render(stepped)
        timings = {**stepped.timings_ms, "render": _lap(clock)}
        out = out[:, ::-1].copy() if self.mirror else out
        if self.debug:  # after the mirror flip, which would turn its letters; only the help said which was which
            out = label(out, DEBUG_SKELETON_KEY if self.correct else "skeleton: raw (red)", bottom=True)
        return TryOnFrame(out, "dressed", stepped.needed,
                          stepped.raw_keypoints_m, stepped.keypoints_m, masks, stepped.leg_outside_m,
                          stepped.legs_outside_m, timings)

    # ------------------------------------------------------------------ internals

    def _plain(self, image: np.ndarray, status: str) -> TryOnFrame:
        out = image[:, ::-1].copy() if self.mirror else image.copy()
        return TryOnFrame(out, status)

    def _calibrate(self, w: int, h: int) -> None:
        obs = self._calib
        # The raw landmarks: the filter's output is mostly the first frame again at rest.
        lms = np.stack([o.camera_m for o in obs])
        fit = SkeletonFit.calibrate(lms)  # kept only with the rig: a failure below leaves neither set
        k = Intrinsics.from_fov(w, h, self.fov_y_rad)
        centres, soles = [], []
        for o, lm in zip(obs, lms):
            joints = fit.follow(lm)
            t = solve_translation_m(joints[_PLACED_J], o.image_px[_PLACED_LM], k, o.visibility[_PLACED_LM])
            p = joints + t
            centres.append([0.5 * (p[J["ankle_l"]] + p[J["ankle_r"]]), p[J["neck"]]])
            soles.append([p[J[n]] for n in ("heel_l", "heel_r", "toe_l", "toe_r")])
        # A photo of someone moving (knees bent): a level camera, the lower foot on the floor.
        standing = not self.static or _straight_legs(fit.follow(lms[0]))
        self.rig = CameraRig.calibrate(k, np.array(centres), np.array(soles), standing=standing)
        self.fit = fit
        self._calib = []

    def _step_cloth(self, kp: np.ndarray, t_s: float, fit: SkeletonFit) -> tuple[ClothSimulation, float]:
        """The cloth stepped to ``kp`` (17, 3) world metres, built on the first call; and its legs outside (m)."""
        dt = SOLVER_FRAME_S if self._last_t is None else float(np.clip(t_s - self._last_t, 1 / 60, 0.1))
        self._last_t = t_s
        sim = self.sim
        if sim is None:
            stand = standing_keypoints(kp, fit)
            sim = self.sim = ClothSimulation.build(self.garment, BodyPose(stand[None], np.ones(len(KP), bool),
                                                                          SOLVER_FRAME_S),
                                                   body=self.body, tailor=self.tailor)
            # The cloth's floor is where the straightened standing pose's feet stand: under a photo's
            # crouch (messi5) 34 cm below the rig's Y = 0, and the skirt hangs through the floor. On
            # the rig's floor it pooled, crumpled (no cloth-cloth collision), and let the corrected
            # kicking leg out by 16.0 cm against 0.0 (NOTEBOOK, "A photo's cloth on the rig's floor").
            if self.static:
                for a in np.linspace(0.0, 1.0, RAMP_FRAMES + 1)[1:]:
                    sim.step(stand + a * (kp - stand), SOLVER_FRAME_S)
                sim.settle(kp, 0.3)
        return sim, sim.step(kp, dt, measure_legs=self.static or self.keep_masks or self.debug).leg_outside_m

    def _render(self, stepped: Stepped) -> tuple[np.ndarray, dict]:
        image, obs, kp, raw_kp, world = (stepped.image, stepped.obs, stepped.keypoints_m,
                                         stepped.raw_keypoints_m, stepped.joints_m)
        sim, rig, positions_m, plate = stepped.sim, stepped.rig, stepped.positions_m, self._plate
        if (obs is None or kp is None or raw_kp is None or world is None or sim is None or rig is None
                or positions_m is None or plate is None):
            raise ValueError(f"a frame {stepped.status!r}, not dressed, has nothing to render")
        h, w = image.shape[:2]
        if self._ctx is None:
            from kitsuke.render.context import headless_context

            self._ctx = headless_context()
        if self._renderer is None or (self._renderer.width_px, self._renderer.height_px) != (w, h):
            if self._renderer is not None:
                self._renderer.release()
            self._renderer = Renderer(self._ctx, w, h)
        cam = rig.camera()
        layers = kimono_layers(positions_m, sim.mesh, self.look, kp, sim.body)
        layers += body_layers(kp, sim.body, parts=AVATAR_LAYERS)
        self._renderer.draw(layers, cam)
        if self.keep_masks:
            rgba = self._renderer.read_colour()
        else:  # read back only what the garment and feet can cover (a third of the frame, or less)
            rgba = np.zeros((h, w, 4), np.uint8)
            box = _screen_box(cam, np.concatenate([positions_m, kp]), h, w)
            if box is not None:
                r0, r1, c0, c1 = box
                rgba[r0:r1, c0:c1] = self._renderer.read_colour(box)
        drawn = rgba[:, :, 3] > 0
        masks = {"drawn": drawn, **(self._renderer.read_masks() if self.keep_masks else {})}
        # The user's hands: never erased, and in front of the kimono when nearer the camera.
        near_hand = np.zeros((h, w), bool)
        for box, disc, z in self._hand_discs(obs, world, cam, rig, h, w):
            r0, r1, c0, c1 = box
            near_hand[r0:r1, c0:c1] |= disc
            if obs.person_prob is None or not drawn[r0:r1, c0:c1][disc].any():
                continue
            depth = self._renderer.read_depth_m(box)
            front = disc & (obs.person_prob[r0:r1, c0:c1] >= 0.5) & (depth > z + 0.03)
            rgba[r0:r1, c0:c1][front] = 0
            drawn[r0:r1, c0:c1][front] = False
        base = image
        if self.erase_raw and obs.person_prob is not None:
            waist = float(cam.project(kp[None, KP["pelvis"]])[0, 1])
            legs = _leg_corridor(cam, raw_kp, sim.body.radii_m.max(), h, w)
            base = erase(image, obs.person_prob, drawn | near_hand, waist, plate, within=legs,
                         grow_px=round(4 * _edge_scale(h, w)))
            if self.keep_masks:
                masks["erased"] = np.any(base != image, axis=2)
        out = composite_over(base, rgba, out=base if base is not image else None)  # erase made a copy
        if self.debug:  # the uncorrected panel's skeleton is the raw one: drawn red, not the same again in green
            shown = [(raw_kp, (230, 60, 60))] + ([] if np.array_equal(kp, raw_kp) else [(kp, (40, 200, 90))])
            for layer_kp, colour in shown:
                sk = self._renderer.render([skeleton_layer(layer_kp)], cam)
                out[sk[:, :, 3] > 0] = colour
        return out, masks

    def _hand_discs(self, obs: PoseObservation, world, cam, rig: CameraRig, h: int, w: int):
        """Per visible hand: its disc's box (r0, r1, c0, c1), the disc (bool, box-sized) and
        the wrist's depth along the optical axis, metres."""
        out = []
        for s in "lr":
            idx = list(HAND_LANDMARKS[s])
            if obs.visibility[idx].max() < 0.5:
                continue
            z = float(cam.depth_m(world[None, J[f"wrist_{s}"]])[0])
            r = rig.intrinsics.fx_px * HAND_RADIUS_M / max(z, 0.1)
            cu, cv = obs.image_px[idx].mean(axis=0)
            r0, r1 = max(int(cv - r), 0), min(int(cv + r) + 2, h)
            c0, c1 = max(int(cu - r), 0), min(int(cu + r) + 2, w)
            if r0 >= r1 or c0 >= c1:
                continue
            yy, xx = np.ogrid[r0:r1, c0:c1]
            out.append(((r0, r1, c0, c1), (xx - cu) ** 2 + (yy - cv) ** 2 <= r * r, z))
        return out


def _leg_corridor(cam, keypoints_m: np.ndarray, radius_m: float, h: int, w: int) -> np.ndarray:
    """(H, W) bool: the image of the legs of ``keypoints_m`` (17, 3), each bone drawn as a
    band six capsule radii wide, three either side of the bone (the user's raw legs: only there is anything erased)."""
    out = np.zeros((h, w), np.uint8)
    bones = [("pelvis", f"hip_{s}") for s in "lr"] + [
        (f"{a}_{s}", f"{b}_{s}") for s in "lr" for a, b in (("hip", "knee"), ("knee", "ankle"), ("ankle", "toe"))]
    ends = np.array([[KP[a], KP[b]] for a, b in bones])
    uv = cam.project(keypoints_m).reshape(-1, 2)  # one projection for every joint
    z = cam.depth_m(keypoints_m)
    for (ia, ib) in ends:
        if not np.isfinite(uv[[ia, ib]]).all():
            continue
        width = max(round(6.0 * radius_m * cam.intrinsics.fx_px / max(0.5 * (z[ia] + z[ib]), 0.1)), 3)
        p, q = np.round(uv[[ia, ib]]).astype(int)
        cv2.line(out, (int(p[0]), int(p[1])), (int(q[0]), int(q[1])), (1,), thickness=int(width))
    return out.astype(bool)


def _screen_box(cam, points_m: np.ndarray, h: int, w: int, pad_px: int = 40) -> tuple[int, int, int, int] | None:
    """(row0, row1, col0, col1) around the projection of ``points_m`` (N, 3), padded (the
    avatar's capsules reach beyond the points); None when nothing lands in the image."""
    uv = cam.project(points_m)
    uv = uv[np.isfinite(uv).all(axis=1)]
    if not len(uv):
        return None
    c0, r0 = np.floor(uv.min(axis=0)).astype(int) - pad_px
    c1, r1 = np.ceil(uv.max(axis=0)).astype(int) + pad_px + 1
    r0, r1, c0, c1 = max(r0, 0), min(r1, h), max(c0, 0), min(c1, w)
    return (r0, r1, c0, c1) if r0 < r1 and c0 < c1 else None


def _straight_legs(joints_m: np.ndarray, min_knee_deg: float = 145.0) -> bool:
    """Both knees nearly straight (hip-knee-ankle angle above ``min_knee_deg``): standing."""
    for s in "lr":
        hip, knee, ankle = (joints_m[J[f"{n}_{s}"]] for n in ("hip", "knee", "ankle"))
        a, b = hip - knee, ankle - knee
        cos = float(a @ b / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-12))
        if math.degrees(math.acos(np.clip(cos, -1.0, 1.0))) < min_knee_deg:
            return False
    return True


def _lap(start: float) -> float:
    return 1000.0 * (time.perf_counter() - start)
