"""Erasing the real leg outside the render, on a real photo with MediaPipe's person mask."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from kitsuke.render.erase import BackgroundPlate, erase, erase_region
from tests.paths import IMAGES

LEG_SPLIT_COL = 92  # basketball1: the man's right leg (image left) is left of this column


@pytest.fixture(scope="module")
def scene():
    """basketball1 as RGB, its MediaPipe person probability and hip row (px)."""
    import mediapipe as mp

    gray = cv2.imread(str(IMAGES / "basketball1.png"), cv2.IMREAD_GRAYSCALE)
    assert gray is not None and gray.shape == (480, 640)
    rgb = np.ascontiguousarray(np.repeat(gray[:, :, None], 3, axis=2))
    with mp.solutions.pose.Pose(
        static_image_mode=True, model_complexity=1, enable_segmentation=True
    ) as pose:
        result = pose.process(rgb)
    prob = np.asarray(result.segmentation_mask, dtype=np.float32)
    lm = result.pose_landmarks.landmark
    waist_row = 0.5 * (lm[23].y + lm[24].y) * gray.shape[0]  # mean of the hips
    assert 250 < waist_row < 310
    return rgb, prob, float(waist_row)


def _drawn(shape, waist_row):
    """A stand-in render: a torso block above the waist and the kept leg (image right)."""
    drawn = np.zeros(shape, bool)
    drawn[150 : int(waist_row) + 20, 30:190] = True  # kimono body, reaching a bit below the waist
    drawn[int(waist_row) :, LEG_SPLIT_COL:190] = True  # the corrected (kept-down) leg
    return drawn


def _other_background(shape):
    """A plate unlike the photo: a smooth colour gradient."""
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w]
    return np.stack([xx * 255 // w, yy * 255 // h, np.full_like(xx, 200)], axis=2).astype(np.uint8)


def test_plate_learns_only_non_person_pixels(scene):
    rgb, prob, _ = scene
    plate = BackgroundPlate(480, 640)
    assert not plate.known.any()
    plate.update(rgb, prob)
    assert not plate.known[prob >= plate.person_threshold].any()
    # the grown edge is not learnt either: a pixel just outside the 0.2 contour
    edge = cv2.dilate((prob >= 0.2).astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    assert not plate.known[edge].any()
    assert plate.known[:, 300:].all()  # far from the man (the second person is not segmented)
    assert plate.known.mean() > 0.85
    np.testing.assert_array_equal(plate.plate[plate.known], rgb[plate.known])  # first sight: copy


def test_plate_blends_at_rate_and_keeps_unseen_pixels(scene):
    rgb, prob, _ = scene
    plate = BackgroundPlate(480, 640, rate=0.25)
    plate.update(rgb, prob)
    brighter = np.clip(rgb.astype(np.int16) + 40, 0, 255).astype(np.uint8)
    plate.update(brighter, prob)
    k = plate.known
    expect = rgb[k] + 0.25 * (brighter[k].astype(np.float64) - rgb[k])
    assert np.abs(plate.plate[k] - expect).max() <= 0.5 + 1e-6
    assert (plate.plate[~k] == 0).all()
    # nobody in front any more: the person's pixels become known
    plate.update(brighter, np.zeros_like(prob))
    assert plate.known.all()


def test_capture_makes_everything_known(scene):
    rgb, _, _ = scene
    plate = BackgroundPlate(480, 640)
    plate.capture(rgb)
    assert plate.known.all()
    np.testing.assert_array_equal(plate.plate, rgb)


def test_erase_region_is_person_not_drawn_below_waist(scene):
    _, prob, waist = scene
    drawn = _drawn(prob.shape, waist)
    region = erase_region(prob, drawn, waist, threshold=0.5, grow_px=4)
    rows = np.arange(480)[:, None]
    assert not region[rows[:, 0] <= waist].any()
    assert not region[drawn].any()
    person = prob >= 0.5
    # every non-drawn person pixel below the waist is in, plus a soft edge outside the person
    assert region[person & ~drawn & (rows > waist)].all()
    assert (region & ~person).any()
    grown = cv2.dilate(person.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    assert not (region & ~grown).any()  # grown by at most grow_px
    # the erased leg is leg-sized
    r0, c0 = np.argwhere(region).min(axis=0)
    r1, c1 = np.argwhere(region).max(axis=0)
    assert 150 <= r1 - r0 <= 220 and 40 <= c1 - c0 <= 70


def test_erase_region_tilted_waist_per_column():
    prob = np.zeros((100, 50), np.float32)
    prob[10:90, 10:50] = 1.0
    waist = np.linspace(30.0, 60.0, 50)  # waist line lower on the right
    waist[45:] = np.nan  # no waist known there: erase nothing
    region = erase_region(prob, np.zeros((100, 50), bool), waist, grow_px=0)
    expect = (prob >= 0.5) & (np.arange(100)[:, None] > waist[None, :])
    np.testing.assert_array_equal(region, expect)
    assert region[40, 10] and not region[40, 39]
    assert region[:, 40:45].any() and not region[:, 45:].any()


def test_erase_with_known_plate_shows_the_plate_and_touches_nothing_else(scene):
    rgb, prob, waist = scene
    plate = BackgroundPlate(480, 640)
    background = _other_background(prob.shape)
    plate.capture(background)
    drawn = _drawn(prob.shape, waist)
    out = erase(rgb, prob, drawn, waist, plate)
    region = erase_region(prob, drawn, waist)
    assert region.sum() > 5000
    np.testing.assert_array_equal(out[region], background[region])
    differs = (rgb != background).any(axis=2) & region
    assert not (out[differs] == rgb[differs]).all(axis=1).any()  # no original person pixel kept
    np.testing.assert_array_equal(out[~region], rgb[~region])
    rows = np.arange(480) <= waist
    np.testing.assert_array_equal(out[rows], rgb[rows])  # above the waist
    np.testing.assert_array_equal(out[drawn], rgb[drawn])  # what the render drew
    assert out is not rgb and out.dtype == np.uint8


def test_erase_with_unknown_plate_inpaints_from_the_surroundings(scene):
    rgb, prob, waist = scene
    plate = BackgroundPlate(480, 640)
    plate.update(rgb, prob)  # the person's pixels are never seen: inpaint
    drawn = _drawn(prob.shape, waist)
    region = erase_region(prob, drawn, waist)
    assert not (region & plate.known).any()
    out = erase(rgb, prob, drawn, waist, plate)
    np.testing.assert_array_equal(out[~region], rgb[~region])
    leg_mean = rgb[region].mean()
    filled_mean = out[region].astype(np.float64).mean()
    ring = cv2.dilate(region.astype(np.uint8), np.ones((25, 25), np.uint8)).astype(bool)
    ring &= prob < 0.2
    ring_mean = rgb[ring].mean()
    assert abs(leg_mean - ring_mean) > 30  # the jeans stand out from the floor and wall
    assert abs(filled_mean - ring_mean) < 0.25 * abs(leg_mean - ring_mean)
    # no leg-coloured hole left: few filled pixels are as bright as the jeans
    assert (np.abs(out[region][:, 0].astype(int) - leg_mean) < 10).mean() < 0.2


def test_erase_with_nothing_known_at_all_still_inpaints(scene):
    rgb, prob, waist = scene
    out = erase(rgb, prob, _drawn(prob.shape, waist), waist, BackgroundPlate(480, 640))
    region = erase_region(prob, _drawn(prob.shape, waist), waist)
    assert abs(out[region].astype(np.float64).mean() - rgb[region].mean()) > 20
    np.testing.assert_array_equal(out[~region], rgb[~region])


def test_small_blob_inpaints_at_full_resolution(scene):
    """A 40 x 40 px dark patch on the wall (under 4000 px: no downscaling) is filled with wall."""
    rgb, _, _ = scene
    img = rgb.copy()
    img[200:240, 300:340] = 10
    prob = np.zeros((480, 640), np.float32)
    prob[200:240, 300:340] = 1.0
    plate = BackgroundPlate(480, 640)
    plate.update(img, prob)
    out = erase(img, prob, np.zeros((480, 640), bool), 0.0, plate)
    wall = rgb[190:250, 290:350].astype(np.float64)
    filled = out[200:240, 300:340].astype(np.float64)
    assert abs(filled.mean() - wall.mean()) < 10
    assert filled.min() > 60  # nothing of the dark patch is left
    region = erase_region(prob, np.zeros((480, 640), bool), 0.0)
    np.testing.assert_array_equal(out[~region], img[~region])


def test_fill_empty_region_is_a_copy(scene):
    rgb, _, _ = scene
    plate = BackgroundPlate(480, 640)
    out = plate.fill(rgb, np.zeros((480, 640), bool))
    np.testing.assert_array_equal(out, rgb)
    assert out is not rgb


def test_shape_errors_name_the_array(scene):
    rgb, prob, waist = scene
    plate = BackgroundPlate(480, 640)
    drawn = np.zeros((480, 640), bool)
    with pytest.raises(ValueError, match="drawn"):
        erase_region(prob, drawn[:, :10], waist)
    with pytest.raises(ValueError, match="waist_row_px"):
        erase_region(prob, drawn, np.zeros(480))
    with pytest.raises(ValueError, match="person_prob"):
        erase_region(prob[..., None], drawn, waist)
    with pytest.raises(ValueError, match="image"):
        erase(rgb[..., 0], prob, drawn, waist, plate)
    with pytest.raises(ValueError, match="image"):
        erase(rgb.astype(np.float32), prob, drawn, waist, plate)
    with pytest.raises(ValueError, match="person_prob"):
        erase(rgb, prob[:100], drawn, waist, plate)
    with pytest.raises(ValueError, match="plate"):
        erase(rgb, prob, drawn, waist, BackgroundPlate(240, 320))
    with pytest.raises(ValueError, match="person_prob"):
        plate.update(rgb, prob.T)
    with pytest.raises(ValueError, match="image"):
        plate.capture(rgb[:100])
    with pytest.raises(ValueError, match="region"):
        plate.fill(rgb, drawn[:10])


def test_each_plate_changes_the_leg_region_and_nothing_else(scene):
    """At 640 x 480, a ~60 x 200 px leg: with a known plate, an unknown one (inpainted) and one
    keeping its guesses, erase changes pixels inside ``erase_region`` only, most of them.
    (Its time is in the live benchmark's breakdown, ``bench_live``.)"""
    rgb, prob, waist = scene
    drawn = _drawn(prob.shape, waist)
    known = BackgroundPlate(480, 640)
    known.capture(_other_background(prob.shape))
    unknown = BackgroundPlate(480, 640, keep_guesses=False)
    unknown.update(rgb, prob)
    remembered = BackgroundPlate(480, 640)
    remembered.update(rgb, prob)
    region = erase_region(prob, drawn, waist)
    assert 2_000 < region.sum() < 40_000  # leg-sized
    for plate in (known, unknown, remembered):
        out = erase(rgb, prob, drawn, waist, plate)
        changed = np.any(out != rgb, axis=2)
        assert not (changed & ~region).any()
        assert changed[region].mean() > 0.5


def test_region_buried_in_the_body_inpaints_from_the_whole_frame(scene):
    """No source pixel near the region (all body around it): fall back to the whole frame."""
    rgb, _, _ = scene
    img = rgb.copy()
    img[100:400, 250:550] = 0  # a dark 'body'
    prob = np.zeros((480, 640), np.float32)
    prob[100:400, 250:550] = 1.0
    drawn = prob > 0
    drawn[240:260, 390:410] = False  # a 20 x 20 px hole in the render, in the middle of the body
    plate = BackgroundPlate(480, 640)
    plate.update(img, prob)
    out = erase(img, prob, drawn, 0.0, plate, grow_px=0)
    assert out[240:260, 390:410].min() > 40  # filled from the (bright) frame outside the body
    np.testing.assert_array_equal(out[~((~drawn) & (prob > 0))], img[~((~drawn) & (prob > 0))])


def test_guesses_are_kept_until_the_real_background_shows(scene):
    """What fill inpainted stays as the plate (the next frame copies it), until seen for real."""
    rgb, prob, waist = scene
    drawn = _drawn(prob.shape, waist)
    plate = BackgroundPlate(480, 640)
    plate.update(rgb, prob)
    region = erase_region(prob, drawn, waist)
    assert not plate.known[region].any()
    first = erase(rgb, prob, drawn, waist, plate)
    assert plate.known[region].all() and plate.guessed[region].all()
    np.testing.assert_array_equal(plate.plate[region], first[region])
    np.testing.assert_array_equal(erase(rgb, prob, drawn, waist, plate), first)  # copied, same pixels
    # the person steps away: the real background replaces the guesses (copied, not blended)
    other = _other_background(prob.shape)
    plate.update(other, np.zeros_like(prob))
    assert not plate.guessed.any()
    np.testing.assert_array_equal(plate.plate[region], other[region])
    # without keeping guesses nothing is remembered
    forget = BackgroundPlate(480, 640, keep_guesses=False)
    forget.update(rgb, prob)
    erase(rgb, prob, drawn, waist, forget)
    assert not forget.known[region].any() and not forget.guessed.any()


def test_a_plain_wall_with_a_cameras_noise_is_no_other_scene(scene):
    """On a plain wall the brightnesses' correlation is of the sensor's noise, near 0: taken alone
    it called every update another scene, and the try-on calibrated again every third frame,
    never dressing anyone in front of a plain wall."""
    _, prob, _ = scene
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:480, 0:640]
    wall = 200.0 - 4.0 * ((xx - 320) ** 2 + (yy - 240) ** 2) / (320**2 + 240**2)  # a little vignetting
    frames = [np.clip(wall[..., None] + rng.normal(0, 2.0, (480, 640, 1)), 0, 255).repeat(3, axis=2).astype(np.uint8)
              for _ in range(6)]
    plate = BackgroundPlate(480, 640)
    assert [plate.update(f, prob) for f in frames] == [False] * 6
    assert not plate.capture(frames[0])
    assert plate.capture(np.full((480, 640, 3), 40, np.uint8))  # a dark set after the white one


