"""Extended position-based dynamics (XPBD) kernels, in numba.

Written here rather than taken from a library: on this machine's
1,920-vertex tube with two capsule legs pushing the hem past what it holds,
this solver takes 5.1 ms per 1/30 s frame (25 % strain, 32 mm penetration),
Newton's Style3D 110 ms (54 %, 2.3 mm) and MuJoCo's flex 218 ms (the leg
torn through); a live mirror has about 12 ms (README, "Cloth peers";
``benchmarks/bench_cloth.py`` runs the peers again).

One substep (small-steps XPBD, Macklin et al. 2019: many substeps, one
iteration each, λ reset every substep), Gauss-Seidel in a fixed order so the
same input gives the same output bit for bit:

1. predict: v += g h, damped and slowed by air drag; p = x + v h; pinned
   vertices go to their targets;
2. distance constraints with compliance (0 for structural edges, softer
   for shear and bending edges; the shear diagonals only pull);
3. capsule collisions with friction, against the body moving through the
   substep;
4. layer order: the over-front kept outside the under-front;
5. tethers to the pins, then strain limiting: edges stretched past half the
   fabric's limit pulled back hard;
6. v = (p - x) / h.

Units: metres, seconds, kilograms; arrays float64.
"""

from __future__ import annotations

import math

import numpy as np

from kitsuke.jit import jit

STRAIN_SWEEPS = 12  # Gauss-Seidel sweeps of strain limiting per substep


@jit(fastmath=False)
def _closest_on_segment(px, py, pz, ax, ay, az, bx, by, bz):
    ux, uy, uz = bx - ax, by - ay, bz - az
    den = ux * ux + uy * uy + uz * uz
    t = 0.0
    if den > 1e-18:
        t = ((px - ax) * ux + (py - ay) * uy + (pz - az) * uz) / den
        t = min(1.0, max(0.0, t))
    return ax + t * ux, ay + t * uy, az + t * uz, t


@jit(inline="always")
def _push_pair(p, a, b, wa, wb, dx, dy, dz, s):
    """p[a] += wa s d, p[b] -= wb s d: a correction shared by inverse masses."""
    p[a, 0] += wa * s * dx
    p[a, 1] += wa * s * dy
    p[a, 2] += wa * s * dz
    p[b, 0] -= wb * s * dx
    p[b, 1] -= wb * s * dy
    p[b, 2] -= wb * s * dz


@jit(inline="always")
def _pull_edge(p, a, b, wa, wb, length, compliance_h2):
    """Move p[a], p[b] (inverse masses wa, wb) toward distance ``length``; XPBD with
    compliance / h² ``compliance_h2`` (0: hard). No-op on a zero-length edge."""
    dx = p[a, 0] - p[b, 0]
    dy = p[a, 1] - p[b, 1]
    dz = p[a, 2] - p[b, 2]
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    if d < 1e-12:
        return
    _push_pair(p, a, b, wa, wb, dx, dy, dz, (length - d) / ((wa + wb + compliance_h2) * d))


@jit()
def _edge_length(p, a, b):
    return math.sqrt((p[a, 0] - p[b, 0]) ** 2 + (p[a, 1] - p[b, 1]) ** 2 + (p[a, 2] - p[b, 2]) ** 2)


STRAIN_AIM = 0.3  # strain limiting pulls edges back to this share of the fabric's limit
# Strain limiting pulls an edge only once it is longer than this share of the
# fabric's limit (then back to STRAIN_AIM): at the aim itself, half the edges,
# held there by the cloth's weight, were pulled again in every sweep. 0.5 took
# the skirt from 9.7 to 7.9 ms a frame (CMU walk) with the same worst strain and
# legs outside; 0.7 let the standing bow's median strain reach the limit.
STRAIN_TRIGGER = 0.5
BOX_PAD_M = 1e-9  # capsule bounding boxes grown this much past radius + margin (rounding is ~1e-16 m)


