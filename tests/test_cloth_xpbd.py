"""The XPBD kernels on hand-built inputs whose answer is worked out by hand: one constraint at a time."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kitsuke.cloth import xpbd

ARGS = (  # substep's parameters, in order
    "x", "v", "p", "inv_mass", "pin_idx", "pin_target", "edges", "rest", "compliance", "pull_only",
    "strain_ab", "strain_f", "caps_prev", "caps_now", "cap_radius", "cap_mask", "vert_group", "friction",
    "layer_pairs", "tether", "tether_len", "layer_axis", "layer_gap_m", "layer_reach_m", "h_s", "gravity_y_m_s2",
    "damping_per_s", "margin_m", "speed_cap_m_s", "drag_per_m", "floor_y_m",
)
# the dtypes the simulation passes (one compiled, cached signature)
INT32 = ("edges", "layer_pairs", "tether")
INT64 = ("pin_idx", "strain_ab", "cap_mask", "vert_group")
H = 0.01
R, MARGIN = 0.1, 0.004  # capsule radius and cloth margin: contact at 0.104 m from the axis
LEG = [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]  # a capsule from the floor to 1 m up the Y axis


def scene(x, **kw) -> dict:
    """Every argument of ``substep``: ``x`` and ``kw``, the rest empty (no gravity, no damping)."""
    x = np.array(x, dtype=float)
    n = len(x)
    caps = np.array(kw.pop("caps", np.zeros((0, 2, 3))), dtype=float)
    s = {
        "x": x, "v": np.zeros((n, 3)), "p": np.zeros((n, 3)), "inv_mass": np.ones(n),
        "pin_idx": [], "pin_target": np.zeros((0, 3)), "edges": np.zeros((0, 2)), "rest": [],
        "compliance": None, "pull_only": None, "strain_ab": np.zeros((0, 2)), "strain_f": np.zeros((0, 4)),
        "caps_prev": caps, "caps_now": caps, "cap_radius": np.full(len(caps), R),
        "cap_mask": [(1 << len(caps)) - 1], "vert_group": np.zeros(n), "friction": 0.0,
        "layer_pairs": np.zeros((0, 2)), "tether": np.zeros((0, 2)), "tether_len": [],
        "layer_axis": LEG, "layer_gap_m": 0.0, "layer_reach_m": 0.03, "h_s": H, "gravity_y_m_s2": 0.0,
        "damping_per_s": 1.0, "margin_m": MARGIN, "speed_cap_m_s": 1e30, "drag_per_m": 0.0,
        "floor_y_m": xpbd.NO_FLOOR_M,
    }
    s.update(kw)
    n_edges = len(s["rest"])
    s["compliance"] = np.zeros(n_edges) if s["compliance"] is None else s["compliance"]
    s["pull_only"] = np.zeros(n_edges, dtype=bool) if s["pull_only"] is None else s["pull_only"]
    for k, val in s.items():
        if isinstance(val, (int, float)):
            s[k] = float(val)
        elif k in INT32 or k in INT64:
            s[k] = np.ascontiguousarray(val, dtype=np.int32 if k in INT32 else np.int64)
        elif k == "pull_only":
            s[k] = np.ascontiguousarray(val, dtype=bool)
        else:
            s[k] = np.ascontiguousarray(val, dtype=float)
    for k in ("edges", "layer_pairs", "tether", "strain_ab"):
        s[k] = s[k].reshape(-1, 2)
    return s


def step(s: dict, n: int = 1) -> dict:
    for _ in range(n):
        xpbd.substep(*(s[k] for k in ARGS))
    return s


def moving(x0, x1) -> np.ndarray:
    """The velocity that takes ``x0`` to ``x1`` in one substep (the prediction)."""
    return (np.array(x1, dtype=float) - np.array(x0, dtype=float)) / H


def test_the_argument_list_is_substeps_own():
    import inspect

    assert tuple(inspect.signature(xpbd.substep.py_func).parameters) == ARGS


# ---------------------------------------------------------------- the floor

def test_a_vertex_falls_onto_the_floor_and_stays_on_it():
    s = step(scene([[0.0, 0.05, 0.0], [1.0, 0.05, 0.0]], gravity_y_m_s2=-9.81, floor_y_m=0.02,
                   inv_mass=[1.0, 0.0]), n=40)
    assert s["x"][0, 1] == 0.02 and abs(s["v"][0, 1]) < 1e-12  # landed: no speed into the floor
    assert s["x"][1, 1] == 0.05  # pinned: the floor moves no pin
    free = step(scene([[0.0, 0.05, 0.0]], gravity_y_m_s2=-9.81), n=40)
    assert free["x"][0, 1] < -0.1  # no floor by default


@pytest.mark.parametrize("friction, slid_m", [(0.0, 0.01), (1.0, 0.0)])
def test_a_vertex_pushed_into_the_floor_slides_by_its_friction(friction, slid_m):
    """Moving 1 cm along the floor and 1 cm into it: without friction it slides the whole
    centimetre; with friction 1 the centimetre's depth holds it (Coulomb, as on a capsule)."""
    s = step(scene([[0.0, 0.0, 0.0]], v=[moving([0, 0, 0], [0.01, -0.01, 0.0])], floor_y_m=0.0, friction=friction))
    assert s["x"][0] == pytest.approx([slid_m, 0.0, 0.0], abs=1e-15)


