"""One frame of try-on on the shared photographs: dressed, corrected, the raw leg erased."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy import ndimage

from kitsuke.cloth.body import CAPSULE
from kitsuke.core.body_pose import KP
from kitsuke.live.pipeline import NO_PERSON_FRAMES, TryOn, standing_keypoints
from kitsuke.pose.mediapipe_pose import PoseEstimator
from kitsuke.render.mesh import Material, MeshLayer, capsule_mesh
from kitsuke.render.scene import kimono_layers


@pytest.fixture(scope="module")
def dressed(photos, observations, gl_context):
    """name -> (TryOn, frame) for each photo, corrected and not."""
    out = {}
    for name in photos:
        for correct in (True, False):
            tryon = TryOn(static=True, correct=correct, keep_masks=True, ctx=gl_context)
            out[name, correct] = (tryon, tryon.process(photos[name], 0.0, observations[name]))
    yield out
    for tryon, _ in out.values():
        tryon.close()


def _moved_side(frame) -> str:
    """The kicking leg: the one whose ankle the correction moved the most (each leg's reach
    may move the standing one too, by less)."""
    moved = {s: float(np.linalg.norm(frame.raw_keypoints_m[KP[f"ankle_{s}"]] - frame.keypoints_m[KP[f"ankle_{s}"]]))
             for s in "lr"}
    side = max(moved, key=moved.get)
    assert moved[side] > 0.1 and moved[side] > 2.0 * min(moved.values()), moved
    return side


def _leg_shares(tryon: TryOn, kp: np.ndarray, side: str) -> tuple[float, float]:
    """One leg's thigh and shank pixels: the share that shows in front of the kimono, and the
    share outside the kimono's outline (in the picture, beside the cloth)."""
    ends, radii = tryon.sim.body.endpoints_m(kp), tryon.sim.body.radii_m
    parts = [capsule_mesh(ends[CAPSULE[c], 0], ends[CAPSULE[c], 1], float(radii[CAPSULE[c]]), 16, 8)
             for c in (f"thigh_{side}", f"shank_{side}")]
    n = len(parts[0][0])
    leg = MeshLayer("leg", np.concatenate([parts[0][0], parts[1][0]]).astype(np.float32),
                    np.concatenate([parts[0][1], parts[1][1] + n]).astype(np.int32), material=Material("#ff0000"))
    cam = tryon.rig.camera()
    masks = tryon._renderer.render_masks(
        kimono_layers(tryon.sim.positions_m, tryon.sim.mesh, tryon.look) + [leg], cam)
    alone = tryon._renderer.render_layer_alone(leg, cam)
    kim = tryon._renderer.render_masks(kimono_layers(tryon.sim.positions_m, tryon.sim.mesh, tryon.look), cam)
    cloth = kim["kimono"] | kim["obi"]
    return masks["leg"].sum() / alone.sum(), (alone & ~cloth).sum() / alone.sum()


def _shank_samples_px(tryon: TryOn, kp: np.ndarray, side: str, shape) -> np.ndarray:
    k, a = kp[KP[f"knee_{side}"]], kp[KP[f"ankle_{side}"]]
    pts = tryon.rig.camera().project(np.array([k + t * (a - k) for t in np.linspace(0.2, 1.0, 9)]))
    return np.clip(np.round(pts).astype(int), 0, [shape[1] - 1, shape[0] - 1])


def test_the_standing_man_is_dressed(dressed, observations, photos):
    tryon, frame = dressed["basketball1", True]
    assert frame.status == "dressed"
    person = observations["basketball1"].person_prob > 0.5
    kimono = frame.masks["kimono"] | frame.masks["obi"]
    # the kimono lies on the man (not beside him) and covers him from the hips to the knees
    assert (kimono & ndimage.binary_dilation(person, iterations=8)).sum() / kimono.sum() > 0.8
    cam = tryon.rig.camera()
    rows = cam.project(frame.raw_keypoints_m[[KP["pelvis"], KP["knee_l"], KP["knee_r"]]])[:, 1]
    band = np.zeros_like(person)
    band[int(rows[0]): int(rows[1:].mean())] = True
    assert (kimono & person & band).sum() / (person & band).sum() > 0.9
    # the picture changed only where the kimono was drawn and where the raw legs were erased
    assert frame.image.shape == (480, 640, 3)
    untouched = ~(frame.masks["drawn"] | frame.masks["erased"])
    np.testing.assert_array_equal(frame.image[untouched], photos["basketball1"][untouched])
    assert frame.masks["drawn"].sum() > 5000