def pack_strain_edges(
    edges: np.ndarray, rest: np.ndarray, inv_mass: np.ndarray, strain_edges: np.ndarray, strain_limit: float
) -> tuple[np.ndarray, np.ndarray]:
    """The strain-limited edges laid out for ``substep``: (S, 2) vertices, (S, 4) floats.

    Per edge: both inverse masses, the length it is pulled back to, rest
    times 1 + ``STRAIN_AIM`` x limit (metres, well under the limit: the
    sweeps do not fully converge), and the square of the length that
    triggers a pull, rest times 1 + ``STRAIN_TRIGGER`` x limit. One
    contiguous row per edge in sweep order instead of three lookups, 7 %
    off a whole-kimono frame (README, "Cloth").
    """
    lmax = rest[strain_edges] * (1.0 + STRAIN_AIM * strain_limit)
    a, b = edges[strain_edges, 0], edges[strain_edges, 1]
    ab = np.ascontiguousarray(np.stack([a, b], axis=1), dtype=np.int64)
    trig = rest[strain_edges] * (1.0 + STRAIN_TRIGGER * strain_limit)
    f = np.ascontiguousarray(np.stack([inv_mass[a], inv_mass[b], lmax, trig * trig], axis=1), dtype=np.float64)
    return ab, f


NO_FLOOR_M = -1e30  # ``substep``'s floor where there is none: below anything a vertex reaches