# ---------------------------------------------------------------- prediction

def test_free_fall_is_semi_implicit_euler():
    # v_k = g h k and y_k = g h^2 k (k + 1) / 2 after k substeps
    s = step(scene([[0.0, 2.0, 0.0]], gravity_y_m_s2=-9.81), n=10)
    assert s["v"][0, 1] == pytest.approx(-9.81 * H * 10, rel=1e-12)
    assert s["x"][0, 1] == pytest.approx(2.0 - 9.81 * H * H * 55, rel=1e-12)


def test_damping_and_air_drag_slow_the_prediction():
    # v' = v damping^h / (1 + drag |v| h)
    s = scene([[0.0, 0.0, 0.0]], v=[[2.0, 0.0, 0.0]], damping_per_s=0.5, drag_per_m=0.5)
    step(s)
    expect = 2.0 * 0.5 ** H / (1.0 + 0.5 * 2.0 * H)
    assert s["v"][0, 0] == pytest.approx(expect, rel=1e-12)
    assert s["x"][0, 0] == pytest.approx(expect * H, rel=1e-12)


def test_speed_cap_slows_the_velocity_not_the_position():
    s = step(scene([[0.0, 0.0, 0.0]], v=[[30.0, 40.0, 0.0]], speed_cap_m_s=20.0))  # 50 m/s
    np.testing.assert_allclose(s["x"][0], [0.3, 0.4, 0.0], rtol=1e-12)
    np.testing.assert_allclose(s["v"][0], [12.0, 16.0, 0.0], rtol=1e-12)  # same direction, 20 m/s


# ---------------------------------------------------------------- distance constraints

