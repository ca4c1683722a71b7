"""Paper §3.2: correcting one frame τ into the kimono constraint region.

For the thighs (then the shanks, one level down):
1. Build K_τ from the pose. If a knee lies outside it, the target is the knee
   farther (floor-plane distance) from the pelvis centre; else no correction.
2. Build K_{τ−1} from the previous frame's *corrected* pose. Rotate the target
   thigh, and everything below it rigidly, about the horizontal axis through
   the hip perpendicular to d, the direction from the knee's floor projection
   to the nearest point of K_{τ−1}'s ellipse, by the smallest angle that puts
   the knee on or inside the ellipse. The swing goes down and inward. If no
   angle does, take the one that brings the knee closest and report it.
3. The same for the ankles with K^ankle, rotating the shank about the knee.

Rotating about a horizontal axis perpendicular to d moves the joint's floor
projection along d only, so the 1-D search has a closed form: with the joint
at angle β (from d toward up) and distance ρ from the pivot in the swing
plane, it enters the ellipse where ρ cos(β + φ) = ρ cos β + dist.

The first frame of a stream has no previous frame: it is corrected into its
own K_τ. With ``region="current"`` every frame is (the per-frame baseline).

kitsuke's refinements, each measured against the literal text (README,
"Correction"): the target must also end inside its own K_τ; it is kept while
its correction runs; a running correction lets go only when the raw joint is
inside K_{τ−1}; K is bounded above at the pivot's height; of the two ways
round the swing takes the one ending nearer the previous corrected joint;
when the target alone cannot get the pair inside, the other leg swings;
when the kept target cannot get in, or only by a jump, the other leg is
tried as target and the smaller jump kept; when the other foot lifts clear
of the target's, the correction hands over to it while the let-go leg eases
back to its raw pose; an allowed arc whose far end is outside K_τ is
shortened to where it is inside rather than left for the other way round;
and when the swing toward K_{τ−1}'s nearest point cannot also end within E
of the other joint, the target swings toward the other joint instead (if
it then ends inside both) before the other leg is moved; and a leg whose
rotation a level's swing drops from one frame to the next (its target
switched, or the carried leg now brings the pair in) eases out too.

And one region the paper does not have: each joint is kept within its own
leg's reach from its hip (the profile's ``reach``, measured by the same
sweeps as E). E and K bound the two joints relative to each other and move
with them, so a kick that carries both knees forward stays inside K while
both poke out through the skirt. Before each level's E/K swing a joint
beyond its reach is swung straight toward its hip; the E/K swings then
keep to the reach where they can, K first (README, "Each leg's reach").

Compiled with mypyc at install (setup.py; ``compiled.py``): the same results
to the bit, 2.9-3.1x as fast (README, "Speed"). Keep it plain typed Python: mypyc holds every
annotation at run time (a tuple argument given None, or a numpy integer for
an ``int``, is a TypeError), its classes take no subclasses or new
attributes, and a monkeypatched function here does not reach its callers
here. Type each tuple in full, make each constant ``Final``, and pass small
classes rather than optional tuples: a bare or optional ``tuple`` is a
Python object whose floats are boxed, and with those and a frozen
dataclass for K the batch took about a third longer (README, "Speed").
The package must be built again after an edit
(``make`` does; a test session on a stale build stops) for the edit to count.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from kitsuke.core.lower_body import (
    ANKLE,
    BELOW_HIP,
    BELOW_KNEE,
    HIP,
    KNEE,
    LowerBody,
    heading_frames,
)
from kitsuke.correction.profile import ConstraintProfile
from kitsuke.correction.region import (
    Ellipse,
    ETable,
    ReachTable,
    body_theta,
    nearest_point,
    reach_excess_batch,
    region_from_pair,
    separation_excess_batch,
)
from kitsuke.correction.result import CorrectionResult, FrameCorrection, checked_pose

_TWO_PI: Final = 2.0 * math.pi
MIN_HIP_WIDTH_M: Final = 1e-4
# A swing ends with its joint at most INSIDE_TOL_M past a region's edge (E, K, the reach),
# metres; a correction starts only for a joint more than START_TOL_M past one (or above its
# pivot). With the start strict, a joint a swing had left on the edge (1e-9 m past E, 1 um
# past its reach) restarted the sticky correction on a second pass, and the Bandai kick
# moved again on 148 frames, by up to 8.3 cm. Ten times the end's slack also covers a clip
# read back from BVH (angles to 1e-6 degree, 2e-8 m). A second pass still moves the frames
# where the first left a joint past its reach for continuity (``_frame_steady``).
INSIDE_TOL_M: Final = 1e-6  # Final: a constant to mypyc as well
START_TOL_M: Final = 1e-5

# (pivot slot, joint slot, moved slots, rotvec row) per level and side.
_Side = tuple[int, int, tuple[int, ...], int]
_LEVELS: Final[tuple[tuple[str, dict[str, _Side]], ...]] = (
    ("knee", {s: (HIP[s], KNEE[s], BELOW_HIP[s], 0 if s == "l" else 1) for s in "lr"}),
    ("ankle", {s: (KNEE[s], ANKLE[s], BELOW_KNEE[s], 2 if s == "l" else 3) for s in "lr"}),
)


def _own_region_s(
    wx: float, wz: float, dx: float, dz: float, s_lo: float, table: ETable | ReachTable, latx: float, latz: float
) -> tuple[float, float, bool]:
    """An s >= s_lo with |w + s d| <= E(θ(w + s d)): the target inside its own frame's K (or,
    with a ``ReachTable``, within its hip's reach).

    w is the target's floor position minus the other joint's (or the hip's), d the unit
    direction it moves in. E depends on the direction: three rounds of the line's entry into
    the circle of E at the last point. That is the first entry where E is the same along the
    line, past it where E grows (the joint ends inside by a margin: over 1 mm on 84 of the
    21,555 calls over the eight clips on komon M, up to 8.1 cm), short of it where E shrinks.
    Returns (s, s_exit, reached): s_exit is where the line leaves the circle of the last E
    (``_arc_swing`` checks that end); (s, s, False) where the line misses that circle or is
    past it; after three rounds still outside, the last s and whether it is within
    INSIDE_TOL_M. 158 of those calls say False, 8 of them after the three rounds; the exact
    entry reaches 25 of the 158 (measured, not kept: NOTEBOOK, "The own region's entry").
    """
    s = s_lo
    bd = wx * dx + wz * dz
    ww = wx * wx + wz * wz
    exit_s = math.inf
    for _ in range(3):
        tx, tz = wx + s * dx, wz + s * dz
        e = table(math.atan2(-tx * latz + tz * latx, tx * latx + tz * latz))  # body_theta
        disc = bd * bd - (ww - e * e)
        if disc >= 0.0:
            exit_s = -bd + math.sqrt(disc)
        if tx * tx + tz * tz <= e * e * (1.0 + 1e-12):
            return s, (exit_s if exit_s > s else s), True
        if disc < 0.0 or exit_s < s:  # the line misses, or is past the region
            return s, s, False
        enter = -bd - math.sqrt(disc)
        if enter > s:
            s = enter
    tx, tz = wx + s * dx, wz + s * dz
    e = table(math.atan2(-tx * latz + tz * latx, tx * latx + tz * latz))  # body_theta
    return s, (exit_s if exit_s > s else s), tx * tx + tz * tz <= (e + INSIDE_TOL_M) ** 2


def _ellipse_exit(e: Ellipse, x: float, z: float, dx: float, dz: float) -> float:
    """Where the line (x, z) + s (dx, dz) leaves the ellipse (largest root s); -inf if it misses."""
    return _ellipse_span(e, x, z, dx, dz)[1]


def _ellipse_span(e: Ellipse, x: float, z: float, dx: float, dz: float) -> tuple[float, float]:
    """Where the line (x, z) + s (dx, dz) enters and leaves the ellipse (both roots s); (inf, -inf)
    if it misses."""
    px, pz = x - e.cx, z - e.cz
    u0, v0 = px * e.ux + pz * e.uz, -px * e.uz + pz * e.ux
    du, dv = dx * e.ux + dz * e.uz, -dx * e.uz + dz * e.ux
    ia, ib = 1.0 / (e.a * e.a), 1.0 / (e.b * e.b)
    qa = du * du * ia + dv * dv * ib
    qb = 2.0 * (u0 * du * ia + v0 * dv * ib)
    qc = u0 * u0 * ia + v0 * v0 * ib - 1.0
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return math.inf, -math.inf
    root = math.sqrt(disc)
    return (-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa)


class HipReach:
    """One joint's reach for a frame: its hip's floor point (cx, cz), metres, R(θ), and the
    body's lateral (latx, latz), a unit floor vector. A class, not a tuple: compiled, an optional
    tuple is a Python object whose items are checked and unboxed at each use."""

    __slots__ = ("cx", "cz", "latx", "latz", "table")

    def __init__(self, cx: float, cz: float, table: ReachTable, latx: float, latz: float) -> None:
        self.cx, self.cz, self.table, self.latx, self.latz = cx, cz, table, latx, latz


class OwnRegion:
    """The target's own frame's K_τ: within E(θ) (``table``) of the other joint ``other``
    ([x, y, z], metres), θ in the body frame of lateral (latx, latz)."""

    __slots__ = ("latx", "latz", "other", "table")

    def __init__(self, other: list[float], table: ETable, latx: float, latz: float) -> None:
        self.other, self.table, self.latx, self.latz = other, table, latx, latz


_ReachArgs = dict[str, HipReach | None]  # per side
_FrameOut = tuple[list[list[float]], bool, list[bool]]  # a frame's rotation rows (4 x 3, rad), needed, unreachable per level
_State = tuple[list[str | None], list[dict[int, list[float]]], list[dict[int, list[float]]]]  # targets, rows, carries


def _reach_excess(joint: list[float], reach: HipReach) -> float:
    """How far ``joint`` lies beyond its reach from its hip, metres (negative: within)."""
    latx, latz = reach.latx, reach.latz
    dx, dz = joint[0] - reach.cx, joint[2] - reach.cz
    return math.hypot(dx, dz) - reach.table(math.atan2(-dx * latz + dz * latx, dx * latx + dz * latz))  # body_theta


def swing_angle(
    pivot: list[float],
    joint: list[float],
    region: Ellipse,
    own: OwnRegion | None = None,
    prefer: list[float] | None = None,
    reach: HipReach | None = None,
) -> tuple[float, float, float, bool]:
    """Smallest downward swing that brings ``joint`` into ``region``, not above ``pivot``.

    Parameters
    ----------
    pivot, joint
        [x, y, z] positions, metres.
    region
        The floor-plane ellipse to reach (K_{τ−1}).
    own
        The other joint and E (``OwnRegion``): also require the joint to end
        inside its own frame's K_τ, i.e. within E(θ) of the other joint
        (kitsuke's refinement, see ``PaperCorrector``).
    prefer
        The joint's previous corrected position: of the two ways round (on
        through the front, or back over), take the one that ends nearer to
        it, so the swing does not flip between branches from frame to frame.
        Without it, the smaller angle.
    reach
        The hip's floor point and R(θ) (``HipReach``): also require the joint
        to end within its reach of its hip.

    Returns
    -------
    phi_rad, axis_x, axis_z, unreachable
        Rotation angle about the horizontal unit axis (axis_x, 0, axis_z)
        through the pivot; (0, 0, 0, False) when nothing needs to move, (0, 0, 0, True) for
        a joint at its pivot (no swing can move it).
    """
    qx, qz, dist = nearest_point(region, joint[0], joint[2])
    if dist > 0.0:
        dx, dz = (qx - joint[0]) / dist, (qz - joint[2]) / dist
    else:
        # Inside K_{τ−1} already: move toward the hip (reach), the other joint
        # (own region) or the pivot (height bound), if anything needs to move.
        # Past its reach by more than a swing's end may leave it: a joint the last
        # frame's swing left on its reach read 1.4e-17 m past or 0.0 by rounding,
        # and 1e-9 m of noise on the input moved the Bandai kick's output 6.7 cm,
        # the jete's 23 cm (now under 1 um: tests/test_correction_paper.py).
        if reach is not None and _reach_excess(joint, reach) > INSIDE_TOL_M:
            tx, tz = reach.cx, reach.cz
        else:
            tx, tz = (own.other[0], own.other[2]) if own is not None else (pivot[0], pivot[2])
        ox, oz = tx - joint[0], tz - joint[2]
        n = math.hypot(ox, oz)
        if n < 1e-12:
            ox, oz, n = region.ux, region.uz, 1.0
        dx, dz = ox / n, oz / n
    found = _swing_along(pivot, joint, region, own, prefer, dx, dz, dist, reach)
    if not found[3] or dist <= 0.0 or (own is None and reach is None):
        return found
    # Toward K_{τ−1}'s nearest point the joint cannot also end within E of
    # the other joint (or within its reach): swing toward the other joint
    # instead, or toward its hip, if that way crosses K_{τ−1} (on the jete,
    # the nearest-point way left the lifted knee out for one frame and the
    # standing leg was swung 0.46 m to it).
    targets = []
    if own is not None:
        targets.append((own.other[0], own.other[2]))
    if reach is not None:
        targets.append((reach.cx, reach.cz))
    for tx, tz in targets:
        ox, oz = tx - joint[0], tz - joint[2]
        n = math.hypot(ox, oz)
        if n <= 1e-12:
            continue
        ox, oz = ox / n, oz / n
        s_in, s_out = _ellipse_span(region, joint[0], joint[2], ox, oz)
        if s_out < max(s_in, 0.0):
            continue
        other_way = _swing_along(pivot, joint, region, own, prefer, ox, oz, max(s_in, 0.0), reach)
        if not other_way[3]:
            # kept only if the joint really ends inside K_{τ−1} too (within E
            # of the other joint may lie past where that way leaves it)
            moved = [list(joint)]
            rotate_about(moved, (0,), pivot, other_way[1], other_way[2], other_way[0])
            if nearest_point(region, moved[0][0], moved[0][2])[2] <= 1e-9:
                return other_way
    return found


def _swing_along(
    pivot: list[float],
    joint: list[float],
    region: Ellipse | None,
    own: OwnRegion | None,
    prefer: list[float] | None,
    dx: float,
    dz: float,
    dist: float,
    reach: HipReach | None = None,
) -> tuple[float, float, float, bool]:
    """``swing_angle`` with the joint's floor point moving along unit (dx, dz), entering the
    region ``dist`` metres along it."""
    s_need, reached = dist, True
    s_exit = _ellipse_exit(region, joint[0], joint[2], dx, dz) if region is not None else math.inf
    if own is not None:
        other = own.other
        s_need, own_exit, reached = _own_region_s(
            joint[0] - other[0], joint[2] - other[2], dx, dz, dist, own.table, own.latx, own.latz
        )
        if own_exit < s_exit:
            s_exit = own_exit
    if reach is not None:
        # the same search about the hip, from where the other regions begin
        s_need, r_exit, r_ok = _own_region_s(joint[0] - reach.cx, joint[2] - reach.cz, dx, dz, s_need, reach.table,
                                             reach.latx, reach.latz)
        reached = reached and r_ok and s_need <= s_exit + 1e-9
        if r_exit < s_exit:
            s_exit = r_exit
    return _arc_swing(pivot, joint, dx, dz, s_need, (s_need if s_need > s_exit else s_exit), reached, prefer, own, reach)


def _arc_swing(
    pivot: list[float],
    joint: list[float],
    dx: float,
    dz: float,
    s_need: float,
    s_exit: float,
    reached: bool,
    prefer: list[float] | None,
    own: OwnRegion | None,
    reach: HipReach | None,
) -> tuple[float, float, float, bool]:
    """The swing moving ``joint``'s floor point along unit (dx, dz) by between ``s_need`` and
    ``s_exit`` metres (``_swing_along``'s second half); ``reached``: whether that span is inside."""
    if s_need <= 0.0 and joint[1] <= pivot[1]:
        return 0.0, 0.0, 0.0, False
    r_d = (joint[0] - pivot[0]) * dx + (joint[2] - pivot[2]) * dz
    r_u = joint[1] - pivot[1]
    rho = math.hypot(r_d, r_u)
    if rho < 1e-12:
        return 0.0, 0.0, 0.0, True
    beta = math.atan2(r_u, r_d)
    # Allowed in-plane angles: the arc [lo, hi] below the pivot where the
    # joint's floor point has moved along d by s_need to s_exit.
    c = math.cos(beta) + s_need / rho
    unreachable = not reached
    if c > 1.0:
        lo = hi = 0.0  # none: the closest is the joint pointing along d
        unreachable = True
    else:
        lo = -math.acos(c if c > -1.0 else -1.0)
        c_exit = math.cos(beta) + s_exit / rho
        c_exit = c_exit if c_exit < 1.0 else 1.0
        hi = -math.acos(c_exit if c_exit > -1.0 else -1.0)
    # Two ways round: forward to the arc's lower end, or back to its upper end.
    phi_up = (lo - beta) % _TWO_PI
    phi_down = -((beta - hi) % _TWO_PI)
    if prefer is not None:
        pb = math.atan2(prefer[1] - pivot[1], (prefer[0] - pivot[0]) * dx + (prefer[2] - pivot[2]) * dz)
        near_up = abs(math.remainder(lo - pb, _TWO_PI)) <= abs(math.remainder(hi - pb, _TWO_PI))
    else:
        near_up = phi_up <= -phi_down
    if not near_up and (own is not None or reach is not None) and hi > lo:
        # s_exit used E (and R) at the entry direction only: check the far end
        # really is inside; if not, back off along the arc to where it is
        # (bisection from the entry end, which is inside), rather than going
        # round to it.
        def inside(theta: float) -> bool:
            s_t = rho * (math.cos(theta) - math.cos(beta))
            px, pz = joint[0] + s_t * dx, joint[2] + s_t * dz
            if own is not None:
                ox, oz = px - own.other[0], pz - own.other[2]
                if math.hypot(ox, oz) > own.table(body_theta(ox, oz, own.latx, own.latz)) + INSIDE_TOL_M:
                    return False
            return reach is None or _reach_excess([px, 0.0, pz], reach) <= INSIDE_TOL_M

        if not inside(hi):
            a, b = lo, hi
            for _ in range(ARC_BISECTIONS):
                m = 0.5 * (a + b)
                a, b = (m, b) if inside(m) else (a, m)
            hi = a
            phi_down = -((beta - hi) % _TWO_PI)
            if prefer is not None:  # the shortened end may no longer be the nearer one
                near_up = abs(math.remainder(lo - pb, _TWO_PI)) < abs(math.remainder(hi - pb, _TWO_PI))
    phi = math.remainder(phi_up if near_up else phi_down, _TWO_PI)  # same rotation, in (-π, π]
    # Axis d x up: a positive angle turns d toward up, so beta grows by phi.
    return phi, -dz, dx, unreachable


_BOTH_BELOW: Final = (BELOW_HIP["l"] + BELOW_HIP["r"], BELOW_KNEE["l"] + BELOW_KNEE["r"])  # per level
_LEG_JOINTS: Final = (KNEE["l"], ANKLE["l"], KNEE["r"], ANKLE["r"])  # the joints whose steps the budget compares
ARC_BISECTIONS: Final = 30  # to find where an allowed arc really ends inside K_τ (to ~1e-9 rad)
HANDOFF_SHARE: Final = 0.6  # a let-go leg eases back by this share of the fastest raw joint's move, per frame
REACH_SHARES: Final = (1.0, 0.75, 0.5, 0.25, 0.0)  # of the reach swings, tried where in full they would outrun the motion
EXTRA_ALTERNATIONS: Final = 2  # rounds of target-then-other swings after the first, when still apart


def _straight_limit(
    hip: list[float], knee: list[float], ankle: list[float], kx: float, kz: float, phi: float,
    forward: tuple[float, float],
) -> float:
    """``phi`` (rad, about the horizontal unit axis (kx, 0, kz) through the knee) cut short where
    the shank would carry the knee through straight.

    The knee's bend is the signed angle from thigh to shank in the vertical plane along the
    body's ``forward`` (unit, across the floor), below zero with the foot behind, as a knee
    bends; swinging the shank by phi changes it by about -phi times the axis' share across
    that plane (exactly for a leg in it). A bent (or straight) knee may straighten, not pass
    straight; one that reads bent backward is not swung through straight either. In this
    measure that is mostly a dancer's turned-out leg, bending across the body's plane (the
    jete's raw knees read up to 40° backward): letting those swing through took the jete
    from 20.2 to 50.6 cm out of the cloth, holding them from bending further 48.3 cm,
    measuring each knee's plane from its foot 27.5 cm (docs/NOTEBOOK.md, "Each leg's reach").
    """
    fx, fz = forward
    tx, ty, tz = knee[0] - hip[0], knee[1] - hip[1], knee[2] - hip[2]
    sx, sy, sz = ankle[0] - knee[0], ankle[1] - knee[1], ankle[2] - knee[2]
    bend = math.remainder(math.atan2(sy, fx * sx + fz * sz) - math.atan2(ty, fx * tx + fz * tz), _TWO_PI)
    c = kx * fz - kz * fx  # the swing axis's share along the lateral (up x forward)
    if abs(c) < 1e-9:
        return phi
    after = bend - c * phi
    if (after >= 0.0) if bend > 0.0 else (after <= 0.0):
        return phi
    return bend / c


def _leg_step_m(pose: list[list[float]], before: list[list[float]]) -> float:
    """The largest move of a knee or ankle from ``before`` to ``pose`` (11 [x, y, z] each), metres."""
    worst = math.dist(pose[_LEG_JOINTS[0]], before[_LEG_JOINTS[0]])
    for k in _LEG_JOINTS[1:]:
        d = math.dist(pose[k], before[k])
        if d > worst:
            worst = d
    return worst


def _canonical_rows(ops: list[tuple[int, list[float]]]) -> list[list[float]]:
    """The four rows (thigh l, r, shank l, r: world rotation vectors, rad, a shank's after its
    thigh's) equal to applying ``ops`` (row, rotation vector) in order.

    A thigh's rotation T after a shank's D_knee turns the shank too: D_hip <- T D_hip and
    D_knee <- T D_knee T^-1; a shank's S: D_knee <- S D_knee. In plain quaternions: scipy's
    Rotation, per call, took 0.70 s of the corrector's 1.0 s on the Daz kick.
    """
    by_row: dict[int, list[list[float]]] = {}
    shank_first = set()  # sides with a thigh rotation after a shank's: those need the conjugation
    for row, rv in ops:
        if row < 2 and row + 2 in by_row:
            shank_first.add(row)
        by_row.setdefault(row, []).append(rv)
    if not shank_first and all(len(v) == 1 for v in by_row.values()):
        return [by_row[r][0] if r in by_row else [0.0, 0.0, 0.0] for r in range(4)]
    one = (1.0, 0.0, 0.0, 0.0)
    hip = {"l": one, "r": one}
    knee = {"l": one, "r": one}
    for row, rv in ops:
        side = "l" if row in (0, 2) else "r"
        q = _quat_from_rotvec(rv)
        if row < 2:
            hip[side] = _quat_mul(q, hip[side])
            knee[side] = _quat_mul(_quat_mul(q, knee[side]), (q[0], -q[1], -q[2], -q[3]))
        else:
            knee[side] = _quat_mul(q, knee[side])
    return [_rotvec_from_quat(hip["l"]), _rotvec_from_quat(hip["r"]), _rotvec_from_quat(knee["l"]),
            _rotvec_from_quat(knee["r"])]


# Scalar quaternion and rotation-vector maths on lists, not scipy's Rotation: composing two
# rotation vectors takes 57 us through Rotation, 1 us here, and a whole frame about 42 us.
_Quat = tuple[float, float, float, float]  # (w, x, y, z); typed so that mypyc keeps its floats unboxed


def _quat_from_rotvec(rv: list[float]) -> _Quat:
    """Unit quaternion (w, x, y, z) of a rotation vector (rad)."""
    ang = math.sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2])
    k = 0.5 - ang * ang / 48.0 if ang < 1e-6 else math.sin(0.5 * ang) / ang  # sin(a/2)/a
    return math.cos(0.5 * ang), k * rv[0], k * rv[1], k * rv[2]