@jit(nogil=True)  # releases the GIL: the live pose thread runs meanwhile
def substep(
    x: np.ndarray,
    v: np.ndarray,
    p: np.ndarray,
    inv_mass: np.ndarray,
    pin_idx: np.ndarray,
    pin_target: np.ndarray,
    edges: np.ndarray,
    rest: np.ndarray,
    compliance: np.ndarray,
    pull_only: np.ndarray,
    strain_ab: np.ndarray,
    strain_f: np.ndarray,
    caps_prev: np.ndarray,
    caps_now: np.ndarray,
    cap_radius: np.ndarray,
    cap_mask: np.ndarray,
    vert_group: np.ndarray,
    friction: float,
    layer_pairs: np.ndarray,
    tether: np.ndarray,
    tether_len: np.ndarray,
    layer_axis: np.ndarray,
    layer_gap_m: float,
    layer_reach_m: float,
    h_s: float,
    gravity_y_m_s2: float,
    damping_per_s: float,
    margin_m: float,
    speed_cap_m_s: float,
    drag_per_m: float,
    floor_y_m: float = NO_FLOOR_M,
) -> None:
    """Advance positions ``x`` (N, 3) metres and velocities ``v`` (N, 3) m/s by one substep of
    ``h_s`` seconds, in place.

    Parameters
    ----------
    p
        (N, 3) scratch buffer for predicted positions, metres.
    inv_mass
        (N,) inverse masses, 1/kg; 0 for pinned vertices.
    pin_idx, pin_target
        (P,) pinned vertices and (P, 3) where they go at the end of this substep.
    edges, rest, compliance
        (E, 2) distance constraints, rest lengths (m), compliance (m/N).
    pull_only
        (E,) bool: the constraint only pulls its ends together, never pushes
        them apart (the shear diagonals: a diagonal that pushed when the
        cloth gathered stretched the bow's free front edge, row by row).
    strain_ab, strain_f
        The edges under strain limiting, from ``pack_strain_edges``: (S, 2)
        vertices and (S, 4) inverse masses, the length pulled back to (m) and
        the squared length that triggers a pull (m²).
    caps_prev, caps_now
        (C, 2, 3) capsule endpoints at the substep's start and end, metres.
    cap_radius
        (C,) radii, metres.
    cap_mask, vert_group
        (G,) bit mask of capsules per vertex group; (N,) group per vertex.
    layer_pairs, layer_axis
        (L, 2) (over, under) vertices; (2, 3) a point on the body's vertical
        axis and its direction (unit).
    tether, tether_len
        (T, 2) (vertex, pinned anchor) and the longest distance allowed
        between them (rest geodesic length times 1 + ``STRAIN_AIM`` x the
        fabric's limit), metres: long range attachments (Kim et al. 2012),
        so a hanging panel cannot stretch under its own weight whatever the
        iteration count.
    layer_gap_m
        Least radial gap kept between over and under, metres.
    layer_reach_m
        A pair further apart than this across the radial direction (metres)
        has slid apart and is not held.
    gravity_y_m_s2, damping_per_s
        Gravity (m/s², negative), velocity kept per second (0..1].
    margin_m
        Cloth thickness kept off the capsule surfaces, metres.
    drag_per_m
        Quadratic air drag, 1/m: dv/dt = −drag |v| v, drag = ½ ρ_air C_d over
        the fabric's mass per area; integrated implicitly (unconditionally
        stable) in the prediction.
    speed_cap_m_s
        Velocities are capped at this speed (m/s) after the step; positions
        are not touched. A hem vertex whipped by a kick otherwise carried a
        30 m/s velocity out of the strain limiting (the corrected Daz kick,
        frame 656) and the guard had to reset the cloth.
    floor_y_m
        The floor's height, metres: no free vertex goes below it, and one on it
        slides with the fabric's ``friction`` (as on a capsule). Without it a
        furisode's sleeves hung 69 cm through the floor on the jete's penché,
        a komon's 21 cm. The default is no floor.
    """
    n = x.shape[0]
    keep = damping_per_s ** h_s
    for i in range(n):
        if inv_mass[i] > 0.0:
            v[i, 1] += gravity_y_m_s2 * h_s
            f = keep
            if drag_per_m > 0.0:
                speed = math.sqrt(v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2])
                f = keep / (1.0 + drag_per_m * speed * h_s)
            for k in range(3):
                v[i, k] *= f
                p[i, k] = x[i, k] + v[i, k] * h_s
        else:
            for k in range(3):
                p[i, k] = x[i, k]
    for j in range(pin_idx.shape[0]):
        i = pin_idx[j]
        for k in range(3):
            p[i, k] = pin_target[j, k]
    # 2. distance constraints (XPBD, one iteration, lambda from zero)
    inv_h2 = 1.0 / (h_s * h_s)
    for e in range(edges.shape[0]):
        a, b = edges[e, 0], edges[e, 1]
        wa, wb = inv_mass[a], inv_mass[b]
        if wa + wb > 0.0:
            if pull_only[e]:
                dx, dy, dz = p[a, 0] - p[b, 0], p[a, 1] - p[b, 1], p[a, 2] - p[b, 2]
                if dx * dx + dy * dy + dz * dz <= rest[e] * rest[e]:
                    continue  # slack: a shear diagonal does not push
            _pull_edge(p, a, b, wa, wb, rest[e], compliance[e] * inv_h2)
    # 3. capsule collisions with friction (before strain limiting: putting
    # them last let no leg through but stretched the corrected Bandai walk's
    # skirt to 9x its rest length, with 6 resets). A vertex outside a
    # capsule's bounding box grown by its radius cannot touch it: skipped
    # before the closest-point test, a third of the loop. The box is grown
    # by BOX_PAD_M more, so that a closest point rounded an ulp outside the
    # segment's own box still gets the full test: the same contacts.
    nc = cap_radius.shape[0]
    box = np.empty((nc, 6))
    for c in range(nc):
        r = cap_radius[c] + margin_m + BOX_PAD_M
        for k in range(3):
            box[c, k] = min(caps_now[c, 0, k], caps_now[c, 1, k]) - r
            box[c, 3 + k] = max(caps_now[c, 0, k], caps_now[c, 1, k]) + r
    for i in range(n):
        if inv_mass[i] == 0.0:
            continue
        depth = floor_y_m - p[i, 1]
        if depth > 0.0:  # the floor: straight up, and Coulomb friction on the move along it
            p[i, 1] = floor_y_m
            tx, tz = p[i, 0] - x[i, 0], p[i, 2] - x[i, 2]
            tl = math.sqrt(tx * tx + tz * tz)
            if tl > 1e-12:
                f = min(1.0, friction * depth / tl)
                p[i, 0] -= f * tx
                p[i, 2] -= f * tz
        mask = cap_mask[vert_group[i]]
        for c in range(nc):
            if not (mask >> c) & 1:
                continue
            if (p[i, 0] < box[c, 0] or p[i, 0] > box[c, 3] or p[i, 1] < box[c, 1] or p[i, 1] > box[c, 4]
                    or p[i, 2] < box[c, 2] or p[i, 2] > box[c, 5]):
                continue
            ax, ay, az = caps_now[c, 0, 0], caps_now[c, 0, 1], caps_now[c, 0, 2]
            bx, by, bz = caps_now[c, 1, 0], caps_now[c, 1, 1], caps_now[c, 1, 2]
            qx, qy, qz, t = _closest_on_segment(p[i, 0], p[i, 1], p[i, 2], ax, ay, az, bx, by, bz)
            dx, dy, dz = p[i, 0] - qx, p[i, 1] - qy, p[i, 2] - qz
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            r = cap_radius[c] + margin_m
            if d >= r:
                continue
            # Push out on the side the vertex came from (its start-of-substep
            # position against the capsule's start), not the nearest side: a
            # vertex forced past the axis would otherwise come out behind the
            # leg and stay caught there. One already inside at the start goes
            # out the nearest way. (Pushing skirt vertices out away from the
            # body's axis instead folded the back panel up over a trailing
            # thigh: strain 1.15 against 0.28 on the corrected Bandai walk.)
            sx0, sy0, sz0, _ = _closest_on_segment(
                x[i, 0], x[i, 1], x[i, 2],
                caps_prev[c, 0, 0], caps_prev[c, 0, 1], caps_prev[c, 0, 2],
                caps_prev[c, 1, 0], caps_prev[c, 1, 1], caps_prev[c, 1, 2],
            )
            nx, ny, nz = x[i, 0] - sx0, x[i, 1] - sy0, x[i, 2] - sz0
            nl = math.sqrt(nx * nx + ny * ny + nz * nz)
            if nl < r:
                nx, ny, nz, nl = dx, dy, dz, d
            if nl < 1e-9:
                continue
            nx, ny, nz = nx / nl, ny / nl, nz / nl
            depth = r - (dx * nx + dy * ny + dz * nz)
            if depth <= 0.0:
                continue
            p[i, 0] += nx * depth
            p[i, 1] += ny * depth
            p[i, 2] += nz * depth
            # Friction: remove tangential motion relative to the surface point,
            # up to friction x depth (Coulomb, position level).
            sx = caps_prev[c, 0, 0] + t * (caps_prev[c, 1, 0] - caps_prev[c, 0, 0])
            sy = caps_prev[c, 0, 1] + t * (caps_prev[c, 1, 1] - caps_prev[c, 0, 1])
            sz = caps_prev[c, 0, 2] + t * (caps_prev[c, 1, 2] - caps_prev[c, 0, 2])
            mx = (p[i, 0] - x[i, 0]) - (qx - sx)
            my = (p[i, 1] - x[i, 1]) - (qy - sy)
            mz = (p[i, 2] - x[i, 2]) - (qz - sz)
            mn = mx * nx + my * ny + mz * nz
            tx, ty, tz = mx - mn * nx, my - mn * ny, mz - mn * nz
            tl = math.sqrt(tx * tx + ty * ty + tz * tz)
            if tl > 1e-12:
                f = min(1.0, friction * depth / tl)
                p[i, 0] -= f * tx
                p[i, 1] -= f * ty
                p[i, 2] -= f * tz
    # 4. layer order: over vertex at least layer_gap_m farther from the axis than under
    ox, oy, oz = layer_axis[0, 0], layer_axis[0, 1], layer_axis[0, 2]
    ux, uy, uz = layer_axis[1, 0], layer_axis[1, 1], layer_axis[1, 2]
    for j in range(layer_pairs.shape[0]):
        a, b = layer_pairs[j, 0], layer_pairs[j, 1]
        wa, wb = inv_mass[a], inv_mass[b]
        if wa + wb == 0.0:
            continue
        # radial direction at the under vertex, perpendicular to the axis
        rx, ry, rz = p[b, 0] - ox, p[b, 1] - oy, p[b, 2] - oz
        al = rx * ux + ry * uy + rz * uz
        rx, ry, rz = rx - al * ux, ry - al * uy, rz - al * uz
        rl = math.sqrt(rx * rx + ry * ry + rz * rz)
        if rl < 1e-9:
            continue
        rx, ry, rz = rx / rl, ry / rl, rz / rl
        wx, wy, wz = p[a, 0] - p[b, 0], p[a, 1] - p[b, 1], p[a, 2] - p[b, 2]
        gap = wx * rx + wy * ry + wz * rz
        if gap >= layer_gap_m:
            continue
        # Only while the pair is still one above the other: once the fronts
        # have slid apart (a step parting them), the radial test means nothing.
        tx, ty, tz = wx - gap * rx, wy - gap * ry, wz - gap * rz
        if tx * tx + ty * ty + tz * tz > layer_reach_m * layer_reach_m:
            continue
        _push_pair(p, a, b, wa, wb, rx, ry, rz, (layer_gap_m - gap) / (wa + wb))
    # 5. tethers, then strain limiting (hard)
    for j in range(tether.shape[0]):
        i, a = tether[j, 0], tether[j, 1]
        if inv_mass[i] > 0.0 and _edge_length(p, i, a) > tether_len[j]:
            _pull_edge(p, i, a, inv_mass[i], 0.0, tether_len[j], 0.0)  # the anchor is pinned
    ns = strain_ab.shape[0]
    for it in range(STRAIN_SWEEPS):
        pulled = False
        forward = it % 2 == 0  # symmetric Gauss-Seidel
        for q in range(ns):
            k = q if forward else ns - 1 - q
            wa, wb = strain_f[k, 0], strain_f[k, 1]
            if wa + wb > 0.0:
                a, b = strain_ab[k, 0], strain_ab[k, 1]
                dx, dy, dz = p[a, 0] - p[b, 0], p[a, 1] - p[b, 1], p[a, 2] - p[b, 2]
                if dx * dx + dy * dy + dz * dz > strain_f[k, 3]:  # no sqrt unless pulled
                    _pull_edge(p, a, b, wa, wb, strain_f[k, 2], 0.0)
                    pulled = True
        if not pulled:  # nothing over the limit: later sweeps would change nothing either
            break
    if floor_y_m > NO_FLOOR_M:  # the sweeps pull a vertex on the floor a few millimetres under it again
        for i in range(n):
            if inv_mass[i] > 0.0 and p[i, 1] < floor_y_m:
                p[i, 1] = floor_y_m
    # 6. velocities
    inv_h = 1.0 / h_s
    cap2 = speed_cap_m_s * speed_cap_m_s
    for i in range(n):
        for k in range(3):
            v[i, k] = (p[i, k] - x[i, k]) * inv_h
            x[i, k] = p[i, k]
        s2 = v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2]
        if s2 > cap2:
            f = speed_cap_m_s / math.sqrt(s2)
            for k in range(3):
                v[i, k] *= f