def test_a_free_edge_is_pulled_to_its_length_shared_by_inverse_mass():
    # 0.5 m too long; inverse masses 1 and 3: the ends move 1/4 and 3/4 of it
    s = step(scene([[0.0, 0.0, 0.0], [1.5, 0.0, 0.0]], inv_mass=[1.0, 3.0], edges=[[0, 1]], rest=[1.0]))
    np.testing.assert_allclose(s["x"], [[0.125, 0, 0], [1.125, 0, 0]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(s["v"], [[0.125 / H, 0, 0], [-0.375 / H, 0, 0]], rtol=1e-12)
    masses = 1.0 / np.array([1.0, 3.0])  # kg
    assert masses @ s["v"][:, 0] == pytest.approx(0.0, abs=1e-9)  # the momentum stays zero


def test_compliance_leaves_part_of_the_stretch():
    # XPBD: the correction is (w_a + w_b) / (w_a + w_b + compliance / h^2) of the stretch: here half
    s = step(scene([[0.0, 0.0, 0.0], [1.5, 0.0, 0.0]], edges=[[0, 1]], rest=[1.0], compliance=[2.0 * H * H]))
    assert np.linalg.norm(s["x"][1] - s["x"][0]) == pytest.approx(1.25, rel=1e-12)


def test_a_pinned_vertex_goes_to_its_target_and_holds_the_edge():
    s = scene([[0.0, 0.0, 0.0], [0.1, -2.0, 0.0]], inv_mass=[0.0, 1.0], pin_idx=[0],
              pin_target=[[0.1, 0.0, 0.0]], edges=[[0, 1]], rest=[1.0])
    step(s)
    np.testing.assert_allclose(s["x"], [[0.1, 0.0, 0.0], [0.1, -1.0, 0.0]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(s["v"][0], [0.1 / H, 0.0, 0.0], rtol=1e-12)


# ---------------------------------------------------------------- capsule collisions

@pytest.mark.parametrize("start, predicted, end", [
    ([0.2, 0.5, 0.0], [0.05, 0.5, 0.0], [0.104, 0.5, 0.0]),  # pushed out to radius + margin
    ([0.2, 0.5, 0.0], [-0.05, 0.5, 0.0], [0.104, 0.5, 0.0]),  # forced past the axis: out where it came from
    ([-0.03, 0.5, 0.0], [-0.03, 0.5, 0.0], [-0.104, 0.5, 0.0]),  # inside from the start: the nearest way
    ([0.0, 1.2, 0.0], [0.0, 1.05, 0.0], [0.0, 1.104, 0.0]),  # onto the rounded end
])
def test_a_vertex_is_pushed_out_of_a_capsule_to_radius_plus_margin(start, predicted, end):
    s = step(scene([start], caps=[LEG], v=moving([start], [predicted])))
    np.testing.assert_allclose(s["x"][0], end, rtol=0, atol=1e-12)


def test_a_capsule_outside_the_vertex_groups_mask_is_ignored():
    s = step(scene([[0.2, 0.5, 0.0]], caps=[LEG], cap_mask=[0], v=moving([[0.2, 0.5, 0.0]], [[0.05, 0.5, 0.0]])))
    np.testing.assert_allclose(s["x"][0], [0.05, 0.5, 0.0], atol=1e-12)


@pytest.mark.parametrize("friction, y", [
    (0.5, 0.6 - 0.5 * 0.054),  # Coulomb: slip reduced by friction x depth (5.4 cm)
    (2.0, 0.5),  # friction x depth over the 10 cm slip: held where it touched
])
def test_friction_removes_slip_along_the_surface(friction, y):
    start = [[0.2, 0.5, 0.0]]
    s = step(scene(start, caps=[LEG], friction=friction, v=moving(start, [[0.05, 0.6, 0.0]])))
    np.testing.assert_allclose(s["x"][0], [0.104, y, 0.0], rtol=0, atol=1e-12)


def test_friction_carries_the_cloth_with_a_moving_leg():
    # The leg rises 5 cm in the substep; a vertex pressed onto it (and held by friction) rises with it.
    start = [[0.2, 0.5, 0.0]]
    risen = np.array(LEG) + [0.0, 0.05, 0.0]
    s = scene(start, caps=[LEG], friction=2.0, v=moving(start, [[0.05, 0.5, 0.0]]))
    s["caps_now"] = np.ascontiguousarray(risen[None])
    step(s)
    np.testing.assert_allclose(s["x"][0], [0.104, 0.55, 0.0], rtol=0, atol=1e-12)


# ---------------------------------------------------------------- layers, tethers, strain limiting

@pytest.mark.parametrize("across_m, over_x, under_x", [(0.0, 0.203, 0.198), (0.05, 0.201, 0.2)])
def test_the_over_layer_is_kept_outside_the_under_layer(across_m, over_x, under_x):
    # under at 0.2 m from the axis, over 1 mm outside it, 5 mm kept: each moves 2 mm;
    # slid 5 cm apart sideways (beyond the 3 cm reach) the pair is left alone
    s = step(scene([[0.201, 0.5, across_m], [0.2, 0.5, 0.0]], layer_pairs=[[0, 1]], layer_gap_m=0.005))
    np.testing.assert_allclose(s["x"][:, 0], [over_x, under_x], rtol=0, atol=1e-12)


def test_a_tether_limits_the_distance_to_its_anchor_only_from_above():
    s = scene([[0.0, 0.0, 0.0], [0.0, -1.5, 0.0], [0.0, -0.8, 0.0]], inv_mass=[0.0, 1.0, 1.0],
              tether=[[1, 0], [2, 0]], tether_len=[1.0, 1.0])
    step(s)
    np.testing.assert_allclose(s["x"], [[0, 0, 0], [0, -1.0, 0], [0, -0.8, 0]], rtol=0, atol=1e-15)


def test_strain_edges_are_packed_in_sweep_order():
    edges = np.array([[0, 1], [1, 2], [2, 3]], dtype=np.int32)
    ab, f = xpbd.pack_strain_edges(edges, np.array([1.0, 2.0, 0.5]), np.array([1.0, 0.5, 0.0, 2.0]),
                                   np.array([2, 0]), 0.1)
    assert ab.dtype == np.int64 and f.dtype == np.float64 and ab.flags.c_contiguous and f.flags.c_contiguous
    np.testing.assert_array_equal(ab, [[2, 3], [0, 1]])
    aim, trigger = 1 + xpbd.STRAIN_AIM * 0.1, 1 + xpbd.STRAIN_TRIGGER * 0.1
    np.testing.assert_allclose(f, [[0.0, 2.0, 0.5 * aim, (0.5 * trigger) ** 2],
                                   [1.0, 0.5, aim, trigger**2]], rtol=1e-15)


def _strained(x, inv_mass, limit=0.1):
    n = len(x)
    edges = np.array([[i, i + 1] for i in range(n - 1)], dtype=np.int32)
    rest = np.ones(n - 1)
    ab, f = xpbd.pack_strain_edges(edges, rest, np.asarray(inv_mass, float), np.arange(n - 1), limit)
    return scene(x, inv_mass=inv_mass, strain_ab=ab, strain_f=f), edges


@pytest.mark.parametrize("length, after", [(1.2, 1.0 + xpbd.STRAIN_AIM * 0.1), (1.04, 1.04)])
def test_strain_limiting_pulls_an_edge_past_the_trigger_back_to_the_aim(length, after):
    # limit 10 %: an edge longer than 1.05 is pulled to 1.03; one at 1.04 is left
    s, _ = _strained([[0.0, 0.0, 0.0], [length, 0.0, 0.0]], [1.0, 1.0])
    step(s)
    assert np.linalg.norm(s["x"][1] - s["x"][0]) == pytest.approx(after, rel=1e-12)
    assert s["x"][0, 0] == pytest.approx(-(after - length) / 2, abs=1e-12)  # shared equally


def test_strain_limiting_spreads_one_stretched_edge_of_a_hanging_chain_under_the_trigger():
    # five 1 m edges hung from a pinned top vertex, the middle one 20 % long: the sweeps pull it
    # in and its neighbours after it until none is past the trigger (1.05)
    x = [[0.0, -y, 0.0] for y in (0.0, 1.0, 2.0, 3.2, 4.2, 5.2)]
    s, edges = _strained(x, [0.0] + [1.0] * 5)
    step(s)
    lengths = np.linalg.norm(s["x"][edges[:, 0]] - s["x"][edges[:, 1]], axis=1)
    assert lengths.max() <= 1.0 + xpbd.STRAIN_TRIGGER * 0.1 + 1e-12
    assert lengths.min() > 1.0  # the neighbours took a share of the stretch
    assert s["x"][0, 1] == 0.0  # the pinned top stays


# ---------------------------------------------------------------- diagnostics

def test_max_strain_over_chosen_edges():
    x = np.array([[0.0, 0.0, 0.0], [1.1, 0.0, 0.0], [1.1, 0.9, 0.0]])
    edges = np.array([[0, 1], [1, 2], [0, 2]], dtype=np.int32)
    rest = np.array([1.0, 1.0, 1.5])
    # strains: +0.1, -0.1, sqrt(1.1^2 + 0.9^2) / 1.5 - 1 = -0.0525
    assert xpbd.max_strain(x, edges, rest, np.array([0, 1, 2])) == pytest.approx(0.1, rel=1e-12)
    assert xpbd.max_strain(x, edges, rest, np.array([1, 2])) == pytest.approx(math.hypot(1.1, 0.9) / 1.5 - 1)
    assert xpbd.max_strain(x, edges, rest, np.array([1])) == pytest.approx(-0.1)  # compressed: negative


def _flared_skirt(lifted_col0=False) -> np.ndarray:
    """(3, 4, 3) a square skirt, corners in wrap order, half-width 0.2 m at 1 m widening to 0.4 m at the floor."""
    corners = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], dtype=float)
    ys = np.array([1.0, 0.5, 0.0])
    grid = np.zeros((3, 4, 3))
    for r, y in enumerate(ys):
        grid[r, :, [0, 2]] = (0.2 + 0.2 * (1 - y)) * corners.T
        grid[r, :, 1] = y
    if lifted_col0:
        grid[:, 0, 1] = [1.0, 0.8, 0.6]  # one corner's hem raised to 0.6 m
    return np.ascontiguousarray(grid)


def test_outside_skirt_measures_to_the_outline_at_each_height():
    # at 0.5 m the outline is the square of half-width 0.3 m
    pts = np.array([
        [0.0, 0.5, 0.0],  # inside
        [0.25, 0.5, 0.1],  # inside the flare (outside the 0.2 m top)
        [0.5, 0.5, 0.0],  # 0.2 m beyond a side
        [0.5, 0.5, 0.5],  # beyond a corner: sqrt(0.2^2 + 0.2^2)
        [0.0, 1.5, 0.0],  # above the skirt: not judged
        [0.6, -0.5, 0.0],  # below the hem: not judged
    ])
    out, valid = xpbd.outside_skirt(_flared_skirt(), pts, 0.6, 0.03)
    np.testing.assert_allclose(out, [0.0, 0.0, 0.2, math.sqrt(0.08), 0.0, 0.0], rtol=0, atol=1e-12)
    assert valid.tolist() == [True, True, True, True, False, False]


@pytest.mark.parametrize("slack_m, min_cover, expect_m, judged", [
    (0.03, 0.6, 0.6 - 0.4 - 0.03, True),  # out from under the lifted hem, by its height less the slack
    (0.25, 0.6, 0.0, True),  # within the slack: a bare ankle at the hem's edge
    (0.03, 0.9, 0.0, False),  # 3 of 4 columns reach 0.4 m: under 90 %, not judged
])
def test_outside_skirt_under_a_lifted_corner(slack_m, min_cover, expect_m, judged):
    out, valid = xpbd.outside_skirt(_flared_skirt(lifted_col0=True), np.array([[0.45, 0.4, 0.45]]),
                                    min_cover, slack_m)
    assert valid[0] == judged
    assert out[0] == pytest.approx(expect_m, abs=1e-12)


# ---------------------------------------------------------------- determinism

def _cloth(rng) -> dict:
    """A 5 x 5 sheet hung by its top row in front of a swinging capsule, with every constraint kind."""
    n = 5
    x = np.array([[0.06 * c - 0.12, 1.0 - 0.06 * r, 0.09] for r in range(n) for c in range(n)])
    x += rng.normal(scale=0.01, size=x.shape)
    idx = np.arange(n * n).reshape(n, n)
    edges = np.concatenate([np.stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()], 1),
                            np.stack([idx[:-1].ravel(), idx[1:].ravel()], 1),
                            np.stack([idx[:-1, :-1].ravel(), idx[1:, 1:].ravel()], 1)])
    kind = np.repeat([0, 0, 1], [n * (n - 1), n * (n - 1), (n - 1) ** 2])
    rest = np.full(len(edges), 0.06) * np.where(kind == 1, math.sqrt(2), 1.0)
    inv = np.ones(n * n)
    inv[:n] = 0.0
    strain = np.flatnonzero(kind == 0)
    ab, f = xpbd.pack_strain_edges(edges.astype(np.int32), rest, inv, strain, 0.03)
    caps0 = np.array([[[0.0, 1.0, 0.0], [0.05, 0.6, 0.1]]])
    return scene(x, inv_mass=inv, pin_idx=np.arange(n), pin_target=x[:n] + [0.0, 0.0, 0.01], edges=edges,
                 rest=rest, compliance=np.where(kind == 1, 1e-7, 0.0), pull_only=kind == 1, strain_ab=ab,
                 strain_f=f, caps=caps0, friction=0.3, layer_pairs=[[12, 7]], layer_gap_m=0.002,
                 tether=np.stack([idx[-1], idx[0]], 1), tether_len=np.full(n, 0.3), gravity_y_m_s2=-9.81,
                 damping_per_s=0.5, drag_per_m=2.0, speed_cap_m_s=20.0)