def test_an_empty_frame_of_another_scene_is_said_to_be_one(scene):
    """A cut to an empty set: the frames with nobody are taken whole, and the update after them
    finds the plate it learnt there; only the capture can tell it was another scene."""
    rgb, _, _ = scene
    plate = BackgroundPlate(480, 640)
    assert not plate.capture(rgb)  # nothing known yet: nothing to differ from
    assert not plate.capture(rgb) and not plate.capture((rgb * 0.5).astype(np.uint8))  # the same, dimmed
    assert plate.capture(_other_background((480, 640)))
    assert not plate.capture(_other_background((480, 640)))


def test_a_cut_to_another_scene_forgets_the_plate(scene):
    """A slideshow's cut from one photo to another: the first scene's wall was pasted over the
    second's person where the plate knew it. A background seen again unlike the plate (88 levels
    on average here, the largest channel's) starts the plate afresh; a light turned up 40 blends."""
    rgb, prob, _ = scene
    plate = BackgroundPlate(480, 640)
    assert not plate.update(rgb, prob)  # the first sight: nothing forgotten
    lit = BackgroundPlate(480, 640)  # the same scene with the light turned up: blended, not forgotten
    lit.update(rgb, prob)
    assert not lit.update(np.clip(rgb.astype(np.int16) + 40, 0, 255).astype(np.uint8), prob)
    dim = BackgroundPlate(480, 640)  # dimmed to 0.45: 69 levels, forgotten, but the same scene
    dim.update(rgb, prob)
    darker = (rgb * 0.45).astype(np.uint8)
    assert not dim.update(darker, prob)
    np.testing.assert_array_equal(dim.plate[dim.known], darker[dim.known])  # forgotten: copied afresh
    assert lit.known.mean() > 0.85 and (lit.plate[lit.known] != rgb[lit.known]).any()
    assert np.abs(lit.plate[lit.known].astype(int) - rgb[lit.known]).max() <= 11  # a quarter of the way
    other = _other_background((480, 640))
    half = prob.copy()
    half[:, 320:] = 1.0  # the new scene's right half behind someone: not learnt
    assert plate.update(other, half)  # said, for the try-on to calibrate again
    assert not plate.known[:, 330:].any()  # forgotten, not kept from the first scene
    seen = plate.known
    assert seen[:, :300].mean() > 0.6  # the left half less the man
    np.testing.assert_array_equal(plate.plate[seen], other[seen])  # first sight of the new scene: copied