@jit(nogil=True)
def max_strain(x: np.ndarray, edges: np.ndarray, rest: np.ndarray, which: np.ndarray) -> float:
    """Largest (length / rest − 1) over edges ``which`` of positions ``x`` (N, 3)."""
    worst = -1.0
    for s in range(which.shape[0]):
        e = which[s]
        worst = max(worst, _edge_length(x, edges[e, 0], edges[e, 1]) / rest[e] - 1.0)
    return worst


@jit(nogil=True)
def outside_skirt(
    grid: np.ndarray, samples: np.ndarray, min_cover: float, hem_slack_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """How far each sample point lies outside the skirt, metres (0 inside).

    The skirt (rows, cols, 3) is sliced at each sample's height: every column
    gives the point where it crosses that height (top-down, first crossing),
    and those points in wrap order, closed by a straight line across any
    parted front, form the cloth's outline there. A sample with zero winding
    number about that outline is outside, by its distance to it, unless
    the hem is lifted over it: the column nearest it across the floor ends
    above it, or the outline's nearest point lies inside a stretch across
    such columns. Then the sample is not through the cloth but out from
    under its edge, by how far it lies below the nearest lifted column's
    lowest point less ``hem_slack_m``, the ankle the hem leaves bare at
    rest. A walk's trailing ankle, 1-2 cm under a hem lifted by the calf,
    is covered so; a foot kicked out from under the hem (messi5, 11 cm
    under it: 7.7 cm out) is not; a knee pushed out through a column beside a lifted
    one is judged by its distance (its nearest outline point is that
    column's own crossing).

    Parameters
    ----------
    grid
        (rows, cols, 3) skirt vertex positions, metres.
    samples
        (S, 3) points on the body surface, metres.
    min_cover
        Least share of columns that must reach the sample's height; samples
        lower than most of the hem (or above the obi line) are skipped.
    hem_slack_m
        How far from the hem's edge a leg point under it may be and still
        count as covered (the hem's height above the ankle joints at rest),
        metres.

    Returns
    -------
    outside_m, valid
        (S,) distance outside (0 inside or skipped); (S,) bool whether the
        sample was at a height the skirt covers.
    """
    rows, cols = grid.shape[0], grid.shape[1]
    ns = samples.shape[0]
    out = np.zeros(ns)
    valid = np.zeros(ns, dtype=np.bool_)
    qx = np.empty(cols)
    qz = np.empty(cols)
    qc = np.empty(cols, dtype=np.int64)  # the column of each crossing
    reach = np.empty(cols, dtype=np.bool_)  # whether each column crosses the sample's height
    low = np.zeros(cols, dtype=np.int64)  # each column's lowest row: the hem's edge
    for c in range(cols):
        for r in range(1, rows):
            if grid[r, c, 1] < grid[low[c], c, 1]:
                low[c] = r
    for s in range(ns):
        px, py, pz = samples[s, 0], samples[s, 1], samples[s, 2]
        m = 0
        near2, near_c = 1e30, -1  # the column nearest the sample across the floor
        lifted2, lifted_y = 1e30, py  # and the nearest of those ending above it: its lowest point
        for c in range(cols):
            reach[c] = False
            for r in range(rows - 1):
                y0 = grid[r, c, 1] - py
                y1 = grid[r + 1, c, 1] - py
                if (y0 >= 0.0 and y1 <= 0.0) or (y0 <= 0.0 and y1 >= 0.0):
                    t = 0.5 if y0 == y1 else y0 / (y0 - y1)
                    qx[m] = grid[r, c, 0] + t * (grid[r + 1, c, 0] - grid[r, c, 0])
                    qz[m] = grid[r, c, 2] + t * (grid[r + 1, c, 2] - grid[r, c, 2])
                    h2 = (qx[m] - px) ** 2 + (qz[m] - pz) ** 2
                    qc[m] = c
                    m += 1
                    reach[c] = True
                    break
            if not reach[c]:  # ends above the sample: its lowest point stands for it
                h2 = (grid[low[c], c, 0] - px) ** 2 + (grid[low[c], c, 2] - pz) ** 2
                if h2 < lifted2:
                    lifted2, lifted_y = h2, grid[low[c], c, 1]
            if h2 < near2:
                near2, near_c = h2, c
        if m < min_cover * cols or m < 3:
            continue
        valid[s] = True
        wind = 0.0
        best = 1e30
        in_gap = False  # the outline's nearest point lies inside a stretch across lifted columns
        for k in range(m):
            ax, az = qx[k] - px, qz[k] - pz
            kk = k + 1 if k + 1 < m else 0
            bx, bz = qx[kk] - px, qz[kk] - pz
            wind += math.atan2(ax * bz - az * bx, ax * bx + az * bz)
            ex, ez = bx - ax, bz - az
            den = ex * ex + ez * ez
            t = 0.0
            if den > 1e-18:
                t = min(1.0, max(0.0, -(ax * ex + az * ez) / den))
            cx, cz = ax + t * ex, az + t * ez
            d2 = cx * cx + cz * cz
            if d2 < best:
                gap = (qc[kk] - qc[k] > 1) if kk > 0 else (qc[0] > 0 or qc[k] < cols - 1)
                best, in_gap = d2, gap and 0.0 < t < 1.0
        if abs(wind) >= math.pi:  # winding number 1: inside
            continue
        if reach[near_c] and not in_gap:
            out[s] = math.sqrt(best)
            continue
        # out from under a lifted hem: by how far below the nearest lifted column
        out[s] = max(0.0, lifted_y - py - hem_slack_m)
    return out, valid