def test_same_input_same_output_bit_for_bit():
    runs = []
    for _ in range(2):
        s = _cloth(np.random.default_rng(7))
        x0 = s["x"].copy()
        for k in range(30):
            s["caps_prev"] = s["caps_now"].copy()
            s["caps_now"] = s["caps_now"] + [0.0, 0.0, 0.004 * math.sin(k / 3)]
            step(s)
        runs.append((s["x"].copy(), s["v"].copy()))
    assert np.abs(runs[0][0] - x0).max() > 0.01  # the sheet did move
    assert np.isfinite(runs[0][0]).all()
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


@pytest.mark.parametrize("length_m, pull_only, expect_m", [
    (0.8, True, 0.8),  # slack: a pull-only edge does not push
    (1.2, True, 1.0),  # taut: pulled back to its rest length
    (0.8, False, 1.0),  # a two-way edge pushes too
])
def test_pull_only_edges_pull_and_do_not_push(length_m, pull_only, expect_m):
    # Two free vertices 1 m apart at rest, no gravity, one hard edge, nothing else.
    x = np.array([[0.0, 0.0, 0.0], [length_m, 0.0, 0.0]])
    v, p = np.zeros((2, 3)), np.zeros((2, 3))
    none2, none3 = np.zeros((0, 2), dtype=np.int64), np.zeros((0, 2, 3))
    strain_ab, strain_f = np.zeros((0, 2), dtype=np.int64), np.zeros((0, 4))
    xpbd.substep(x, v, p, np.ones(2), np.zeros(0, dtype=np.int64), np.zeros((0, 3)),
                 np.array([[0, 1]], dtype=np.int64), np.array([1.0]), np.array([0.0]), np.array([pull_only]),
                 strain_ab, strain_f, none3, none3, np.zeros(0), np.array([0], dtype=np.int64),
                 np.zeros(2, dtype=np.int64), 0.0, none2, none2, np.zeros(0), np.array([[0.0, 0, 0], [0, 1, 0]]),
                 0.0, 0.0, 1 / 300, 0.0, 1.0, 0.0, 1e30, 0.0)
    assert np.linalg.norm(x[1] - x[0]) == pytest.approx(expect_m, abs=1e-12)