def test_the_waist_row_itself_is_kept_and_within_limits_the_region():
    """Rows strictly below the waist are erased (row 5 of a waist at 5.0 is not); ``within`` all
    False erases nothing, and a box of it only that box."""
    prob = np.ones((12, 8), np.float32)
    none_drawn = np.zeros((12, 8), bool)
    region = erase_region(prob, none_drawn, 5.0, grow_px=0)
    assert not region[:6].any() and region[6:].all()
    tilted = erase_region(prob, none_drawn, np.array([5.0] * 4 + [3.0] * 4), grow_px=0)  # per column
    assert not tilted[:6, :4].any() and tilted[6:, :4].all() and not tilted[:4, 4:].any() and tilted[4:, 4:].all()
    assert not erase_region(prob, none_drawn, 5.0, grow_px=0, within=np.zeros((12, 8), bool)).any()
    box = np.zeros((12, 8), bool)
    box[8:10, 2:4] = True
    np.testing.assert_array_equal(erase_region(prob, none_drawn, 5.0, grow_px=0, within=box), box)


@pytest.mark.parametrize("rate", [0.0, -0.1, 1.5])
def test_a_plate_rate_outside_0_to_1_is_refused(rate):
    with pytest.raises(ValueError, match=r"rate must be in \(0, 1\]"):
        BackgroundPlate(4, 4, rate=rate)