def _quat_mul(p: _Quat, q: _Quat) -> _Quat:
    """Hamilton product p q (q applied first)."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return (pw * qw - px * qx - py * qy - pz * qz, pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx, pw * qz + px * qy - py * qx + pz * qw)


def _rotvec_from_quat(q: _Quat) -> list[float]:
    """Rotation vector (rad, angle in [0, π]) of a unit quaternion."""
    w, x, y, z = q if q[0] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])
    s = math.sqrt(x * x + y * y + z * z)
    ang = 2.0 * math.atan2(s, w)
    k = 2.0 + ang * ang / 12.0 if s < 1e-9 else ang / s  # a / sin(a/2)
    return [k * x, k * y, k * z]


def _compose_rotvec(new: list[float], old: list[float] | None) -> list[float]:
    """Rotation vector of ``new`` applied after ``old`` (both about the same pivot)."""
    if old is None:
        return new
    return _rotvec_from_quat(_quat_mul(_quat_from_rotvec(new), _quat_from_rotvec(old)))


def _copy_below(pts: list[list[float]], slots: tuple[int, ...]) -> list[list[float]]:
    """A trial pose: ``pts`` with only ``slots`` (those below the pivots, which move) copied."""
    trial = list(pts)
    for j in slots:
        trial[j] = pts[j][:]
    return trial


def rotate_about(points: list[list[float]], slots: tuple[int, ...], pivot: list[float], kx: float, kz: float, phi: float) -> None:
    """Rotate ``points[slots]`` (metres) in place by ``phi`` radians about the horizontal unit axis
    (kx, 0, kz) through ``pivot`` (right-handed). ``slots`` a tuple (compiled, a list is a TypeError)."""
    c, s = math.cos(phi), math.sin(phi)
    px, py, pz = pivot
    for k in slots:
        v = points[k]
        vx, vy, vz = v[0] - px, v[1] - py, v[2] - pz
        dot = (kx * vx + kz * vz) * (1.0 - c)
        # k x v with k = (kx, 0, kz)
        cx, cy, cz = -kz * vy, kz * vx - kx * vz, kx * vy
        v[0] = px + vx * c + cx * s + kx * dot
        v[1] = py + vy * c + cy * s
        v[2] = pz + vz * c + cz * s + kz * dot


def _rotate_rotvec(points: list[list[float]], slots: tuple[int, ...], pivot: list[float], rv: list[float]) -> None:
    """Rotate ``points[slots]`` in place by the rotation vector ``rv`` (rad) about ``pivot``."""
    ang = math.sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2])
    if ang < 1e-15:
        return
    kx, ky, kz = rv[0] / ang, rv[1] / ang, rv[2] / ang
    c, s = math.cos(ang), math.sin(ang)
    px, py, pz = pivot
    for k in slots:
        v = points[k]
        vx, vy, vz = v[0] - px, v[1] - py, v[2] - pz
        dot = (kx * vx + ky * vy + kz * vz) * (1.0 - c)
        cx, cy, cz = ky * vz - kz * vy, kz * vx - kx * vz, kx * vy - ky * vx
        v[0] = px + vx * c + cx * s + kx * dot
        v[1] = py + vy * c + cy * s + ky * dot
        v[2] = pz + vz * c + cz * s + kz * dot


def _lateral(points: list[list[float]], fallback: tuple[float, float]) -> tuple[float, float]:
    hl, hr = points[HIP["l"]], points[HIP["r"]]
    lx, lz = hl[0] - hr[0], hl[2] - hr[2]
    n = math.hypot(lx, lz)
    return (lx / n, lz / n) if n > MIN_HIP_WIDTH_M else fallback


def _reach_tables(profile: ConstraintProfile) -> dict[str, dict[str, ReachTable]]:
    """R(θ) per level (knee, ankle) and side, from a profile that has the reach."""
    tables = {}
    for lv, _ in _LEVELS:
        reach = profile.level(lv).reach
        if reach is None:
            raise ValueError(f"profile {profile.name!r} has no reach at the {lv}s")
        tables[lv] = {s: ReachTable(reach, s) for s in "lr"}
    return tables


class PaperCorrector:
    """The paper's corrector (§3.2), as a stream and over a clip.

    Parameters
    ----------
    profile
        E and K per level.
    region
        ``"previous"`` (the paper: K_{τ−1} of the previous corrected frame) or
        ``"current"`` (K_τ: the per-frame projection baseline, which has no
        frame before to carry: ``switch_target``, ``lift_handoff``,
        ``ease_release`` and the reach's step cut do nothing there).
    own_region
        Also require the target to end inside its own frame's K_τ (within
        E(θ) of the other joint), swinging on along the same arc if K_{τ−1}
        alone leaves it outside. The paper's text stops at K_{τ−1}; when the
        other joint moves between frames, that leaves the pose outside its
        own K by up to twice that motion: on the shared clips up to 23.5 cm,
        290 frames over 1 cm; with this refinement, none (README, "Correction").
    sticky_target
        Choose the target by the paper's rule (farther from the pelvis) when
        a correction starts, and keep it while that level stays corrected.
        Re-choosing every frame lets the target jump to the other leg in
        mid-correction; the leg let go snaps back to its raw pose: on the
        CMU walk a 19 cm jump in one frame, 5.4 times the raw motion's
        largest (README, "Correction").
    switch_target
        When the kept target cannot get the pair inside, or only by moving
        a joint more than ``jump_tol_m`` beyond its raw move, try the other
        leg as target and keep the smaller jump. Without it a raw glitch on
        the jete folds the shank 120° in one frame (a 0.57 m step, 1.51x
        the raw motion's largest); with it, 0.99x.
    jump_tol_m
        That tolerance, metres (10 cm; 2 and 5 cm leave the leg-above-hip
        clip at 1.58x and 1.83x).
    lifted_first, lift_margin_m
        At a correction's onset, a joint more than ``lift_margin_m`` higher
        than the other is the target (the lifted, not weight-bearing leg).
    reach
        Also keep each joint within its own reach from its hip (the
        profile's ``reach``, from the same sweeps as E), where the profile
        has one and the refinements are on (the per-frame baseline's too).
        E and K bound the two joints relative to each other and move with
        them; a kick with the standing knee bent forward keeps them together
        yet carries both out through the front of the skirt: the Bandai and
        Daz kicks 14.0 and 33.3 cm out of the cloth without it, 3.6 and 1.4
        with it (komon M, README, "Each leg's reach").
    lift_handoff
        While a correction runs, hand it over to the other leg when that
        foot is more than ``lift_margin_m`` above the target's (raw ankle
        heights); the let-go leg's rotation eases out (``HANDOFF_SHARE``).
        Without it the planted foot of the Bandai kick is swung up after the
        kicking one (lifted 0.48 m; step ratio 1.29); with it every clip
        stays at or under the raw motion's largest step, on all six shipped
        profiles (README, "Correction").
    ease_release
        A leg whose rotation a level's swing had on the frame before and has
        no more (the target switched to the other leg, or the other leg's
        carried rotation now brings the pair in) eases out as a let-go leg
        does (``HANDOFF_SHARE``), where that leaves the pair no further from
        inside. Without it that leg is back at its raw pose in one frame: the
        leg-above-hip clip's knees step 8.7 and 16.7 cm at frame 313, 2.25x
        the raw motion's fastest within 0.5 s (``metrics.local_step_ratio``);
        the Daz kick 18.5x on komon S (README, "Correction").
    """

    def __init__(
        self,
        profile: ConstraintProfile,
        region: str = "previous",
        own_region: bool = True,
        sticky_target: bool = True,
        switch_target: bool = True,
        jump_tol_m: float = 0.1,
        lifted_first: bool = True,
        lift_margin_m: float = 0.03,
        lift_handoff: bool = True,
        reach: bool = True,
        ease_release: bool = True,
    ) -> None:
        if region not in ("previous", "current"):
            raise ValueError(f"region must be 'previous' or 'current', got {region!r}")
        self.profile = profile
        self._use_previous = region == "previous"
        self._own_region = own_region
        self._sticky = sticky_target
        self._switch_target = switch_target and own_region and sticky_target
        self.jump_tol_m = jump_tol_m
        self.lifted_first = lifted_first and own_region and sticky_target
        self.lift_margin_m = lift_margin_m
        self.lift_handoff = lift_handoff and self._switch_target and region == "previous"
        self.ease_release = ease_release and self._switch_target and region == "previous"
        self._tables = {"knee": ETable(profile.knee), "ankle": ETable(profile.ankle)}
        use_reach = reach and self._switch_target and all(profile.level(lv).reach is not None for lv, _ in _LEVELS)
        self._reach = _reach_tables(profile) if use_reach else None
        if region == "current":
            self.name = "per-frame"
        elif not (own_region and sticky_target):
            self.name = "paper-literal"
        else:
            has_reach = all(profile.level(lv).reach is not None for lv, _ in _LEVELS)
            self.name = "paper-no-reach" if has_reach and not use_reach else "paper"
        self._reach_share = 1.0
        self._reach_swung = False  # whether _clamp_reach swung a joint in the frame being corrected
        self._reach_now: tuple[_ReachArgs, _ReachArgs] = ({}, {})  # the frame's reach arguments per level (_reach_args)
        self.reset()

    def reset(self) -> None:
        """Forget the stream: the next pose is a first frame (corrected into its own K_τ)."""
        self._prev: list[list[float]] | None = None
        self._prev_lat: tuple[float, float] = (1.0, 0.0)
        self._target: list[str | None] = [None, None]  # per level, side corrected last frame
        self._prev_raw: list[list[float]] | None = None  # the previous frame's input pose
        self._rows: list[dict[int, list[float]]] = [{}, {}]  # per level, last frame's rotations by row
        self._carry: list[dict[int, list[float]]] = [{}, {}]  # per level, a let-go leg's rotation still easing out
        self._raw_max_step = 0.0  # the largest step of a raw leg joint so far, metres

    @staticmethod
    def _inside_own(a: list[float], b: list[float], table: ETable, latx: float, latz: float) -> bool:
        """Both joints inside their own frame's K (separation within E(θ) + 1 µm)."""
        dx, dz = a[0] - b[0], a[2] - b[2]
        return math.hypot(dx, dz) <= table(body_theta(dx, dz, latx, latz)) + INSIDE_TOL_M

    def _swing_level(
        self, pts: list[list[float]], li: int, side: str, region: Ellipse, lat: tuple[float, float]
    ) -> tuple[dict[int, list[float]], bool]:
        """Swing ``side``'s joint at level ``li`` into ``region`` (and the other leg if needed).

        Moves ``pts`` in place; returns the rotation vectors by ``ROTATED`` row
        and whether the pair could not be brought inside.
        """
        level, sides = _LEVELS[li]
        table = self._tables[level]
        latx, latz = lat
        prev = self._prev if self._use_previous else None
        rows: dict[int, list[float]] = {}
        other_side = "r" if side == "l" else "l"
        pivot_slot, joint_slot, moved, row = sides[side]
        o_pivot, o_joint, o_moved, o_row = sides[other_side]
        reach = self._reach_now[li]
        own = OwnRegion(pts[o_joint], table, latx, latz) if self._own_region else None
        prefer = prev[joint_slot] if prev is not None else None
        phi, kx, kz, unreach = swing_angle(pts[pivot_slot], pts[joint_slot], region, own, prefer, reach[side])
        if unreach and reach[side] is not None:
            # K before the reach: rather than swing the other leg too, let the target's joint
            # past its reach this frame if that gets the pair in
            free = swing_angle(pts[pivot_slot], pts[joint_slot], region, own, prefer)
            if not free[3]:
                phi, kx, kz, unreach = free
        if phi != 0.0:
            rotate_about(pts, moved, pts[pivot_slot], kx, kz, phi)
            rows[row] = [kx * phi, 0.0, kz * phi]
        o_reach = reach[other_side]
        if self._own_region and (
            unreach
            or not self._inside_own(pts[joint_slot], pts[o_joint], table, latx, latz)
            or pts[o_joint][1] > pts[o_pivot][1]
        ):
            # The target alone did not get the pair inside (or the other
            # joint is above its pivot): swing the other leg toward it.
            own = OwnRegion(pts[joint_slot], table, latx, latz)
            prefer = prev[o_joint] if prev is not None else None
            phi, kx, kz, _ = swing_angle(pts[o_pivot], pts[o_joint], region, own, prefer, o_reach)
            if phi != 0.0:
                rotate_about(pts, o_moved, pts[o_pivot], kx, kz, phi)
                rows[o_row] = [kx * phi, 0.0, kz * phi]
            unreach = not self._inside_own(pts[joint_slot], pts[o_joint], table, latx, latz)
            # Still apart (both legs at the end of their swing, e.g. a leap):
            # alternate a few more swings of each toward the other.
            legs = (
                (pivot_slot, joint_slot, moved, row, o_joint, reach[side]),
                (o_pivot, o_joint, o_moved, o_row, joint_slot, o_reach),
            )
            for k in range(2 * EXTRA_ALTERNATIONS):
                if not unreach:
                    break
                pv, jt, mv, rw, toward, rch = legs[k % 2]
                phi, kx, kz, _ = swing_angle(pts[pv], pts[jt], region, OwnRegion(pts[toward], table, latx, latz), None, rch)
                if phi != 0.0:
                    rotate_about(pts, mv, pts[pv], kx, kz, phi)
                    rows[rw] = _compose_rotvec([kx * phi, 0.0, kz * phi], rows.get(rw))
                unreach = not self._inside_own(pts[joint_slot], pts[o_joint], table, latx, latz)
        return rows, unreach

    def _clamp_reach(
        self, pts: list[list[float]], li: int, lat: tuple[float, float]
    ) -> list[tuple[int, list[float]]]:
        """Swing each leg's joint at level ``li`` that is beyond its reach back toward its hip.

        The smallest swing about the pivot (hip or knee) that brings the
        joint's floor point, moving straight toward the hip's, within R(θ).
        R does not move with the legs, so this is a projection of each frame
        on its own, and of the two ways round it takes the smaller (keeping
        to the one nearer the previous frame, as the E/K swing does, was
        tried: it held the Bandai walk's ankle on a far branch until it
        jumped 0.28 m).
        A shank is not carried through a straight knee; what it still lacks
        is made up by swinging the straight leg at the hip. Moves ``pts`` in
        place; returns the rotation vectors by row, in the order applied.
        """
        _, sides = _LEVELS[li]
        ops = []
        for s in "lr":
            pivot_slot, joint_slot, moved, row = sides[s]
            reach = self._reach_now[li][s]
            assert reach is not None  # called only with the reach on
            joint = pts[joint_slot]
            if _reach_excess(joint, reach) <= START_TOL_M:
                continue
            phi, kx, kz, short = self._toward_hip(pts[pivot_slot], joint, reach)
            whole = phi * self._reach_share
            if li == 1 and whole != 0.0:
                phi = _straight_limit(pts[HIP[s]], pts[KNEE[s]], joint, kx, kz, whole, (-lat[1], lat[0]))
            else:
                phi = whole
            if phi != 0.0:
                rotate_about(pts, moved, pts[pivot_slot], kx, kz, phi)
                ops.append((row, [kx * phi, 0.0, kz * phi]))
            self._reach_swung = True
            # cut short (straight knee, or a share): what is still lacking, at the hip
            if li == 1 and (short or phi != whole or self._reach_share < 1.0) and _reach_excess(joint, reach) > INSIDE_TOL_M:
                # the knee went straight first: swing the whole leg at the hip
                hip_moved, hip_row = _LEVELS[0][1][s][2], _LEVELS[0][1][s][3]
                phi, kx, kz, _ = self._toward_hip(pts[HIP[s]], joint, reach)
                phi *= self._reach_share
                if phi != 0.0:
                    phi = self._keep_knees_in(pts, s, kx, kz, phi, lat)
                if phi != 0.0:
                    rotate_about(pts, hip_moved, pts[HIP[s]], kx, kz, phi)
                    ops.append((hip_row, [kx * phi, 0.0, kz * phi]))
        return ops

    def _keep_knees_in(
        self, pts: list[list[float]], side: str, kx: float, kz: float, phi: float, lat: tuple[float, float]
    ) -> float:
        """``phi`` (a swing of ``side``'s thigh, rad) cut short, if it would take the knees apart
        beyond E, to the largest share that keeps them within it (the knees' level is done)."""
        table = self._tables["knee"]
        other = pts[KNEE["r" if side == "l" else "l"]]

        def inside(angle: float) -> bool:
            knee = [pts[KNEE[side]][:]]
            rotate_about(knee, (0,), pts[HIP[side]], kx, kz, angle)
            return self._inside_own(knee[0], other, table, lat[0], lat[1])

        if inside(phi) or not inside(0.0):
            return phi if inside(phi) else 0.0
        a, b = 0.0, 1.0
        for _ in range(ARC_BISECTIONS):
            m = 0.5 * (a + b)
            a, b = (m, b) if inside(m * phi) else (a, m)
        return a * phi

    @staticmethod
    def _toward_hip(pivot: list[float], joint: list[float], reach: HipReach) -> tuple[float, float, float, bool]:
        """The smallest swing about ``pivot`` moving ``joint``'s floor point straight toward its hip's
        until within its reach: (angle rad, axis x, axis z, whether the bone is too short to)."""
        wx, wz = joint[0] - reach.cx, joint[2] - reach.cz
        n = math.hypot(wx, wz)
        if n < 1e-12:
            return 0.0, 0.0, 0.0, False
        return _swing_along(pivot, joint, None, None, None, -wx / n, -wz / n, 0.0, reach)

    def _reach_args(self, pts: list[list[float]], lat: tuple[float, float]) -> tuple[_ReachArgs, _ReachArgs]:
        """``swing_angle``'s reach argument per level (knee, ankle) and side, for the pose ``pts``
        (None: reach not used). The hips never move in a frame, so one frame shares them."""
        if self._reach is None:
            return {"l": None, "r": None}, {"l": None, "r": None}
        hl, hr = pts[HIP["l"]], pts[HIP["r"]]
        knee, ankle = self._reach["knee"], self._reach["ankle"]
        return (
            {"l": HipReach(hl[0], hl[2], knee["l"], lat[0], lat[1]),
             "r": HipReach(hr[0], hr[2], knee["r"], lat[0], lat[1])},
            {"l": HipReach(hl[0], hl[2], ankle["l"], lat[0], lat[1]),
             "r": HipReach(hr[0], hr[2], ankle["r"], lat[0], lat[1])},
        )

    def _jump_m(self, pts: list[list[float]], raw: list[list[float]], slots: tuple[int, ...]) -> float:
        """Largest move of ``slots`` from the previous corrected pose beyond their raw move, metres."""
        prev = self._prev
        assert prev is not None  # called only after a first frame
        worst = 0.0
        for k in slots:
            moved = math.dist(pts[k], prev[k]) - math.dist(raw[k], prev[k])
            worst = max(worst, moved)
        return worst

    def _handoff(
        self,
        pts: list[list[float]],
        raw: list[list[float]],
        li: int,
        side: str,
        region: Ellipse,
        lat: tuple[float, float],
        carry: dict[int, list[float]],
    ) -> tuple[list[list[float]], dict[int, list[float]], bool]:
        """Swing the new target ``side`` while the let-go leg's rotation (``carry``) eases out.

        ``carry`` maps the let-go leg's rotation row to its world rotation
        vector (rad) about its pivot. Each frame the carried angle eases by as
        much as moves that leg's farthest joint ``HANDOFF_SHARE`` as far as
        the fastest raw joint moved this frame (metres), so the easing itself
        returns the leg to its raw pose no faster than the motion moves; it
        is kept whole if easing would leave the pair apart. When the new
        target alone cannot get the pair inside, the let-go leg is swung
        again (``_swing_level``) and the carry takes that swing on, to ease
        out in later frames. Returns the moved pose, the rotation vectors by
        row, and whether the pair stayed apart.
        """
        sides = _LEVELS[li][1]
        pivot_of = {sides[s][3]: (sides[s][0], sides[s][2]) for s in "lr"}
        assert self._prev_raw is not None  # a hand-off runs only after a first frame
        budget = _leg_step_m(raw, self._prev_raw)
        best = None
        for keep_whole in (False, True):
            trial = _copy_below(pts, _BOTH_BELOW[li])
            eased_rows = {}
            for r, v in carry.items():
                pivot, moved = pivot_of[r]
                ang = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
                if not keep_whole:
                    lever = max(math.dist(pts[k], pts[pivot]) for k in moved)
                    ang_new = max(0.0, ang - HANDOFF_SHARE * budget / max(lever, 1e-6))
                    v = [c * ang_new / ang for c in v] if ang > 0.0 else v
                    ang = ang_new
                if ang > 0.0:
                    _rotate_rotvec(trial, moved, trial[pivot], v)
                    eased_rows[r] = v
            rows, unreach = self._swing_level(trial, li, side, region, lat)
            for r, v in eased_rows.items():
                rows[r] = _compose_rotvec(rows[r], v) if r in rows else v
            if best is None or (unreach < best[2]):
                best = (trial, rows, unreach)
            if not unreach:
                break
        assert best is not None  # the loop runs at least once
        trial, rows, unreach = best
        self._carry[li] = {r: rows[r] for r in carry if r in rows}
        return trial, rows, unreach

    def _ease_dropped(
        self, pts: list[list[float]], raw: list[list[float]], li: int, side: str, region: Ellipse,
        lat: tuple[float, float], carry: dict[int, list[float]],
        trial: list[list[float]], rows: dict[int, list[float]], unreach: bool,
    ) -> tuple[list[list[float]], dict[int, list[float]], bool]:
        """``ease_release``: the level's swing (``trial``, ``rows``, ``unreach``) again as a hand-off
        (``_handoff``) carrying, besides ``carry``, each row the previous frame's swing had and
        ``rows`` lacks, where that ends no less inside; else the swing as it was (and the carry)."""
        dropped = {r: v for r, v in self._rows[li].items() if r not in rows and r not in carry}
        if not dropped:
            return trial, rows, unreach
        kept_carry = self._carry[li]
        eased = self._handoff(pts, raw, li, side, region, lat, {**carry, **dropped})
        if eased[2] <= unreach:
            return eased
        self._carry[li] = kept_carry
        return trial, rows, unreach

    def _frame(self, pts: list[list[float]], lat: tuple[float, float], raw: list[list[float]]) -> _FrameOut:
        """Correct ``pts`` (11 [x, y, z] lists, a copy of ``raw``) in place; returns rotvecs, needed, unreachable."""
        latx, latz = lat
        pelx = 0.5 * (pts[HIP["l"]][0] + pts[HIP["r"]][0])
        pelz = 0.5 * (pts[HIP["l"]][2] + pts[HIP["r"]][2])
        rotvec = [[0.0, 0.0, 0.0] for _ in range(4)]
        ops: list[tuple[int, list[float]]] = []  # every rotation by row, in the order applied
        unreachable = [False, False]
        needed = False
        prev = self._prev if self._use_previous else None
        self._reach_now = self._reach_args(pts, lat)
        for li, (level, sides) in enumerate(_LEVELS):
            table = self._tables[level]
            (pv_l, j_l, _, _), (pv_r, j_r, _, _) = sides["l"], sides["r"]
            if self._reach is not None:
                # each joint into its own reach first; the E/K swings below keep to it where they can
                clamped = self._clamp_reach(pts, li, lat)
                ops += clamped
                needed = needed or bool(clamped)
            jl, jr = pts[j_l], pts[j_r]
            dx, dz = jl[0] - jr[0], jl[2] - jr[2]
            above_l, above_r = jl[1] > pts[pv_l][1] + START_TOL_M, jr[1] > pts[pv_r][1] + START_TOL_M
            outside = above_l or above_r or math.hypot(dx, dz) > table(body_theta(dx, dz, latx, latz)) + START_TOL_M
            side = self._target[li]
            carry = self._carry[li]
            if not outside and (side is None or prev is None) and not carry:
                self._target[li] = None
                self._rows[li] = {}
                continue
            if side is None:
                if above_l != above_r:
                    side = "l" if above_l else "r"
                elif self.lifted_first and abs(jl[1] - jr[1]) > self.lift_margin_m:
                    side = "l" if jl[1] > jr[1] else "r"
                else:
                    far_l = math.hypot(jl[0] - pelx, jl[2] - pelz) >= math.hypot(jr[0] - pelx, jr[2] - pelz)
                    side = "l" if far_l else "r"
            elif self.lift_handoff and not carry and prev is not None and self._prev_raw is not None:
                # A running correction hands over to the other leg when that
                # foot is lifted clear of this one (raw ankle heights): the
                # planted foot is not swung after a kick.
                other = "r" if side == "l" else "l"
                if raw[ANKLE[other]][1] > raw[ANKLE[side]][1] + self.lift_margin_m:
                    carry = {r: v for r, v in self._rows[li].items() if r != sides[other][3]}
                    side = other
            if prev is None:
                region = region_from_pair(jl[0], jl[2], jr[0], jr[2], latx, latz, table)
            else:
                pl, pr = prev[j_l], prev[j_r]
                region = region_from_pair(pl[0], pl[2], pr[0], pr[2], *self._prev_lat, table)
            both = _BOTH_BELOW[li]
            if carry:
                trial, rows, unreach = self._handoff(pts, raw, li, side, region, lat, carry)
            else:
                trial = _copy_below(pts, both)
                rows, unreach = self._swing_level(trial, li, side, region, lat)
            if self._switch_target and prev is not None and not carry:
                # Continuity: when the chosen target cannot get the pair in,
                # or gets it in only by a jump, try the other leg as target
                # and keep whichever ends in with the smaller jump.
                jump = self._jump_m(trial, pts, both)
                if unreach or jump > self.jump_tol_m:
                    alt = _copy_below(pts, both)
                    other = "r" if side == "l" else "l"
                    alt_rows, alt_unreach = self._swing_level(alt, li, other, region, lat)
                    if (alt_unreach, self._jump_m(alt, pts, both)) < (unreach, jump):
                        trial, rows, unreach, side = alt, alt_rows, alt_unreach, other
            if self.ease_release and prev is not None:
                trial, rows, unreach = self._ease_dropped(pts, raw, li, side, region, lat, carry, trial, rows, unreach)
            self._rows[li] = rows
            if not outside and not rows:  # a continued correction has let go
                self._target[li] = None
                continue
            needed = True
            self._target[li] = side if (self._sticky and rows) else None
            for j in both:
                pts[j] = trial[j]
            for r, v in rows.items():
                rotvec[r] = v
            ops += rows.items()
            unreachable[li] = unreach
        if self._reach_swung and ops:  # E/K rows alone are assigned as they are, above
            rotvec = _canonical_rows(ops)
        return rotvec, needed, unreachable

    def _frame_steady(
        self, pts: list[list[float]], lat: tuple[float, float], raw: list[list[float]]
    ) -> _FrameOut:
        """``_frame``, with the reach swings cut to a share where in full they would move a leg
        joint farther from the previous corrected pose than the largest raw knee or ankle step
        so far (since ``reset``; ``_raw_max_step``).

        The reach is a projection of each frame on its own, and the E/K swings follow it: on
        the Daz kick, the knee coming back within its reach let the thigh go while the foot,
        0.39 m beyond its own, was swung in by the shank alone: a 0.28 m step (raw: 0.05 m).
        Shares 1, 3/4, ... 0 are tried in turn (from the same state); the first within that
        budget is kept, else the one with the smallest step. A frame with no reach swing at
        share 1 does not depend on the share and is not tried again.
        """
        self._reach_share, self._reach_swung = 1.0, False
        if self._reach is None or self._prev is None or self._prev_raw is None or not self._use_previous:
            return self._frame(pts, lat, raw)
        state = self._save_state()
        start = [p[:] for p in pts]
        out = self._frame(pts, lat, raw)
        jump = _leg_step_m(pts, self._prev)
        if jump <= self._raw_max_step or not self._reach_swung:
            return out
        best = (jump, [p[:] for p in pts], out, self._save_state())
        for share in REACH_SHARES[1:]:
            self._restore_state(state)
            self._reach_share, self._reach_swung = share, False
            trial = [p[:] for p in start]
            out = self._frame(trial, lat, raw)
            jump = _leg_step_m(trial, self._prev)
            if jump < best[0]:
                best = (jump, trial, out, self._save_state())
            if jump <= self._raw_max_step:
                break
        jump, trial, out, kept = best
        self._restore_state(kept)
        pts[:] = trial
        self._reach_share = 1.0
        return out

    def _save_state(self) -> _State:
        """A copy of what ``_frame`` changes in the corrector (targets, rotations, carries); the
        per-level dicts are replaced by ``_frame``, never changed in place, so the lists suffice."""
        return [*self._target], [*self._rows], [*self._carry]

    def _restore_state(self, state: _State) -> None:
        self._target, self._rows, self._carry = [*state[0]], [*state[1]], [*state[2]]

    def step(self, positions_m: np.ndarray) -> FrameCorrection:
        """Correct one pose (11, 3), metres; remembers it for the next call."""
        raw = checked_pose(positions_m).tolist()
        pts = [p[:] for p in raw]
        lat = _lateral(pts, self._prev_lat)
        if self._prev_raw is not None:
            self._raw_max_step = max(self._raw_max_step, _leg_step_m(raw, self._prev_raw))
        rotvec, needed, unreachable = self._frame_steady(pts, lat, raw)
        self._prev, self._prev_lat, self._prev_raw = pts, lat, raw
        return FrameCorrection(np.array(pts), np.array(rotvec), needed, np.array(unreachable))

    def correct(self, lower: LowerBody) -> CorrectionResult:
        """Correct a clip from a fresh state; equals stepping every frame in order.

        Frames inside K at both levels (no joint above its pivot, and each
        joint within its reach where the profile has one), with no correction
        running on from the frame before, are found vectorised and copied
        through untouched; only the others run the per-frame step.
        """
        self.reset()
        raw = lower.positions_m
        f = raw.shape[0]
        lateral, _ = heading_frames(raw, MIN_HIP_WIDTH_M)
        flagged = np.zeros(f, dtype=bool)
        for level, sides in _LEVELS:
            (pv_l, j_l, _, _), (pv_r, j_r, _, _) = sides["l"], sides["r"]
            excess = separation_excess_batch(raw, j_l, j_r, lateral, self.profile.level(level))
            flagged |= excess > 0.0
            flagged |= (raw[:, j_l, 1] > raw[:, pv_l, 1]) | (raw[:, j_r, 1] > raw[:, pv_r, 1])
            if self._reach is not None:
                reach = self.profile.level(level).reach
                assert reach is not None  # self._reach is built only when both levels have it
                for s, j in (("l", j_l), ("r", j_r)):
                    # a margin: the stream's scalar test may differ in the last bit, and a
                    # frame stepped that needed nothing comes out untouched all the same
                    flagged |= reach_excess_batch(raw, j, HIP[s], lateral, reach, s) > -1e-9
        out = raw.copy()
        rotvec = np.zeros((f, 4, 3))
        needed = np.zeros(f, dtype=bool)
        unreachable = np.zeros((f, 2), dtype=bool)
        # The vectorised heading only flags frames; stepped frames take the
        # stream's own scalar lateral, so that batch equals stream to the bit
        # (K_{τ−1} feeds back, and a last-bit difference can grow to mm).
        lat2 = [tuple(v) for v in lateral[:, [0, 2]].tolist()]
        raw_list = raw.tolist()
        # the running largest raw step, as the stream keeps it over every frame, stepped or not
        raw_max = [0.0] * f
        for j in range(1, f):
            raw_max[j] = max(raw_max[j - 1], _leg_step_m(raw_list[j], raw_list[j - 1]))

        def lat_at(j: int) -> tuple[float, float]:
            return _lateral(raw_list[j], lat2[j - 1] if j > 0 else (1.0, 0.0))

        starts = np.flatnonzero(flagged).tolist()
        k, i = 0, (starts[0] if starts else f)
        # the frame stepped just before, if any
        last_i, last_lat = -1, (1.0, 0.0)
        last_pts: list[list[float]] = []
        while i < f:
            if i > 0:
                if last_i == i - 1:  # the same values as out[i - 1] and lat_at(i - 1)
                    self._prev, self._prev_lat = last_pts, last_lat
                else:
                    self._prev, self._prev_lat = out[i - 1].tolist(), lat_at(i - 1)
                self._prev_raw = raw_list[i - 1]
            pts = out[i].tolist()
            lat = lat_at(i)
            self._raw_max_step = raw_max[i]
            rv, nd, un = self._frame_steady(pts, lat, raw_list[i])
            last_i, last_pts, last_lat = i, pts, lat
            out[i] = pts
            rotvec[i] = rv
            needed[i] = nd
            unreachable[i] = un
            if self._target != [None, None]:
                # a correction running on: the next frame must be stepped too (per-frame's as well:
                # its target and rows were dropped here, and the batch differed from the stream by
                # up to 19 cm on the jete)
                i += 1
                continue
            while k < len(starts) and starts[k] <= i:
                k += 1
            if k == len(starts):
                break
            self._target, self._rows, self._carry = [None, None], [{}, {}], [{}, {}]
            i = starts[k]
        if f:
            self._prev, self._prev_lat, self._prev_raw = out[-1].tolist(), lat_at(f - 1), raw_list[-1]
            self._raw_max_step = raw_max[-1]
        return CorrectionResult(self.name, out, rotvec, needed, unreachable)