def test_outside_skirt_on_a_cylinder():
    # A 0.2 m cylinder from y=0 to y=1: points inside are 0, outside by their distance.
    ang = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    ys = np.linspace(1.0, 0.0, 11)
    grid = np.stack([np.stack([0.2 * np.sin(ang), np.full(64, y), 0.2 * np.cos(ang)], 1) for y in ys])
    pts = np.array([[0.0, 0.5, 0.0], [0.15, 0.5, 0.0], [0.3, 0.5, 0.0], [0.0, 0.3, -0.5], [0.0, -0.2, 0.5]])
    out, valid = xpbd.outside_skirt(grid, pts, 0.6, 0.03)
    np.testing.assert_allclose(out[:2], 0.0)
    assert out[2] == pytest.approx(0.1, abs=2e-3)
    assert out[3] == pytest.approx(0.3, abs=2e-3)
    assert valid[:4].all() and not valid[4]  # below the hem: not judged


@pytest.mark.parametrize("shift_rad", [0.0, np.pi, np.pi - 0.05, np.pi + 0.05])  # gap across column 0 too
@pytest.mark.parametrize("below_m, outside", [(0.01, False), (0.10, True)])
def test_outside_skirt_under_a_lifted_hem(below_m, outside, shift_rad):
    # The back eighth of a 0.2 m cylinder (y 1 down to 0) ends 0.3 m up, lifted; a
    # point below_m under that stretch's edge, 5 cm behind the cloth (6.5 cm behind
    # the chord across the gap): 1 cm under is the bare ankle at the hem's edge
    # (inside 3 cm of slack), 10 cm under a leg out from under the skirt, by 7 cm.
    # shift_rad turns the columns' numbering, so the gap can straddle the last column.
    ang = np.linspace(0, 2 * np.pi, 64, endpoint=False) + shift_rad
    back = np.abs(np.angle(np.exp(1j * (ang - np.pi)))) < np.pi / 8 - 1e-9
    grid = np.stack([np.stack([0.2 * np.sin(ang), np.full(64, y), 0.2 * np.cos(ang)], 1)
                     for y in np.linspace(1.0, 0.0, 21)])
    grid[:, back, 1] = 0.3 + 0.7 * grid[:, back, 1]
    out, valid = xpbd.outside_skirt(grid, np.array([[0.0, 0.3 - below_m, -0.25]]), 0.6, 0.03)
    assert valid[0]
    assert out[0] == (pytest.approx(below_m - 0.03, abs=1e-9) if outside else 0.0)


def test_outside_skirt_through_a_column_beside_a_lifted_one():
    # One column of a 0.2 m cylinder ends 2 cm above a point 10 cm out through its
    # neighbour: that is a leg through the cloth, judged by its distance, not a bare
    # ankle under the lifted column.
    ang = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    grid = np.stack([np.stack([0.2 * np.sin(ang), np.full(64, y), 0.2 * np.cos(ang)], 1)
                     for y in np.linspace(1.0, 0.0, 21)])
    grid[:, 32, 1] = 0.52 + 0.48 * grid[:, 32, 1]  # column 32 ends at 0.52 m
    pt = 0.3 * np.array([np.sin(ang[31]), 0.0, np.cos(ang[31])]) + [0.0, 0.5, 0.0]
    out, _ = xpbd.outside_skirt(grid, pt[None], 0.6, 0.03)
    assert out[0] == pytest.approx(0.1, abs=2e-3)
