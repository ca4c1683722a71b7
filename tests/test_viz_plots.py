"""The correction's pictures: floor plane and heights as PNG, each method in its colour, body frame."""

from __future__ import annotations

import warnings

import imageio.v3 as iio
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kitsuke.core.lower_body import HIP, LOWER_JOINTS, lower_body_from_motion
from kitsuke.core.mapping import find_mapping
from kitsuke.correction.baselines import make_corrector
from kitsuke.correction.result import CorrectionResult
from kitsuke.experiment.paper_motions import paper_motion
from kitsuke.viz import plots

RED, BLUE, GREY = (214, 39, 40), (31, 119, 180), (140, 140, 140)  # tab:red, tab:blue, "0.55"


@pytest.fixture(scope="module")
def lifted(profile):
    """The paper's front lift, raw and corrected by the paper's method."""
    m = paper_motion("front_lift")
    lower = lower_body_from_motion(m, find_mapping(m.skeleton, "front_lift"))
    return lower, make_corrector("paper", profile).correct(lower)


def _pixels(path, rgb) -> int:
    img = iio.imread(path)[..., :3].astype(int)
    return int((np.abs(img - np.array(rgb)).max(axis=2) <= 3).sum())


def test_floor_and_heights_pictures_size_and_no_leftovers(lifted, profile, tmp_path):
    lower, result = lifted
    plots.plot_floor(lower, [result], profile, tmp_path / "out" / "floor.png", title="front lift")
    plots.plot_heights(lower, [result], tmp_path / "out" / "heights.png", title="front lift")
    assert iio.imread(tmp_path / "out" / "floor.png").shape[:2] == (1045, 1100)  # 10 x 9.5 in at 110 dpi
    assert iio.imread(tmp_path / "out" / "heights.png").shape[:2] == (990, 1100)  # 10 x 9 in: knee, ankle, toe
    plots.plot_steps(lower, [result], tmp_path / "out" / "steps.png", title="front lift")
    assert iio.imread(tmp_path / "out" / "steps.png").shape[:2] == (396, 1100)  # 10 x 3.6 in
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["floor.png", "heights.png", "steps.png"]


def test_steps_picture_marks_a_corrected_jump_the_raw_motion_does_not_make(lifted, tmp_path):
    """A corrected path that jumps 30 cm in one frame of the slow front lift: its line, in m/s,
    rises above the raw's band there, and that frame is marked and named with its ratio."""
    from matplotlib.figure import Figure

    lower, result = lifted
    jumped = result.positions_m.copy()
    jumped[100:, LOWER_JOINTS.index("ankle_r"), 0] += 0.3
    pop = CorrectionResult("paper", jumped, result.rotvec_rad, result.needed, result.unreachable)
    dt = lower.frame_time_s
    fig = Figure()
    ax = fig.subplots()
    plots._draw_steps(ax, lower, [pop])
    from kitsuke.correction.metrics import TRACKED, largest_steps_m, local_budget_m

    lines = {line.get_label(): np.asarray(line.get_ydata()) for line in ax.lines}
    band_m_s = local_budget_m(largest_steps_m(lower.positions_m[:, TRACKED]), dt) / dt
    assert lines["paper"][99] > 0.3 / dt - 1.0 > 10 * band_m_s[99]  # the frame-100 step, far above the band
    assert ax.collections[0].get_paths()[0].vertices[:, 1].max() == pytest.approx(band_m_s.max())
    assert [a.get_text() for a in ax.texts] == [f"paper: frame 100, {lines['paper'][99] / band_m_s[99]:.2f}x"]
    fig = Figure()
    ax = fig.subplots()
    plots._draw_steps(ax, lower, [])  # the raw alone: no mark
    assert [line.get_label() for line in ax.lines] == ["raw"] and not ax.texts
    plots.plot_steps(lower, [pop], tmp_path / "pop.png")
    assert _pixels(tmp_path / "pop.png", RED) > 100 and _pixels(tmp_path / "pop.png", GREY) > 100


