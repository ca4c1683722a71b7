"""Erase the user's real leg where the corrected CG body does not cover it.

When posture correction keeps a leg down that the user really lifted, the
real leg still shows in the video beside the CG kimono. ``erase`` replaces the
raw body pixels that lie below the waist and outside what the renderer drew
with the scene behind the user: a ``BackgroundPlate`` learnt over time where
it is known, inpainting (OpenCV's Telea) from the surrounding non-person pixels
where it is not. The caller then composites the render over the result.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from kitsuke.render.composite import alpha_bbox

# Inpaint at reduced resolution above this many hole and person pixels: a 60 x 200 px leg
# (13 600 px grown) goes at 1/2 scale, erase 3.0 ms instead of 8.0 ms at 640 x 480
# (2-core CPU).
_INPAINT_MAX_PX = 4000
_INPAINT_RADIUS_PX = 3
_MARGIN_PX = 8  # context kept around the region's bounding box (inpainting sources)


def _check_image(image: np.ndarray, name: str = "image") -> tuple[int, int]:
    if (
        not isinstance(image, np.ndarray)
        or image.ndim != 3
        or image.shape[2] != 3
        or image.dtype != np.uint8
    ):
        shape = getattr(image, "shape", None)
        dtype = getattr(image, "dtype", type(image).__name__)
        raise ValueError(f"{name} must be (H, W, 3) uint8 RGB, got shape {shape} {dtype}")
    return image.shape[0], image.shape[1]


def _check_mask(mask: np.ndarray, shape: tuple[int, int], name: str) -> np.ndarray:
    mask = np.asarray(mask)
    if mask.shape != shape:
        raise ValueError(f"{name} must be {shape} (H, W), got shape {mask.shape}")
    return mask


def _disk(radius_px: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius_px + 1, 2 * radius_px + 1))


def _grow(mask: np.ndarray, radius_px: int) -> np.ndarray:
    """(H, W) bool ``mask`` dilated by a disk of ``radius_px``."""
    m = mask.astype(np.uint8)
    return (cv2.dilate(m, _disk(radius_px)) if radius_px > 0 else m).view(bool)


def _person_rows(prob: np.ndarray, threshold: float, radius_px: int, row0: int) -> np.ndarray:
    """(H, W) bool: ``prob >= threshold`` grown by ``radius_px``, only in rows >= ``row0``.

    Rows above ``row0`` are False; only the rows that can reach ``row0`` are dilated.
    """
    out = np.zeros(prob.shape, bool)
    src0 = max(row0 - radius_px, 0)
    if row0 < prob.shape[0]:
        out[row0:] = _grow(prob[src0:] >= threshold, radius_px)[row0 - src0 :]
    return out


def _first_row_below(waist: np.ndarray, height: int) -> int:
    """First image row strictly below the highest waist point (``height`` if none)."""
    finite = waist[np.isfinite(waist)]
    if finite.size == 0:
        return height
    return int(np.clip(np.floor(finite.min()) + 1, 0, height))


# The plate is forgotten when the background seen again differs from it by more than this on
# average (the largest channel's difference, 0-255): a cut to another scene, whose plate pasted the
# first scene's wall over the second's person (basketball1 to messi5: 88). A still camera's frames
# differ by a few levels; a light turned up 40 is blended in.
SCENE_CHANGE_LEVELS = 60.0
SCENE_SHARE = 0.05  # ... judged where at least this share of the frame is known background again
# ... on every 8th pixel of every 8th row: on them all it took 14 of an update's 15.5 ms at 640 x 480
# (every third frame), where a cut changes the whole picture
SCENE_STRIDE = 8


#: Below this correlation of its brightness with the plate's, a background seen again is another
#: scene (``scene_difference``).
SCENE_CORRELATION = 0.5


def scene_difference(seen: np.ndarray, plate: np.ndarray) -> tuple[float, float]:
    """How the background ``seen`` (N, 3) uint8 differs from the ``plate``'s (N, 3): the mean of
    each pixel's largest channel difference, levels, and the correlation of the two brightnesses
    (NaN where either is flat: it cannot tell).

    The first decides whether the plate is forgotten, the second whether this is another scene
    or the same one lit otherwise. On basketball1's background: another photo 91 levels,
    correlation -0.01; a gradient 119, 0.16; the camera turned 40 px 0.48 (8 px 0.85); the
    light dimmed to 0.45 69 levels, 1.00; turned up 40 39, 0.995; tripled, clipping, 0.75.
    """
    a, b = seen.astype(np.float32), plate.astype(np.float32)
    raw = float(np.abs(a - b).max(axis=1).mean())
    la, lb = a.mean(axis=1), b.mean(axis=1)
    if la.std() < 1.0 or lb.std() < 1.0:
        return raw, float("nan")
    return raw, float(np.corrcoef(la, lb)[0, 1])


def _another_scene(raw: float, corr: float) -> bool:
    """Another scene: one the levels find changed (``SCENE_CHANGE_LEVELS``) whose brightness does
    not follow the plate's (a light changed). The correlation alone is no test: on a plain wall it
    is of the camera's noise, near 0, and the try-on calibrated again on every third frame."""
    return raw > SCENE_CHANGE_LEVELS and not corr >= SCENE_CORRELATION  # NaN (a flat scene): the levels


