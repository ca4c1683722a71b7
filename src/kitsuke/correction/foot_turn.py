"""A corrected foot turned toe up at the ankle, so that its toe stays above the floor the raw toes stood on.

The corrector turns each foot with its shank: a pointed or toe-down foot
swung in under the hip points into the floor (after the floor lift, up to
14.8 cm under the raw toes on the leg-above-hip clip;
``benchmarks/bench_floor.py``). ``foot_turn_rotvec_rad`` turns such a foot
about the floor-plane axis across it (``foot_headings``) through the ankle.

Over a whole clip (offline) the turn is planned: the cheapest path over
0.5 deg steps of the foot's angle (a Viterbi pass, ``_cheapest_path``) that
keeps the toe up on every frame, paying for the turn's size and for the foot
turning faster than ``FOOT_TURN_RATE_RAD_PER_S`` or than the un-turned foot
turns on its own. It chooses which way a foot turns (toe forward and up, or
back and up) with the frames ahead in view. Chosen frame by frame, the
shorter way and spread at 200 deg/s, a foot near vertical turned one way
and then, where the spread turn would have left its toe low, snapped the
other: 2,900 deg/s on the Bandai kick, 5,842 deg/s faster than the un-turned
foot on the leg-above-hip clip; planned, 932 and 172 (893 and 171 before the corrector's reach test took its tolerance; docs/NOTEBOOK.md,
"The feet turned toe up").
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import binary_dilation
from scipy.spatial.transform import Rotation

from kitsuke.core.lower_body import ANKLE, HEEL, TOE, heading_frames
from kitsuke.core.timing import frames_in
from kitsuke.correction.ground import stood_floor_m
from kitsuke.jit import jit

# Half the fastest the walks' raw feet turn (394-511 deg/s); the dances' raw feet flip in
# single frames (up to 16,782 deg/s, their toe joints), so no share of their own.
FOOT_TURN_RATE_RAD_PER_S = math.radians(200.0)
TURN_STEP_RAD = math.radians(0.5)  # the plan's grid of foot angles (1 deg: 3x faster, the largest turns up to 1.7 deg more)
# The plan's price of turning faster than allowed, per (rad/s over it)^2 per second, against 1 per
# radian of turn per second. Over the six clips that need turns, the fastest the turn made a foot
# go beyond the un-turned foot, deg/s: 0.01 -> 181-410, 0.1 -> 160-288, 1 -> 145-288.
RATE_COST = 1.0
PLAN_MARGIN_S = 1.0  # a plan starts this long before the first frame that needs a turn and ends as long after
_UNDER_COST = 1e3  # per second a toe is left under the floor (only where no angle lifts it)
_UNDER_COST_PER_M = 1e6
_FLAT_FOOT = 0.3  # a foot whose floor-plane length is at least this share of its length shows its heading


def toe_floor_m(raw_positions_m: np.ndarray, present: np.ndarray, frame_time_s: float) -> np.ndarray:
    """(F,) the floor the raw toes stood on at each frame, metres (``ground.stood_floor_m`` of the
    lower raw toe; ``floor.ankle_floor_m`` for the toes); -inf on every frame where the source
    has no toe.

    Parameters
    ----------
    raw_positions_m
        (F, 11, 3) canonical lower body (``LOWER_JOINTS``), metres, Y up.
    present
        (11,) bool, the slots the source has (``LowerBody.present``).
    frame_time_s
        Seconds per frame.
    """
    toes = [TOE[s] for s in "lr" if present[TOE[s]]]
    if not toes:
        return np.full(len(raw_positions_m), -np.inf)
    return stood_floor_m(np.asarray(raw_positions_m, dtype=float)[:, toes, 1].min(axis=1), frame_time_s)


def foot_headings(raw_positions_m: np.ndarray, present: np.ndarray) -> np.ndarray:
    """(F, 2, 3) floor-plane unit vectors, per frame, the way the left and right foot point:
    the body's forward turned by that foot's mean turn-out over the raw clip (the circular
    mean of the angle from forward to the ankle-to-toe line, over frames where the foot is
    not near vertical).
    A dancer's feet point out; the body turns smoothly where a near-vertical foot's own
    heading jumps. Forward itself where the source has no toe.

    Parameters
    ----------
    raw_positions_m
        (F, 11, 3) the raw canonical lower body (``LOWER_JOINTS``), metres, Y up.
    present
        (11,) bool, the slots the source has (``LowerBody.present``).
    """
    raw = np.asarray(raw_positions_m, dtype=float)
    lateral, forward = heading_frames(raw)
    out = np.empty((len(raw), 2, 3))
    for k, s in enumerate("lr"):
        v = raw[:, TOE[s]] - raw[:, ANKLE[s]]
        x, z = np.einsum("ij,ij->i", v, forward), np.einsum("ij,ij->i", v, lateral)
        shows = np.hypot(x, z) >= _FLAT_FOOT * np.linalg.norm(v, axis=1)
        turned_out = np.arctan2(z, x)[shows] if present[TOE[s]] else np.zeros(0)
        out_rad = math.atan2(np.sin(turned_out).sum(), np.cos(turned_out).sum()) if turned_out.size else 0.0
        out[:, k] = math.cos(out_rad) * forward + math.sin(out_rad) * lateral
    return out


def foot_turn_rotvec_rad(
    raw_positions_m: np.ndarray, positions_m: np.ndarray, present: np.ndarray, frame_time_s: float,
    rate_rad_per_s: float | None = FOOT_TURN_RATE_RAD_PER_S,
) -> np.ndarray:
    """(F, 2, 3) world rotation vectors (radians) at the left and right ankle that keep a corrected
    toe at or above the floor the raw toes stood on (``toe_floor_m``);
    zero on frames that need no turn and are not part of one's easing in or out.

    Each foot turns about the floor-plane axis across it (``foot_headings``) through the ankle.
    With ``rate_rad_per_s``, over the clip the cheapest path of turns (``_planned_turn``):
    per second, 1 per radian of turn, and ``RATE_COST`` per (rad/s)^2 that the turned foot
    turns faster than ``rate_rad_per_s`` or than the un-turned foot on that frame, whichever is
    faster; a toe under the floor only where no turn lifts it (then turned to its highest).
    The turn eases in before the frames that need it and out after, and keeps one way
    (forward-up or back-up) where switching would flip the foot: at least the least turn on
    every frame, exactly the least its way where the path runs along the floor, and more
    where easing or keeping its way asks (the leg above hip: up to 122 deg, the long way
    round). None: the least turn on each frame alone, the shorter way. The heel is not held:
    no shared clip has one.

    Parameters
    ----------
    raw_positions_m
        (F, 11, 3) the raw canonical lower body (``LOWER_JOINTS``), metres, Y up.
    positions_m
        (F, 11, 3) the corrected one, raised by the floor lift (``floor.floor_lift_m``), metres.
    present
        (11,) bool, the slots the source has (``LowerBody.present``): no toe, no turn.
    frame_time_s
        Seconds per frame.
    rate_rad_per_s
        The turn speed a foot may reach without cost, radians a second; None: no plan.
    """
    raw = np.asarray(raw_positions_m, dtype=float)
    pos = np.asarray(positions_m, dtype=float)
    out = np.zeros((len(pos), 2, 3))
    sides = [(k, s) for k, s in enumerate("lr") if present[TOE[s]]]
    if not sides or len(pos) == 0:
        return out
    floor = toe_floor_m(raw, present, frame_time_s)
    heading = foot_headings(raw, present)
    for k, s in sides:
        ankle_y = pos[:, ANKLE[s], 1]
        v = pos[:, TOE[s]] - pos[:, ANKLE[s]]
        axis = np.stack([-heading[:, k, 2], np.zeros(len(pos)), heading[:, k, 0]], axis=1)  # heading x up
        a = v[:, 1]  # the toe above the ankle after a turn phi: a cos(phi) + b sin(phi) = r cos(phi - top)
        b = axis[:, 2] * v[:, 0] - axis[:, 0] * v[:, 2]  # (axis x v)_y
        r, top = np.hypot(a, b), np.arctan2(b, a)
        low = (pos[:, TOE[s], 1] < floor) & (r > 1e-9)
        if not low.any():
            continue
        half = np.arccos(np.clip((floor - ankle_y) / np.maximum(r, 1e-12), -1.0, 1.0))
        ends = np.stack([_wrap(top - half), _wrap(top + half)], axis=1)  # where the toe is on its floor
        if rate_rad_per_s is None:
            phi = np.where(low, ends[np.arange(len(pos)), np.argmin(np.abs(ends), axis=1)], 0.0)
        else:
            phi = _planned_turn(low, ankle_y, r, top, floor, ends, frame_time_s, rate_rad_per_s)
        out[:, k] = axis * phi[:, None]
    return out


def _wrap(angle_rad: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi), radians."""
    return (np.asarray(angle_rad) + math.pi) % (2.0 * math.pi) - math.pi


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """The (start, stop) of each run of True in a (F,) bool array."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))


def _planned_turn(
    low: np.ndarray, ankle_y_m: np.ndarray, r_m: np.ndarray, top_rad: np.ndarray, floor_m: np.ndarray,
    ends_rad: np.ndarray, frame_time_s: float, rate_rad_per_s: float,
) -> np.ndarray:
    """(F,) one foot's turn, radians about its axis: the cheapest path (``foot_turn_rotvec_rad``).

    The state is the foot's angle in the plane across its axis, psi = phi - top (0: toe at its
    highest), on a grid of ``TURN_STEP_RAD``, plus the un-turned foot (phi = 0 exactly). Each run
    of frames within ``PLAN_MARGIN_S`` of a low one is planned apart, un-turned on the frames
    just outside it. ``low``, ``ankle_y_m``, ``r_m`` (the toe's reach in that plane), ``top_rad``
    (the turn that puts the toe highest), ``floor_m``: (F,); ``ends_rad``: (F, 2), the turns that
    put the toe on its floor.
    """
    n_frames = len(low)
    dt = frame_time_s
    n = round(2.0 * math.pi / TURN_STEP_RAD)
    step = 2.0 * math.pi / n
    margin = math.ceil(frames_in(PLAN_MARGIN_S, dt))
    near = binary_dilation(low, structure=np.ones(2 * margin + 1, dtype=bool))
    phi = np.zeros(n_frames)
    for start, stop in _runs(near):
        lo, hi = max(0, start - 1), min(n_frames, stop + 1)
        f = np.arange(lo, hi)
        fixed = (f < start) | (f >= stop)  # the frames just outside: un-turned
        allow = np.full(len(f), rate_rad_per_s)
        allow[1:] = np.maximum(rate_rad_per_s, np.abs(_wrap(np.diff(top_rad[f]))) / dt)
        cost, back = _cheapest_path(ankle_y_m[f], r_m[f], top_rad[f], floor_m[f], fixed, allow, RATE_COST, dt, n,
                                    _UNDER_COST, _UNDER_COST_PER_M)
        j = int(np.argmin(cost))
        for i in range(len(f) - 1, -1, -1):
            phi[f[i]] = 0.0 if j == n else float(_wrap(j * step - math.pi + top_rad[f[i]]))
            j = back[i, j]
    # along the floor, the grid's angle is up to a step past the least its way: the floor's own angle
    near_end = np.abs(_wrap(phi[:, None] - ends_rad)) < TURN_STEP_RAD
    nearer = near_end & (np.abs(ends_rad) < np.abs(phi)[:, None]) & (np.sign(ends_rad) == np.sign(phi)[:, None])
    snap = low & nearer.any(axis=1)
    phi[snap] = ends_rad[snap, np.argmax(nearer[snap], axis=1)]
    return phi


@jit()
def _under_price(under_m, under_cost, under_cost_per_m):  # pragma: no cover - compiled
    """The plan's price per second of a toe ``under_m`` metres under its floor (0 where not under)."""
    return under_cost + under_cost_per_m * under_m if under_m > 1e-9 else 0.0


@jit()
def _step_price(d_rad, dt, allow, rate_cost):  # pragma: no cover - compiled
    """The plan's price of the foot turning ``d_rad`` (wrapped) in one frame of ``dt`` seconds:
    ``rate_cost dt max(0, |d| / dt - allow)^2``."""
    e = abs((d_rad + math.pi) % (2.0 * math.pi) - math.pi) / dt - allow
    return rate_cost * e * e * dt if e > 0.0 else 0.0


@jit()
def _frame_costs(ankle_y, reach, top, floor, fixed, dt, n, under_cost, under_cost_per_m, out):  # pragma: no cover
    """One frame's price of each grid angle (out[:n]) and of the un-turned foot (out[n]): dt times
    the turn (radians) and, where the toe is under its floor, under_cost + under_cost_per_m x
    how far (metres); the grid angles inf on a frame ``fixed`` un-turned."""
    step = 2.0 * math.pi / n
    for j in range(n):
        psi = j * step - math.pi
        if fixed:
            out[j] = np.inf
            continue
        turn = abs((psi + top + math.pi) % (2.0 * math.pi) - math.pi)
        out[j] = dt * (turn + _under_price(floor - ankle_y - reach * math.cos(psi), under_cost, under_cost_per_m))
    out[n] = dt * _under_price(floor - ankle_y - reach * math.cos(top), under_cost, under_cost_per_m)


@jit()
def _envelope(flat, flat_arg, shift, c, env, pos, cut, new, back_row):  # pragma: no cover - compiled
    """new[j] = min(new[j], min_q flat[q] + c (j - q - shift)^2) over the circle's n angles unrolled
    three times, the lower envelope of parabolas (Felzenszwalb and Huttenlocher 2012); back_row
    takes flat_arg of the source where it improves."""
    n = len(flat)
    k = -1
    for q in range(3 * n):
        g = flat[q % n]
        if g == np.inf:
            continue
        x = q + shift
        while k >= 0:
            p = pos[k]
            s = ((g + c * x * x) - (flat[env[k] % n] + c * p * p)) / (2.0 * c * (x - p))
            if s <= cut[k]:
                k -= 1
            else:
                break
        k += 1
        env[k] = q
        pos[k] = x
        cut[k] = -np.inf if k == 0 else s
    if k < 0:
        return
    top_k = k
    k = 0
    for q in range(n, 2 * n):
        while k < top_k and cut[k + 1] < q:
            k += 1
        d = q - pos[k]
        v = c * d * d + flat[env[k] % n]
        if v < new[q - n]:
            new[q - n] = v
            back_row[q - n] = flat_arg[env[k] % n]


@jit()
def _cheapest_path(ankle_y, reach, top, floor, fixed, allow, rate_cost, dt, n,
                   under_cost, under_cost_per_m):  # pragma: no cover - compiled
    """Viterbi over one foot's angles on a run of T frames: per frame (T,) the ankle's height,
    the toe's reach in the plane across the axis, ``top`` (rad), the toe's floor (metres), whether
    it is held un-turned, and the free turn speed ``allow`` (rad/s). States: n grid angles
    psi = j 2 pi / n - pi, and n, the un-turned foot (psi = -top). A step of d radians costs
    ``rate_cost dt max(0, |d| / dt - allow)^2``. Returns the final costs (n + 1,) and the back
    pointers (T, n + 1).

    Between grid angles, max(0, |k| - w)^2 (w = allow dt in grid steps, W its whole part) is the
    least over |e| <= W of max(0, |k - e| - (w - W))^2: a running minimum over +-W, then two
    envelopes of parabolas shifted by +-(w - W) (exact for the integer k): O(n W) a frame where
    every pair is n^2 (``floor_fix`` on the Bandai kick 50 ms against 415; tested against the
    all-pairs pass in tests/test_correction_foot_turn.py)."""
    n_t = len(top)
    step = 2.0 * math.pi / n
    c = rate_cost / dt * step * step  # per grid step squared
    cost = np.empty(n + 1)
    _frame_costs(ankle_y[0], reach[0], top[0], floor[0], fixed[0], dt, n, under_cost, under_cost_per_m, cost)
    back = np.zeros((n_t, n + 1), np.int16)
    here = np.empty(n + 1)
    new = np.empty(n + 1)
    flat = np.empty(n)
    flat_arg = np.empty(n, np.int64)
    ring = np.empty(2 * n)
    env = np.empty(3 * n, np.int64)
    pos = np.empty(3 * n)
    cut = np.empty(3 * n)
    for t in range(1, n_t):
        w = allow[t] * dt / step
        whole = int(w)
        if 2 * whole + 1 >= n:  # any step free: the cheapest anywhere
            i_min = int(np.argmin(cost[:n]))
            for j in range(n):
                flat[j] = cost[i_min]
                flat_arg[j] = i_min
        else:
            for m in range(n + 2 * whole):  # the circle's costs, whole steps either side
                ring[m] = cost[(m - whole) % n]
            for j in range(n):  # the least over the free whole steps
                best = np.inf
                arg = j
                for m in range(j, j + 2 * whole + 1):
                    if ring[m] < best:
                        best, arg = ring[m], m
                flat[j] = best
                flat_arg[j] = (arg - whole) % n
        for j in range(n):
            new[j] = flat[j]
            back[t, j] = flat_arg[j]
        frac = w - whole
        if 2 * whole + 1 < n:
            _envelope(flat, flat_arg, frac, c, env, pos, cut, new, back[t])
            _envelope(flat, flat_arg, -frac, c, env, pos, cut, new, back[t])
        new[n] = np.inf
        for j in range(n + 1):  # to and from the un-turned foot
            psi_j = -top[t] if j == n else j * step - math.pi
            via = cost[n] + _step_price(psi_j + top[t - 1], dt, allow[t], rate_cost)
            if via < new[j]:
                new[j] = via
                back[t, j] = n
        for i in range(n):
            via = cost[i] + _step_price(-top[t] - (i * step - math.pi), dt, allow[t], rate_cost)
            if via < new[n]:
                new[n] = via
                back[t, n] = i
        _frame_costs(ankle_y[t], reach[t], top[t], floor[t], fixed[t], dt, n, under_cost, under_cost_per_m, here)
        for j in range(n + 1):
            cost[j] = new[j] + here[j]
    return cost, back


def turn_feet(positions_m: np.ndarray, foot_rotvec_rad: np.ndarray) -> np.ndarray:
    """(F, 11, 3) a copy of ``positions_m`` with each side's heel and toe turned about its ankle.

    Parameters
    ----------
    positions_m
        (F, 11, 3) canonical lower body (``LOWER_JOINTS``), metres.
    foot_rotvec_rad
        (F, 2, 3) world rotation vectors at the left and right ankle, radians
        (``foot_turn_rotvec_rad``).
    """
    out = np.array(positions_m, dtype=float)
    for k, s in enumerate("lr"):
        on = np.any(foot_rotvec_rad[:, k] != 0.0, axis=1)
        if not on.any():
            continue
        turn = Rotation.from_rotvec(foot_rotvec_rad[on, k])
        ankle = out[on, ANKLE[s]]
        for slot in (HEEL[s], TOE[s]):
            out[on, slot] = ankle + turn.apply(out[on, slot] - ankle)
    return out