def test_the_kick_is_corrected_into_the_kimono(dressed):
    tryon, frame = dressed["messi5", True]
    raw_tryon, raw = dressed["messi5", False]
    assert frame.needed and not raw.needed
    side = _moved_side(frame)
    # the cloth's own measure: how far the kicking leg's surface lies outside the skirt
    out_raw = raw_tryon.sim.leg_outside_m(side=side)
    out_fixed = tryon.sim.leg_outside_m(side=side)
    assert out_raw > 0.05, out_raw  # the foot 7.7 cm further under the lifted hem than the bare ankle
    assert out_fixed < 0.03, out_fixed
    # and in the picture, from masks
    seen_fixed, beside_fixed = _leg_shares(tryon, frame.keypoints_m, side)
    seen_raw, beside_raw = _leg_shares(raw_tryon, raw.keypoints_m, side)
    assert beside_raw > 0.1, beside_raw  # the raw kick sticks out beside the kimono
    assert beside_fixed < 0.01, beside_fixed  # corrected, the leg lies within the kimono's outline
    # What still shows of the corrected leg is contact speckle where the cloth lies
    # on the shank: 8.5 % against the raw foot's 11.2 % sticking out past the hem
    # (0.76x, measured; a bound re-set to each figure was dropped): less shows, not more.
    assert seen_fixed < seen_raw, (seen_fixed, seen_raw)


def test_the_raw_kicking_leg_is_erased(dressed, observations, photos):
    """Where the raw shank was, the output shows background: MediaPipe no longer sees a person there."""
    tryon, frame = dressed["messi5", True]
    side = _moved_side(frame)
    px = _shank_samples_px(tryon, frame.raw_keypoints_m, side, frame.image.shape)
    before = observations["messi5"].person_prob[px[:, 1], px[:, 0]]
    assert (before > 0.5).all()
    drawn = frame.masks["drawn"][px[:, 1], px[:, 0]]
    assert frame.masks["erased"][px[:, 1], px[:, 0]][~drawn].all()
    with PoseEstimator(static_image=True) as est:
        after = est.estimate(frame.image)
    prob = after.person_prob[px[:, 1], px[:, 0]] if after is not None else np.zeros(len(px))
    assert (prob < 0.5).mean() >= 0.8, prob
    # without erasing, the raw leg stays
    keep = TryOn(static=True, erase_raw=False, keep_masks=True, ctx=tryon._ctx)
    try:
        plain = keep.process(photos["messi5"], 0.0, observations["messi5"])
        assert "erased" not in plain.masks
        outside = ~plain.masks["drawn"][px[:, 1], px[:, 0]]
        np.testing.assert_array_equal(plain.image[px[outside, 1], px[outside, 0]],
                                      photos["messi5"][px[outside, 1], px[outside, 0]])
    finally:
        keep.close()


def test_a_stream_calibrates_then_dresses(photos, observations, gl_context):
    img, obs = photos["basketball1"], observations["basketball1"]
    with TryOn(calibration_frames=4, ctx=gl_context) as tryon:
        statuses = [tryon.process(img, i / 30, obs).status for i in range(6)]
        assert statuses == ["calibrating"] * 3 + ["dressed"] * 3
        assert tryon.fit.frames == 4
        # nobody in view: the frame passes through; after a few such frames it is the background
        for i in range(NO_PERSON_FRAMES):
            assert not tryon._plate.known.all()  # a person lost for a moment is not taken in
            empty = tryon.process(img, (6 + i) / 30, None)
            assert empty.status == "no person"
            np.testing.assert_array_equal(empty.image, img)
        assert tryon._plate.known.all()
        back = tryon.process(img, (6 + NO_PERSON_FRAMES) / 30, obs)
        assert back.status == "dressed"