def test_importing_and_drawing_leave_the_process_backend_alone():
    """The pictures are drawn on matplotlib's Figure: importing the module and drawing loads no
    pyplot (which keeps every figure open and would pick a backend for the whole process, as the
    module's matplotlib.use("Agg") did)."""
    import subprocess
    import sys

    code = ("import sys, tempfile, pathlib; import kitsuke.viz.plots as p; "
            "d = pathlib.Path(tempfile.mkdtemp()); "
            "from kitsuke.viz.plots import new_figure, save_png\n"
            "with new_figure(1, 1, figsize=(2, 2)) as (fig, ax): ax.plot([0, 1]); save_png(fig, d / 'x.png')\n"
            "print('matplotlib.pyplot' in sys.modules, (d / 'x.png').stat().st_size > 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.split() == ["False", "True"], r.stderr


@pytest.mark.parametrize("method, colour, absent", [("paper", RED, BLUE), ("my-method", BLUE, RED)])
def test_each_method_in_its_colour_beside_the_grey_raw(lifted, profile, tmp_path, method, colour, absent):
    lower, result = lifted
    res = CorrectionResult(method, result.positions_m, result.rotvec_rad, result.needed, result.unreachable)
    plots.plot_floor(lower, [res], profile, tmp_path / "f.png")
    plots.plot_heights(lower, [res], tmp_path / "h.png")
    for png in ("f.png", "h.png"):
        assert _pixels(tmp_path / png, colour) > 200, png
        assert _pixels(tmp_path / png, absent) == 0, png
        assert _pixels(tmp_path / png, GREY) > 200, png  # the raw motion, dashed
    plots.plot_heights(lower, [], tmp_path / "raw_only.png")  # no result: the raw alone
    assert _pixels(tmp_path / "raw_only.png", colour) == 0 and _pixels(tmp_path / "raw_only.png", GREY) > 200


@pytest.mark.parametrize("yaw_deg", [0.0, 90.0, -140.0])
def test_body_frame_components_follow_the_heading(yaw_deg):
    # Hips along the turned X axis: lateral is R x, forward = lateral x up.
    rot = Rotation.from_euler("y", yaw_deg, degrees=True)
    pos = np.zeros((1, len(LOWER_JOINTS), 3))
    pos[0, HIP["l"]] = rot.apply([0.1, 0.9, 0.0])
    pos[0, HIP["r"]] = rot.apply([-0.1, 0.9, 0.0])
    lat = rot.apply([1.0, 0.0, 0.0])
    fwd = np.cross(lat, [0.0, 1.0, 0.0])
    vec = 0.3 * lat + 0.2 * fwd + np.array([0.0, 0.5, 0.0])  # height does not count
    np.testing.assert_allclose(plots._body(pos, vec[None]), [[0.3, 0.2]], atol=1e-12)


def test_a_file_name_with_dollars_is_a_title_not_maths(lifted, profile, tmp_path):
    """The input's name is the title: ``$`` in it is drawn as it is (read as maths markup, a
    name like ``bow_$\\x$.bvh`` crashed ``kitsuke correct --plot``)."""
    lower, result = lifted
    plots.plot_heights(lower, [result], tmp_path / "h.png", title=r"bow_$\nosuchsymbol$.bvh")
    plots.plot_floor(lower, [result], profile, tmp_path / "f.png", title="a$b$.bvh")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.png", "h.png"]


def test_a_file_name_in_japanese_is_drawn_in_a_japanese_font(lifted, profile, tmp_path):
    """A kimono clip's name in kanji and kana: DejaVu Sans (matplotlib's own) has none of them
    and drew each as an empty box; the Makefile's IPA font draws them."""
    import matplotlib

    lower, result = lifted
    assert plots.font_families()[1:] and plots.font_families()[1] in plots.JP_FONT_FAMILIES
    before = list(matplotlib.rcParams["font.family"])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plots.plot_floor(lower, [result], profile, tmp_path / "f.png", title="小紋_すり足.bvh")
    assert not [w for w in caught if "missing from font" in str(w.message)]
    assert (tmp_path / "f.png").stat().st_size > 0
    assert matplotlib.rcParams["font.family"] == before  # the process's settings as they were


def test_a_picture_that_fails_to_draw_writes_nothing(lifted, tmp_path):
    lower, result = lifted
    broken = CorrectionResult(result.method, result.positions_m[:, :3], result.rotvec_rad, result.needed,
                              result.unreachable)  # too few joints to draw
    with pytest.raises(IndexError):
        plots.plot_heights(lower, [broken], tmp_path / "h.png")
    assert list(tmp_path.iterdir()) == []


def test_heights_drawn_as_written_are_raised_and_turned_above_their_floors(lifted):
    """With each result's floor fix (``kitsuke correct --plot``), the corrected lines are the
    written BVH's: the toes, which the corrector alone leaves under the raw toes' floor on the
    front lift, over it; without, the corrector's own."""
    from matplotlib.figure import Figure

    from kitsuke.core.lower_body import TOE
    from kitsuke.correction.floor import floor_fix

    lower, result = lifted
    fix = floor_fix(lower, result.positions_m)
    assert fix.turned.any()

    def toe_lines(fixes):
        fig = Figure()
        axes = fig.subplots(3, 1)
        plots._draw_heights(fig, axes, lower, [result], "", fixes)
        return {line.get_label(): np.asarray(line.get_ydata()) for line in axes[2].lines}

    written, alone = toe_lines([fix]), toe_lines(None)
    floor = written["floor: where the raw toes stood"]
    np.testing.assert_array_equal(written["paper r, as written"], fix.apply(result.positions_m)[:, TOE["r"], 1])
    assert (written["paper r, as written"] >= floor - 1e-9).all() and (written["paper l, as written"] >= floor - 1e-9).all()
    assert (np.minimum(alone["paper r"], alone["paper l"]) < floor - 1e-4).any()  # the corrector's own toe dips under
    with pytest.raises(ValueError, match="2 floor fixes for 1 results"):
        plots.plot_heights(lower, [result], "never.png", fixes=[fix, fix])


def test_floor_marks_where_each_joint_starts_and_keeps_its_legend_off_the_panels(lifted, profile):
    """The front lift's left knee stands still: its path was a line of no length, drawn as nothing.
    Each joint's first frame is now a mark; the legend, which covered raw paths inside the
    panels, is one under them; the lateral axis says which side is +."""
    from matplotlib.figure import Figure

    from kitsuke.core.lower_body import KNEE, PELVIS

    lower, result = lifted
    fig = Figure(figsize=(10, 9.5))
    axes = fig.subplots(2, 2)
    plots._draw_floor(fig, axes, lower, [result], profile, "")
    marks = [line for line in axes[1, 0].lines if line.get_marker() == "o"]
    start = plots._body(lower.positions_m, lower.positions_m[:, KNEE["l"]] - lower.positions_m[:, PELVIS])[0]
    assert any(np.allclose([m.get_xdata()[0], m.get_ydata()[0]], start) for m in marks), marks
    assert all(ax.get_legend() is None for ax in axes.ravel()) and len(fig.legends) == 1
    assert "first frame" in [t.get_text() for t in fig.legends[0].get_texts()]
    assert "wearer's left" in axes[0, 0].get_xlabel() and start[0] > 0  # the left knee on the + side


def test_a_one_frame_clip_is_drawn_as_points(lifted, profile, tmp_path, monkeypatch):
    """A line through one point draws nothing: a one-frame clip's heights were empty axes and its
    corrected pose stood nowhere on the floor picture. Each of its raw and corrected lines now
    has a marker, read off the figures as saved."""
    from kitsuke.core.lower_body import LowerBody

    saved = {}
    save_png = plots.save_png

    def recording(fig, path, dpi=110):
        saved[path.name] = fig
        save_png(fig, path, dpi=dpi)

    monkeypatch.setattr(plots, "save_png", recording)
    lower, result = lifted
    f = lower.n_frames // 2  # the foot high: the correction acting
    one = LowerBody(lower.positions_m[f:f + 1], lower.present, lower.frame_time_s)
    cor = CorrectionResult(result.method, result.positions_m[f:f + 1], result.rotvec_rad[f:f + 1],
                           result.needed[f:f + 1], result.unreachable[f:f + 1])
    plots.plot_floor(one, [cor], profile, tmp_path / "floor.png")
    plots.plot_heights(one, [cor], tmp_path / "heights.png")
    for name in ("floor.png", "heights.png"):
        single = [ln for ax in saved[name].axes for ln in ax.get_lines() if len(ln.get_xdata()) == 1]
        methods = {ln.get_label().split()[0] for ln in single}
        assert {"raw", "paper"} <= methods, (name, methods)
        assert all(ln.get_marker() not in ("None", "", None) for ln in single), name