class BackgroundPlate:
    """The scene behind the user, built up over time.

    Parameters
    ----------
    height_px, width_px
        Frame size.
    person_threshold
        Pixels whose person probability is below this (after growing the
        person by ``dilate_px``) count as background.
    rate
        Blend rate of a new background sighting into a known plate pixel.
    dilate_px
        How far the person mask is grown before picking background pixels
        (the segmentation's edge is soft).
    keep_guesses
        Keep what ``fill`` inpainted as the plate there (``guessed``) until the
        real background is seen: the next frames copy instead of inpainting
        again (on the live benchmark erase fell from 3.9 to 1.4 ms a frame).

    Attributes
    ----------
    plate
        (H, W, 3) uint8 RGB background.
    known
        (H, W) bool, pixels seen with nobody in front (or guessed).
    guessed
        (H, W) bool, known pixels that were inpainted, not seen.
    """

    def __init__(
        self,
        height_px: int,
        width_px: int,
        person_threshold: float = 0.2,
        rate: float = 0.25,
        dilate_px: int = 6,
        keep_guesses: bool = True,
    ) -> None:
        if height_px <= 0 or width_px <= 0:
            raise ValueError(f"plate size must be positive, got {height_px} x {width_px}")
        if not 0.0 < rate <= 1.0:
            raise ValueError(f"rate must be in (0, 1], got {rate}")
        self.person_threshold = float(person_threshold)
        self.rate = float(rate)
        self.dilate_px = int(dilate_px)
        self._acc = np.zeros((height_px, width_px, 3), np.float32)  # running mean, unrounded
        self.plate = np.zeros((height_px, width_px, 3), np.uint8)
        self.known = np.zeros((height_px, width_px), bool)
        self.guessed = np.zeros((height_px, width_px), bool)
        self.keep_guesses = keep_guesses

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the plate."""
        h, w = self.known.shape
        return int(h), int(w)

    def _change(self, image: np.ndarray, seen: np.ndarray) -> tuple[float, float] | None:
        """``scene_difference`` of ``image`` from the plate on the ``seen`` (H, W) pixels, every
        ``SCENE_STRIDE``-th; None where too few of them are seen (``SCENE_SHARE``) to judge."""
        k = SCENE_STRIDE
        sampled = seen[::k, ::k]
        if sampled.mean() < SCENE_SHARE:
            return None
        return scene_difference(image[::k, ::k][sampled], self.plate[::k, ::k][sampled])

    def capture(self, image: np.ndarray) -> bool:
        """Take the whole frame as background (the user stepped out of view); True where it is
        another scene than the one the plate knew (``scene_difference``; a cut to an empty set,
        after which no update would tell).

        Parameters
        ----------
        image
            (H, W, 3) uint8 RGB frame.
        """
        if _check_image(image) != self.shape:
            raise ValueError(f"image must be {self.shape + (3,)}, got shape {image.shape}")
        change = self._change(image, self.known & ~self.guessed)
        another = change is not None and _another_scene(*change)
        self._acc[...] = image
        self.plate[...] = image
        self.known[...] = True
        self.guessed[...] = False
        return another

    def update(self, image: np.ndarray, person_prob: np.ndarray) -> bool:
        """Blend the frame's background pixels into the plate; True where this frame was another
        scene (a cut, or the camera moved), not the same one lit otherwise (``scene_difference``).
        The plate starts afresh on either.

        Pixels with ``person_prob < person_threshold``, after growing the person
        by ``dilate_px``, blend in at ``rate`` (copied on first sight) and
        become known.

        Parameters
        ----------
        image
            (H, W, 3) uint8 RGB frame.
        person_prob
            (H, W) float in [0, 1], 1 = person (MediaPipe segmentation mask).
        """
        if _check_image(image) != self.shape:
            raise ValueError(f"image must be {self.shape + (3,)}, got shape {image.shape}")
        prob = _check_mask(person_prob, self.shape, "person_prob")
        background = ~_grow(prob >= self.person_threshold, self.dilate_px)
        again = background & self.known & ~self.guessed
        change, cut, another = self._change(image, again), False, False
        if change is not None:  # another scene (a cut): what was learnt is not behind anyone
            another = _another_scene(*change)
            cut = another or change[0] > SCENE_CHANGE_LEVELS  # the same scene lit otherwise: forgotten only
        if cut:
            self.known[...] = False
            self.guessed[...] = False
            again[...] = False
        first = background & (~self.known | self.guessed)  # a guess gives way to the real thing
        if again.any():
            cv2.accumulateWeighted(image, self._acc, self.rate, mask=again.view(np.uint8))
        if first.any():
            np.copyto(self._acc, image, where=first[..., None])
        self.known |= background
        self.guessed &= ~background
        cv2.convertScaleAbs(self._acc, dst=self.plate)  # rounds and saturates to uint8
        return another

    def fill(
        self, image: np.ndarray, region: np.ndarray, person: np.ndarray | None = None
    ) -> np.ndarray:
        """A copy of ``image`` with ``region`` replaced by the background.

        Known plate pixels are copied; the rest of the region is inpainted
        (Telea) from the surrounding pixels that are neither in the region nor
        in ``person``, working only in the region's bounding box (plus an 8 px
        margin of sources; the whole frame if that has none) and at 1/s scale
        when the unknown part and the person round it are large (> 4000 px).

        Parameters
        ----------
        image
            (H, W, 3) uint8 RGB frame.
        region
            (H, W) bool, the pixels to replace.
        person
            (H, W) bool or None: pixels not to inpaint from (the rest of the
            body); they are left as they are in the output.

        Returns
        -------
        (H, W, 3) uint8 RGB; bitwise equal to ``image`` outside ``region``.
        """
        if _check_image(image) != self.shape:
            raise ValueError(f"image must be {self.shape + (3,)}, got shape {image.shape}")
        region = _check_mask(region, self.shape, "region").astype(bool, copy=False)
        if person is not None:
            person = _check_mask(person, self.shape, "person").astype(bool, copy=False)
        out = image.copy()
        box = alpha_bbox(region)
        if box is None:
            return out
        r0, r1, c0, c1 = box  # work in the region's box plus context for inpainting
        win = np.s_[
            max(r0 - _MARGIN_PX, 0) : r1 + _MARGIN_PX, max(c0 - _MARGIN_PX, 0) : c1 + _MARGIN_PX
        ]
        reg, kn = region[win], self.known[win]
        from_plate = reg & kn
        np.copyto(out[win], self.plate[win], where=from_plate[..., None])
        hole = reg & ~kn
        if not hole.any():
            return out
        # sources: pixels outside the hole that are not the person (pasted plate pixels are fine)
        avoid = hole if person is None else hole | (person[win] & ~from_plate)
        if not avoid.all():
            _inpaint(out[win], hole, avoid)
            self._remember(out[win], hole, win)
        else:  # no source pixel near the region: inpaint from the whole frame
            hole = region & ~self.known
            avoid = hole if person is None else hole | (person & ~(region & self.known))
            if not avoid.all():
                _inpaint(out, hole, avoid)
                self._remember(out, hole, np.s_[:, :])
        return out

    def _remember(self, filled: np.ndarray, hole: np.ndarray, box: tuple[slice, slice]) -> None:
        """Keep the inpainted ``hole`` pixels of ``filled`` (the ``box`` of the frame) as guesses."""
        if not self.keep_guesses:
            return
        np.copyto(self.plate[box], filled, where=hole[..., None])
        np.copyto(self._acc[box], filled, where=hole[..., None])
        self.known[box] |= hole
        self.guessed[box] |= hole


def _inpaint(img: np.ndarray, hole: np.ndarray, avoid: np.ndarray) -> None:
    """Inpaint ``hole`` of ``img`` in place (Telea) from the pixels outside ``avoid``.

    ``img`` (h, w, 3) uint8, may be a view; ``hole`` within ``avoid``, (h, w)
    bool. At 1/s scale when ``avoid`` exceeds ``_INPAINT_MAX_PX`` pixels.
    """
    ch, cw = hole.shape
    # Telea visits every masked pixel: scale by the whole mask, not just the hole
    scale = max(1, math.ceil(math.sqrt(avoid.sum() / _INPAINT_MAX_PX)))
    if scale > 1:
        size = (max(1, round(cw / scale)), max(1, round(ch / scale)))
        # a low-res pixel is to be filled if any full-res pixel under it is
        small_avoid = cv2.resize(avoid.astype(np.float32), size, interpolation=cv2.INTER_AREA) > 0
        if small_avoid.all():
            scale = 1  # the sources vanish at low resolution: stay at full
    src = np.ascontiguousarray(img)
    if scale == 1:
        filled = cv2.inpaint(src, avoid.view(np.uint8), _INPAINT_RADIUS_PX, cv2.INPAINT_TELEA)
    else:
        small = cv2.resize(src, size, interpolation=cv2.INTER_AREA)
        filled = cv2.inpaint(
            small, small_avoid.view(np.uint8), _INPAINT_RADIUS_PX, cv2.INPAINT_TELEA
        )
        filled = cv2.resize(filled, (cw, ch), interpolation=cv2.INTER_LINEAR)
    img[hole] = filled[hole]


def erase_region(
    person_prob: np.ndarray,
    drawn: np.ndarray,
    waist_row_px: float | np.ndarray,
    threshold: float = 0.5,
    grow_px: int = 4,
    within: np.ndarray | None = None,
) -> np.ndarray:
    """Pixels of the raw body to remove: person, not drawn, below the waist (and ``within``).

    Parameters
    ----------
    person_prob
        (H, W) float in [0, 1], 1 = person.
    drawn
        (H, W) bool, where the render drew something (render alpha > 0).
    waist_row_px
        Waist line, image rows (0 = top): a scalar, or (W,) per column for a
        tilted waist. Only rows strictly greater (lower in the image) count; a
        NaN column erases nothing.
    threshold
        Person probability at or above which a pixel is the person.
    grow_px
        The person is grown by this many pixels to cover its soft edge.
    within
        (H, W) bool or None: erase only here (the user's raw legs, so that
        nobody else in the picture and no hanging hand is erased).

    Returns
    -------
    (H, W) bool.
    """
    prob = np.asarray(person_prob)
    if prob.ndim != 2:
        raise ValueError(f"person_prob must be (H, W), got shape {prob.shape}")
    h, w = prob.shape
    drawn = _check_mask(drawn, (h, w), "drawn").astype(bool, copy=False)
    waist = np.asarray(waist_row_px, dtype=np.float64)
    if waist.shape not in ((), (w,)):
        raise ValueError(f"waist_row_px must be a scalar or ({w},), got shape {waist.shape}")
    below = np.arange(h, dtype=np.float64)[:, None] > waist  # (H, 1) or (H, W)
    person = _person_rows(prob, threshold, grow_px, _first_row_below(waist, h))
    region = person & ~drawn & below
    if within is not None:
        region &= _check_mask(within, (h, w), "within").astype(bool, copy=False)
    return region


def erase(
    image: np.ndarray,
    person_prob: np.ndarray,
    drawn: np.ndarray,
    waist_row_px: float | np.ndarray,
    plate: BackgroundPlate,
    threshold: float = 0.5,
    grow_px: int = 4,
    within: np.ndarray | None = None,
) -> np.ndarray:
    """``image`` with the raw body below the waist and outside the render removed.

    ``erase_region`` then ``plate.fill``, inpainting only from pixels that are
    not the person (probability below ``plate.person_threshold``, grown by
    ``grow_px``). The plate is not updated here: call ``plate.update`` per frame.

    Parameters
    ----------
    image
        (H, W, 3) uint8 RGB frame.
    person_prob, drawn, waist_row_px, threshold, grow_px, within
        As for ``erase_region``.
    plate
        The background, same (H, W).

    Returns
    -------
    (H, W, 3) uint8 RGB; bitwise equal to ``image`` outside the erased region.
    """
    hw = _check_image(image)
    prob = _check_mask(person_prob, hw, "person_prob")
    if plate.shape != hw:
        raise ValueError(f"plate must be {hw} like image, got shape {plate.shape}")
    region = erase_region(prob, drawn, waist_row_px, threshold, grow_px, within)
    # the person only matters near the region: from a margin above the waist down
    row0 = (
        _first_row_below(np.asarray(waist_row_px, dtype=np.float64), hw[0]) - grow_px - _MARGIN_PX
    )
    person = _person_rows(prob, plate.person_threshold, grow_px, max(row0, 0))
    return plate.fill(image, region, person)