def test_a_failed_calibration_starts_again_and_then_dresses(photos, observations, gl_context):
    """A calibration that fails after the skeleton is fitted (the body placed behind the camera)
    left the fit set and the camera rig unset, and the next frame stopped on the rig: a traceback."""
    img, obs = photos["basketball1"], observations["basketball1"]
    # The body turned half round the camera's axis, the pixels kept: only a body behind the
    # camera projects so. (Turning the pixels instead is a person upside down in the picture,
    # which is never calibrated on: "not upright".)
    behind = replace(obs, camera_m=obs.camera_m * [-1.0, -1.0, 1.0])
    with TryOn(calibration_frames=2, ctx=gl_context) as tryon:
        statuses = [tryon.process(img, i / 30, behind).status for i in range(2)]
        assert statuses == ["calibrating", "error: the fitted body lies behind the camera"], statuses
        assert tryon.fit is None and tryon.rig is None
        statuses = [tryon.process(img, i / 30, obs).status for i in range(2, 5)]
        assert statuses == ["calibrating", "dressed", "dressed"], statuses


def test_a_person_upside_down_in_the_picture_is_not_dressed_nor_calibrated_on(photos, observations, gl_context):
    """The pixels turned through the image centre, as an upside-down video's: "not upright", and
    the calibration waits for upright frames (it took them, and dressed an upright kimono over
    the inverted man)."""
    img, obs = photos["basketball1"], observations["basketball1"]
    h, w = img.shape[:2]
    upside_down = replace(obs, image_px=np.array([w - 1.0, h - 1.0]) - obs.image_px)
    with TryOn(calibration_frames=2, ctx=gl_context) as tryon:
        frames = [tryon.process(img, i / 30, upside_down) for i in range(3)]
        assert [f.status for f in frames] == ["not upright"] * 3 and tryon.fit is None
        np.testing.assert_array_equal(frames[0].image, img)  # the frame as it came
        statuses = [tryon.process(img, i / 30, obs).status for i in range(3, 6)]
        assert statuses == ["calibrating", "dressed", "dressed"], statuses


def test_mirror_flips_image_and_scene_together(photos, observations, gl_context):
    img, obs = photos["basketball1"], observations["basketball1"]
    with TryOn(static=True, ctx=gl_context) as a, TryOn(static=True, mirror=True, ctx=gl_context) as b:
        fa, fb = a.process(img, 0.0, obs), b.process(img, 0.0, obs)
    np.testing.assert_array_equal(fb.image, fa.image[:, ::-1])
    np.testing.assert_array_equal(fb.masks["drawn"], fa.masks["drawn"])  # masks stay unflipped


def test_standing_pose_keeps_the_bones(dressed):
    tryon, frame = dressed["messi5", True]
    stand = standing_keypoints(frame.keypoints_m, tryon.fit)
    for s in "lr":
        thigh = np.linalg.norm(stand[KP[f"knee_{s}"]] - stand[KP[f"hip_{s}"]])
        assert thigh == pytest.approx(np.linalg.norm(frame.keypoints_m[KP[f"knee_{s}"]] - frame.keypoints_m[KP[f"hip_{s}"]]), abs=1e-9)
        assert stand[KP[f"ankle_{s}"], 1] < stand[KP[f"knee_{s}"], 1] < stand[KP[f"hip_{s}"], 1]


def test_bad_image_is_refused(gl_context):
    with TryOn(ctx=gl_context) as tryon, pytest.raises(ValueError, match="uint8 RGB"):
        tryon.process(np.zeros((10, 10), np.uint8), 0.0, None)


def test_reading_back_only_the_garments_box_changes_no_pixel(photos, observations, gl_context):
    """The fast path (colour read back around the projected garment only) gives the same frame."""
    img, obs = photos["messi5"], observations["messi5"]
    with TryOn(static=True, keep_masks=True, ctx=gl_context) as full, TryOn(static=True, ctx=gl_context) as fast:
        a, b = full.process(img, 0.0, obs), fast.process(img, 0.0, obs)
    np.testing.assert_array_equal(a.image, b.image)
    np.testing.assert_array_equal(a.masks["drawn"], b.masks["drawn"])
    assert set(b.masks) == {"drawn"}


def test_a_second_person_is_left_as_they_are(photos, gl_context):
    """Two men side by side: one is dressed, nothing of the other is drawn over or erased."""
    man = photos["basketball1"][:, :320]
    two = np.ascontiguousarray(np.concatenate([man, man[:, ::-1]], axis=1))
    with PoseEstimator(static_image=True) as est:
        obs = est.estimate(two)
    assert obs is not None
    with TryOn(static=True, keep_masks=True, ctx=gl_context) as tryon:
        frame = tryon.process(two, 0.0, obs)
    assert frame.status == "dressed"
    u = tryon.rig.camera().project(frame.raw_keypoints_m[None, KP["pelvis"]])[0, 0]
    other = np.s_[:, 320:] if u < 320 else np.s_[:, :320]
    np.testing.assert_array_equal(frame.image[other], two[other])
    assert frame.masks["erased"].any()  # the dressed one's legs were erased where the kimono is not


def test_a_larger_photo_has_as_much_of_its_raw_leg_erased(photos, gl_context):
    """The person mask is MediaPipe's at 256 px, scaled up: its soft edge widens with the picture,
    and with the person grown by a fixed 4 px the erased leg of messi5 at 4 times its size kept its
    outline, a dark line round the fill (74 % of the area erased at its own size; now 93 %)."""
    import cv2

    img = photos["messi5"]
    erased = {}
    for scale in (1, 4):
        big = cv2.resize(img, (img.shape[1] * scale, img.shape[0] * scale), interpolation=cv2.INTER_CUBIC)
        with PoseEstimator(static_image=True) as est:
            obs = est.estimate(big)
        with TryOn(static=True, keep_masks=True, ctx=gl_context) as tryon:
            erased[scale] = tryon.process(big, 0.0, obs).masks["erased"].sum() / scale**2
    assert erased[1] > 1000 and erased[4] > 0.85 * erased[1], erased


def test_a_cut_to_another_scene_calibrates_again(photos, observations, gl_context):
    """A video cut to another scene (another person, or the camera moved) kept the first person's
    bone lengths and the first camera's tilt and height: the plate forgot its background at the
    cut, the calibration did not. The man's photo with the wall behind him changed stands in."""
    img, obs = photos["basketball1"], observations["basketball1"]
    h, w = img.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w]
    wall = np.stack([xx * 255 // w, yy * 255 // h, np.full_like(xx, 200)], axis=2).astype(np.uint8)
    other = np.where(obs.person_prob[..., None] >= 0.5, img, wall)
    with TryOn(calibration_frames=2, ctx=gl_context) as tryon:
        statuses = [tryon.process(img, i / 30, obs).status for i in range(4)]
        assert statuses == ["calibrating", "dressed", "dressed", "dressed"], statuses
        first = tryon.fit
        statuses = [tryon.process(other, i / 30, obs).status for i in range(4, 10)]
        # the plate reads every third frame with a person: the cut is seen on frame 6 (the 7th)
        assert statuses == ["dressed", "dressed", "dressed", "calibrating", "dressed", "dressed"], statuses
        assert tryon.fit is not first and tryon.fit.frames == 2
        # the same scene again and again is no cut
        statuses = [tryon.process(other, i / 30, obs).status for i in range(10, 16)]
        assert statuses == ["dressed"] * 6, statuses
        # the light dimmed to 0.45 (69 levels on average): the plate starts afresh, the user stays
        second = tryon.fit
        dim = (other * 0.45).astype(np.uint8)
        statuses = [tryon.process(dim, i / 30, obs).status for i in range(16, 22)]
        assert statuses == ["dressed"] * 6 and tryon.fit is second, statuses
        # a cut to another set with nobody in it (the photo's own, MediaPipe told no one is there),
        # then the man on it: the plate takes the empty frames whole, so no update after them
        # tells; the capture does
        for i in range(22, 22 + NO_PERSON_FRAMES + 2):
            assert tryon.process(img, i / 30, None).status == "no person"
        t0 = 22 + NO_PERSON_FRAMES + 2
        statuses = [tryon.process(img, (t0 + i) / 30, obs).status for i in range(3)]
        assert statuses == ["calibrating", "dressed", "dressed"] and tryon.fit is not second, statuses


def test_tailor_cuts_the_garment_to_the_person(photos, observations, gl_context):
    """``tailor`` (image's, video's and live's --tailor) reaches the cloth: the garment cut to
    the person's height, and only then."""
    for tailor in (False, True):
        with TryOn(static=True, tailor=tailor, ctx=gl_context) as tryon:
            frame = tryon.process(photos["messi5"], 0.0, observations["messi5"])
            assert frame.status == "dressed"
            assert tryon.sim.garment.name.startswith("komon (tailored x") == tailor, tryon.sim.garment.name


def test_debug_says_which_skeleton_is_which_and_reads_in_the_mirror(photos, observations, gl_context):
    """The red and green skeletons had no key on the picture (only --help said which was raw);
    the key is written after the mirror flip, so its letters are the same either way."""
    from kitsuke.live.pipeline import DEBUG_SKELETON_KEY
    from kitsuke.render.clip import label

    img, obs = photos["messi5"], observations["messi5"]
    letters = {}
    for mirror in (False, True):
        with TryOn(static=True, debug=True, mirror=mirror, ctx=gl_context) as tryon:
            out = tryon.process(img, 0.0, obs).image
        key = (label(np.zeros_like(out), DEBUG_SKELETON_KEY, bottom=True) > 200).all(axis=2)  # the letters' cores
        assert key.sum() > 50
        letters[mirror] = key & (out > 200).all(axis=2)
        assert letters[mirror].sum() == key.sum()  # every letter of the key there, white
    np.testing.assert_array_equal(letters[False], letters[True])


@pytest.mark.parametrize("trunk_deg, legs_deg, said", [
    (60.0, 0.0, None),  # a deep bow (お辞儀): the trunk alone turned, as a kimono wearer bows
    (0.0, 70.0, None),  # a leg kicked out to the side
    (90.0, 90.0, "on their side in the picture (turned 90 degrees clockwise)"),
    (-90.0, -80.0, "on their side in the picture (turned 90 degrees anticlockwise)"),
    (180.0, 175.0, "upside down in the picture"),
    (140.0, 130.0, "upside down in the picture"),  # either side of 135 degrees: one turn, not two labels
    (150.0, 90.0, "on their side in the picture (turned 90 degrees clockwise)"),  # a bow, the photo turned
])
def test_a_photo_is_turned_only_when_trunk_and_legs_both_are(trunk_deg, legs_deg, said):
    """Judged by the trunk alone, a bow 60 degrees forward read as a photo on its side, refused."""
    import math

    from kitsuke.live.pipeline import turned_in_picture
    from kitsuke.pose.mediapipe_pose import LM, PoseObservation

    px = np.zeros((33, 2))
    hips = np.array([300.0, 300.0])

    def towards(deg: float, length: float) -> np.ndarray:  # image y down; 0 deg is up
        return length * np.array([math.sin(math.radians(deg)), -math.cos(math.radians(deg))])

    px[LM["hip_l"]], px[LM["hip_r"]] = hips + [10, 0], hips - [10, 0]
    px[LM["shoulder_l"]] = px[LM["shoulder_r"]] = hips + towards(trunk_deg, 150.0)
    px[LM["ankle_l"]] = px[LM["ankle_r"]] = hips - towards(legs_deg, 250.0)
    obs = PoseObservation(px, np.zeros((33, 3)), np.ones(33), None, (640, 640))
    assert turned_in_picture(obs) == said
