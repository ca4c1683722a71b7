"""Constraint profiles: the packaged acquired default, the provisional one, E(θ), bad files."""

import copy
import json
import math
from importlib import resources

import numpy as np
import pytest

from kitsuke.correction.profile import (
    LEVELS,
    LevelRegion,
    load_profile,
    profile_for,
    profile_from_json,
)
from kitsuke.correction.provisional import KimonoMeasures, provisional_profile
from kitsuke.correction.region import ETable
from kitsuke.errors import KitsukeInputError


def _shipped() -> dict:
    ref = resources.files("kitsuke.correction").joinpath("data", "provisional_komon_M.json")
    return json.loads(ref.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def provisional():
    return profile_from_json(_shipped(), "provisional_komon_M.json")


def test_default_profile_is_the_acquired_komon_M(profile):
    assert profile.name == "komon-M" and profile.provisional is False
    assert profile.provenance["method"].startswith("acquired")
    assert profile.provenance["garment"]["name"] == "komon"
    for lv in LEVELS:
        assert profile.level(lv).E_m.shape == (36,)
        assert np.all(profile.level(lv).E_m > 0.1) and np.all(profile.level(lv).E_m < 0.5)


@pytest.mark.parametrize("name", ["komon-S", "komon-M", "komon-L", "furisode-M", "yukata-M"])
def test_every_shipped_preset_profile_is_acquired(name):
    ref = resources.files("kitsuke.correction").joinpath("data", f"{name}.json")
    p = profile_from_json(json.loads(ref.read_text(encoding="utf-8")), name)
    assert p.name == name and not p.provisional
    assert len(p.provenance["garment"]["sha256"]) == 64 and p.provenance["time_s"] > 0


@pytest.mark.parametrize("garment, body, path, expect", [
    ("furisode", "M", None, "furisode-M"),  # shipped for it: taken
    ("komon", "L", None, "komon-L"),
    ("furisode", "L", None, "komon-M"),  # none shipped for the pair: the default
    ("my-kimono", "M", None, "komon-M"),
    ("furisode", "M", "komon-S", "komon-S"),  # asked for: that one, whatever is dressed
])
def test_a_dressed_garment_corrects_with_its_own_shipped_profile(garment, body, path, expect):
    assert profile_for(garment, body, path).name == expect


def test_a_garment_named_as_a_preset_but_cut_otherwise_is_not_given_the_presets_profile(tmp_path):
    """A copy of furisode.toml with a narrower 前幅, its name kept, was corrected with furisode-M
    and nothing said; a copy with another pattern is the same cut and keeps it."""
    from dataclasses import replace

    from kitsuke.cloth.garment import load_garment

    furisode = load_garment("furisode")
    assert profile_for(furisode, "M").name == "furisode-M"
    assert profile_for(replace(furisode, pattern="ichimatsu", sha256="0" * 64), "M").name == "furisode-M"
    narrow = replace(furisode, mae_haba_m=furisode.mae_haba_m - 0.05)
    assert narrow.cut != furisode.cut and profile_for(narrow, "M").name == "komon-M"


def test_profile_for_an_unknown_body_is_refused():
    """"XL" (and "m", "") gave komon M without a word, where dressing that body is refused."""
    for body in ("XL", "m", ""):
        with pytest.raises(KitsukeInputError, match="unknown body preset"):
            profile_for("komon", body)


def test_packaged_provisional_profile_loads(provisional):
    profile = provisional
    assert profile.provisional is True
    assert profile.name == "komon-M-provisional"
    assert "PROVISIONAL" in profile.provenance["note"]
    for lv in LEVELS:
        level = profile.level(lv)
        assert level.E_m.shape == (36,)
        assert np.all(level.E_m > 0.15) and np.all(level.E_m < 0.7)
        assert level.rest_semi_axes_m.shape == (2,)
        assert level.area_m2 == pytest.approx(math.pi * np.prod(level.rest_semi_axes_m))
    with pytest.raises(KeyError):
        profile.level("hip")


def test_packaged_profile_matches_file_values(provisional):
    profile = provisional
    data = _shipped()
    for lv in LEVELS:
        np.testing.assert_array_equal(profile.level(lv).E_m, data["levels"][lv]["E_m"])
        ell = data["levels"][lv]["rest_ellipse"]
        assert profile.level(lv).area_m2 == pytest.approx(ell["area_m2"], abs=1e-9)


def test_load_profile_from_path_equals_the_shipped_file(provisional, tmp_path):
    profile = provisional
    p = tmp_path / "p.json"
    p.write_text(json.dumps(_shipped()))
    other = load_profile(p)
    for lv in LEVELS:
        np.testing.assert_array_equal(other.level(lv).E_m, profile.level(lv).E_m)
        np.testing.assert_array_equal(other.level(lv).rest_semi_axes_m, profile.level(lv).rest_semi_axes_m)


def test_E_interpolates_linearly_and_has_period_pi(provisional):
    profile = provisional
    lv = profile.ankle
    n, step = len(lv.E_m), math.pi / len(lv.E_m)
    nodes = np.arange(n) * step
    np.testing.assert_allclose(lv.E(nodes), lv.E_m, atol=1e-12)
    mids = nodes + 0.5 * step
    np.testing.assert_allclose(lv.E(mids), 0.5 * (lv.E_m + np.roll(lv.E_m, -1)), atol=1e-12)
    w = 0.3
    np.testing.assert_allclose(lv.E(nodes + w * step), (1 - w) * lv.E_m + w * np.roll(lv.E_m, -1), atol=1e-12)
    theta = np.linspace(-7.0, 7.0, 1001)
    for k in (-3, -1, 1, 2):
        np.testing.assert_allclose(lv.E(theta + k * math.pi), lv.E(theta), atol=1e-12)
    # the provisional ankle E is symmetric about 90 degrees and largest there (forward parting)
    np.testing.assert_allclose(lv.E(math.pi / 2 + theta), lv.E(math.pi / 2 - theta), atol=1e-12)
    assert float(lv.E(math.pi / 2)) == pytest.approx(lv.E_m.max())
    assert float(lv.E(0.0)) == pytest.approx(lv.E_m.min())
    assert np.ndim(lv.E(0.3)) == 0


def test_E_on_a_small_hand_made_grid():
    lv = LevelRegion(np.array([0.1, 0.2, 0.4]), np.array([0.1, 0.1]))
    s = math.pi / 3
    assert float(lv.E(0.5 * s)) == pytest.approx(0.15)
    assert float(lv.E(1.25 * s)) == pytest.approx(0.25)
    assert float(lv.E(2.5 * s)) == pytest.approx(0.25)  # between the last node and θ = π (= node 0)
    assert float(lv.E(-0.5 * s)) == pytest.approx(0.25)
    assert float(lv.E(math.pi)) == pytest.approx(0.1)


@pytest.mark.parametrize("e, axes", [([0.0, 0.0], [0.1, 0.1]), ([], [0.1, 0.1]), ([float("nan"), 0.3], [0.1, 0.1]),
                                     ([-0.3, 0.3], [0.1, 0.1]), ([0.3, 0.3], [0.1]), ([0.3, 0.3], [0.0, 0.1])])
def test_a_region_built_in_code_is_checked_as_a_file_is(e, axes):
    """Only a profile read from JSON was checked: E all zero divided by zero in the region, an
    empty E by zero in the table, and a NaN or negative E corrected nothing, with no error."""
    with pytest.raises(ValueError, match="^LevelRegion: "):
        LevelRegion(np.array(e), np.array(axes))


def test_etable_agrees_with_vectorised_E(profile):
    theta = np.linspace(-10, 10, 2001)
    for lv in (profile.knee, profile.ankle):
        t = ETable(lv)
        np.testing.assert_allclose([t(x) for x in theta], lv.E(theta), atol=1e-12)
        assert t.area_m2 == lv.area_m2


def test_provisional_profile_regenerates_the_shipped_json():
    assert provisional_profile().to_json() == _shipped()


def test_provisional_model_responds_to_measures():
    base = provisional_profile()
    tighter = provisional_profile(KimonoMeasures(stretch_limit=0.0))
    assert np.all(tighter.knee.E_m < base.knee.E_m)
    narrow = provisional_profile(KimonoMeasures(part_fraction=0.0))
    np.testing.assert_allclose(narrow.ankle.E_m, narrow.ankle.E_m[0])  # no parting: a circle
    assert len(provisional_profile(n_theta=12).knee.E_m) == 12


# ---------------------------------------------------------------- bad profile files

def _write(tmp_path, data) -> str:
    p = tmp_path / "bad_profile.json"
    p.write_text(json.dumps(data))
    return str(p)


def _bad(tmp_path, mutate, *needles):
    data = copy.deepcopy(_shipped())
    mutate(data)
    p = _write(tmp_path, data)
    with pytest.raises(KitsukeInputError) as e:
        load_profile(p)
    msg = str(e.value)
    assert msg.startswith(p + ":"), msg
    for n in needles:
        assert n in msg, (n, msg)


def test_wrong_schema(tmp_path):
    _bad(tmp_path, lambda d: d.update(schema="something/else"), "schema")
    _bad(tmp_path, lambda d: d.pop("schema"), "schema")
    _bad(tmp_path, lambda d: d.update(schema_version=3), "schema_version 3 unsupported (this kitsuke reads 1 or 2)")
    _bad(tmp_path, lambda d: d.pop("schema_version"), "no schema_version (this kitsuke reads 1 or 2)")


def test_wrong_E_length(tmp_path):
    _bad(tmp_path, lambda d: d["levels"]["knee"]["E_m"].pop(), "levels.knee.E_m", "36")
    _bad(tmp_path, lambda d: d["levels"]["ankle"].update(E_m=0.3), "levels.ankle.E_m")


def test_negative_or_bad_E(tmp_path):
    def neg(d):
        d["levels"]["ankle"]["E_m"][3] = -0.2

    _bad(tmp_path, neg, "levels.ankle.E_m[3]", "positive")

    def zero(d):
        d["levels"]["knee"]["E_m"][0] = 0

    _bad(tmp_path, zero, "levels.knee.E_m[0]")

    def text(d):
        d["levels"]["knee"]["E_m"][5] = "wide"

    _bad(tmp_path, text, "levels.knee.E_m[5]", "number")


def test_non_uniform_theta(tmp_path):
    def skew(d):
        d["theta_deg"][4] = 21.0

    _bad(tmp_path, skew, "theta_deg", "uniform")
    _bad(tmp_path, lambda d: d.update(theta_deg=[0.0]), "theta_deg")
    _bad(tmp_path, lambda d: d.update(theta_deg=[float(i) * 10 for i in range(36)]), "theta_deg")


def test_missing_levels_and_rest_ellipse(tmp_path):
    _bad(tmp_path, lambda d: d.pop("levels"), "levels")
    _bad(tmp_path, lambda d: d["levels"].pop("ankle"), "levels.ankle")

    def no_axis(d):
        del d["levels"]["knee"]["rest_ellipse"]["semi_axis_forward_m"]

    _bad(tmp_path, no_axis, "levels.knee.rest_ellipse.semi_axis_forward_m")
    _bad(tmp_path, lambda d: d["levels"]["ankle"].pop("rest_ellipse"), "levels.ankle.rest_ellipse")


def test_invalid_json_names_line(tmp_path):
    p = tmp_path / "broken.json"
    p.write_text('{\n "schema": "kitsuke/constraint-profile",\n "levels": {,\n}\n')
    with pytest.raises(KitsukeInputError) as e:
        load_profile(p)
    assert str(e.value).startswith(f"{p}:3: invalid JSON")


def test_a_garment_file_given_as_a_profile_is_named_as_one(tmp_path):
    """--profile mine.toml read "mine.toml:1: invalid JSON"."""
    garment = tmp_path / "mine.toml"
    garment.write_text("[garment]\nname = 'mine'\n")
    with pytest.raises(KitsukeInputError, match=r"a garment file \(TOML\), not a constraint profile"):
        load_profile(garment)


def test_missing_file(tmp_path):
    p = tmp_path / "nope.json"
    with pytest.raises(KitsukeInputError, match=r"nope.json: no such profile file or shipped profile \(shipped: "):
        load_profile(p)
    (tmp_path / "folder.json").mkdir()
    with pytest.raises(KitsukeInputError, match="cannot read profile"):  # there, but not a file
        load_profile(tmp_path / "folder.json")


def test_profile_from_json_rejects_non_object():
    with pytest.raises(KitsukeInputError, match="schema"):
        profile_from_json([1, 2, 3], "list.json")


# ---------------------------------------------------------------- each leg's reach

def _acquired_json() -> dict:
    ref = resources.files("kitsuke.correction").joinpath("data", "komon-M.json")
    return json.loads(ref.read_text(encoding="utf-8"))


@pytest.mark.parametrize("name", ["komon-S", "komon-M", "komon-L", "furisode-M", "yukata-M"])
def test_every_acquired_profile_has_both_legs_reach_from_its_sweeps(name):
    ref = resources.files("kitsuke.correction").joinpath("data", f"{name}.json")
    p = profile_from_json(json.loads(ref.read_text(encoding="utf-8")), name)
    for lv in LEVELS:
        reach = p.level(lv).reach
        assert reach is not None and reach.phi_deg[0] == 90.0 and reach.phi_deg[-1] == 270.0
        np.testing.assert_array_equal(reach.phi_deg, p.provenance["sweep_phi_deg"])
        for sd in "lr":
            assert np.all(reach.R_m[sd] > 0.03) and np.all(reach.R_m[sd] < 0.4), (lv, sd)
            # R is how far the moved joint went from where it stood: the boundary's
            # left-minus-right vector d, less that move, is the same rest vector at every φ
            phi = np.radians(reach.phi_deg)
            move = reach.R_m[sd][:, None] * np.stack([(1.0 if sd == "r" else -1.0) * np.cos(phi), np.sin(phi)], 1)
            d = np.array(p.provenance["boundary_d_m"][lv][sd])
            rest = d + move if sd == "r" else d - move
            np.testing.assert_allclose(rest, np.tile(rest[0], (len(rest), 1)), atol=2e-5, err_msg=f"{lv} {sd}")
            assert rest[0][0] > 0.1 and abs(rest[0][1]) < 1e-4  # side by side, left of right


def test_reach_round_trips_and_interpolates(profile):
    again = profile_from_json(json.loads(json.dumps(profile.to_json())), "again")
    for lv in LEVELS:
        a, b = profile.level(lv).reach, again.level(lv).reach
        for sd in "lr":
            np.testing.assert_allclose(a.R_m[sd], b.R_m[sd], atol=1e-9)
    reach = profile.ankle.reach
    R = reach.R_m
    # on the grid: φ = 90° forward, 180° out to the leg's own side, 270° back; θ mirrored for the left
    assert float(reach.R("r", math.pi / 2)) == pytest.approx(R["r"][0])
    assert float(reach.R("r", math.pi)) == pytest.approx(R["r"][18])  # right leg: out is -lateral
    assert float(reach.R("l", 0.0)) == pytest.approx(R["l"][18])  # left leg: out is +lateral
    assert float(reach.R("l", -math.pi / 2)) == pytest.approx(R["l"][-1])
    # inward (toward the other leg), unmeasured: halfway along the bridge from 270° to 90°
    assert float(reach.R("r", 0.0)) == pytest.approx(0.5 * (R["r"][0] + R["r"][-1]))
    assert float(reach.R("l", math.pi)) == pytest.approx(0.5 * (R["l"][0] + R["l"][-1]))


def test_version_1_profile_loads_without_reach():
    data = _acquired_json()
    data["schema_version"] = 1
    for lv in LEVELS:
        data["levels"][lv].pop("reach")
    p = profile_from_json(data, "v1.json")
    assert p.knee.reach is None and p.ankle.reach is None


def _bad_reach(tmp_path, mutate, *needles):
    data = _acquired_json()
    mutate(data["levels"]["knee"]["reach"])
    p = _write(tmp_path, data)
    with pytest.raises(KitsukeInputError) as e:
        load_profile(p)
    for n in needles:
        assert n in str(e.value), (n, str(e.value))


def test_bad_reach_fields(tmp_path):
    _bad_reach(tmp_path, lambda r: r["R_m"]["l"].pop(), "levels.knee.reach.R_m.l", "37")
    _bad_reach(tmp_path, lambda r: r["R_m"]["r"].__setitem__(3, -0.1), "levels.knee.reach.R_m.r[3]", "positive")
    _bad_reach(tmp_path, lambda r: r.pop("R_m"), "levels.knee.reach.R_m missing")
    _bad_reach(tmp_path, lambda r: r["phi_deg"].__setitem__(2, 99.0), "levels.knee.reach.phi_deg", "uniform")
    _bad_reach(tmp_path, lambda r: r["phi_deg"].__setitem__(0, "x"), "levels.knee.reach.phi_deg[0]")


def test_a_length_no_region_can_have_is_refused(tmp_path):
    """1e-300 passed as positive once and overflowed the corrector's arithmetic."""
    def tiny(d):
        d["levels"]["knee"]["E_m"][2] = 1e-300

    _bad(tmp_path, tiny, "levels.knee.E_m[2]", "must be a length of 0.001-3 m")

    def huge(d):
        d["levels"]["ankle"]["rest_ellipse"]["semi_axis_lateral_m"] = 1e300

    _bad(tmp_path, huge, "levels.ankle.rest_ellipse.semi_axis_lateral_m", "0.001-3 m")


def test_wrongly_typed_fields_get_one_message_each(tmp_path):
    _bad(tmp_path, lambda d: d["theta_deg"].__setitem__(1, "five"), "theta_deg[1] must be a number")
    _bad(tmp_path, lambda d: d.update(theta_deg={"a": 1, "b": 2}), "theta_deg must be a list")
    _bad(tmp_path, lambda d: d.update(provenance="acquired"), "provenance must be an object")
    _bad(tmp_path, lambda d: d.update(name={"first": "komon"}), "name must be a non-empty string")
    _bad(tmp_path, lambda d: d.update(provisional="yes"), "provisional must be true or false")
    _bad(tmp_path, lambda d: d["levels"]["ankle"]["E_m"].__setitem__(1, True), "levels.ankle.E_m[1] must be a number, got true")
    # an object given as another type read "missing" (a walkthrough's "levels": [1, 2])
    _bad(tmp_path, lambda d: d.update(levels=[1, 2]), "levels must be an object, got a list")
    _bad(tmp_path, lambda d: d["levels"].update(knee="wide"), "levels.knee must be an object, got a string")
    _bad(tmp_path, lambda d: d["levels"]["ankle"].update(rest_ellipse=-5),
         "levels.ankle.rest_ellipse must be an object, got a number")
    _bad(tmp_path, lambda d: d["levels"].pop("knee"), "levels.knee missing")


def test_a_number_written_as_a_string_or_a_version_as_true_is_refused(tmp_path):
    _bad(tmp_path, lambda d: d["levels"]["knee"]["E_m"].__setitem__(0, "0.3"),
         'levels.knee.E_m[0] must be a number, got "0.3"')
    _bad(tmp_path, lambda d: d.update(schema_version=True), "schema_version true unsupported")


def _rename(obj, old, new):
    obj[new] = obj.pop(old)


@pytest.mark.parametrize(("mutate", "expect"), [
    # without its reach the Bandai kick corrected quietly to step x 0.89, against 0.55
    (lambda d: _rename(d["levels"]["knee"], "reach", "rech"),
     "levels.knee.rech: not a field of a constraint profile (did you mean reach?)"),
    (lambda d: d.update(provisonal=False), "provisonal: not a field of a constraint profile (did you mean provisional?)"),
    (lambda d: _rename(d["levels"], "ankle", "ankles"), "levels.ankles: not a field"),
    (lambda d: d["levels"]["knee"]["rest_ellipse"].update(angle_deg=0), "levels.knee.rest_ellipse.angle_deg: not a field"),
    (lambda d: d["levels"]["ankle"]["reach"].update(R=1), "levels.ankle.reach.R: not a field"),
    (lambda d: _rename(d["levels"]["ankle"]["reach"]["R_m"], "l", "left"), "levels.ankle.reach.R_m.left: not a field"),
])
def test_a_field_a_profile_does_not_have_is_refused(tmp_path, mutate, expect):
    data = _acquired_json()
    mutate(data)
    p = _write(tmp_path, data)
    with pytest.raises(KitsukeInputError) as e:
        load_profile(p)
    assert str(e.value).startswith(f"{p}: {expect}"), str(e.value)


def test_a_reach_at_one_level_only_a_missing_axis_or_a_huge_number_is_one_line(tmp_path):
    """A reach at one level only was corrected with no reach at all, quietly, under the name
    ``paper`` (the Bandai kick's row read as paper-no-reach's); a whole number past 1e308
    raised OverflowError; a missing semi-axis was "must be a number, got null"."""
    data = _acquired_json()
    del data["levels"]["ankle"]["reach"]
    with pytest.raises(KitsukeInputError, match=r"levels.ankle.reach missing where levels.knee has one"):
        load_profile(_write(tmp_path, data))
    _bad(tmp_path, lambda d: d["levels"]["knee"]["E_m"].__setitem__(0, 10**400),
         "levels.knee.E_m[0] must be finite, got a number of 401 digits")
    _bad(tmp_path, lambda d: d["levels"]["knee"]["rest_ellipse"].pop("semi_axis_forward_m"),
         "levels.knee.rest_ellipse.semi_axis_forward_m missing")


def test_an_area_that_disagrees_with_the_semi_axes_is_refused(tmp_path):
    # the file's area_m2 is derived from the semi-axes and not read: an edit to it alone would be ignored
    _bad(tmp_path, lambda d: d["levels"]["ankle"]["rest_ellipse"].update(area_m2=float("nan")),
         "levels.ankle.rest_ellipse.area_m2 must be finite")
    _bad(tmp_path, lambda d: d["levels"]["knee"]["rest_ellipse"].update(area_m2=0.5),
         "levels.knee.rest_ellipse.area_m2 is 0.5 but the semi-axes give")
    data = copy.deepcopy(_shipped())
    del data["levels"]["knee"]["rest_ellipse"]["area_m2"]  # absent: nothing to disagree
    assert load_profile(_write(tmp_path, data)).knee.area_m2 > 0


def test_a_file_that_is_not_utf8_or_nests_too_deep_is_one_line(tmp_path):
    p = tmp_path / "latin1.json"
    p.write_bytes('{"name": "kimono \xe9"}'.encode("latin-1"))
    with pytest.raises(KitsukeInputError, match=r"latin1.json: profile is not UTF-8 text \(byte 17\)"):
        load_profile(p)
    p = tmp_path / "deep.json"
    p.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(KitsukeInputError, match="deep.json: JSON nested too deep"):
        load_profile(p)


def test_a_shipped_profile_loads_by_name_and_an_unknown_name_lists_them(tmp_path, monkeypatch):
    from kitsuke.correction.profile import shipped_profiles

    assert {"komon-M", "komon-S", "komon-L", "furisode-M", "yukata-M", "provisional_komon_M"} <= set(shipped_profiles())
    by_name = load_profile("komon-L")
    by_path = load_profile(resources.files("kitsuke.correction").joinpath("data", "komon-L.json"))
    np.testing.assert_array_equal(by_name.knee.E_m, by_path.knee.E_m)
    assert load_profile().name == load_profile("komon-M").name
    with pytest.raises(KitsukeInputError, match=r"komon-XL: no such profile file or shipped profile \(shipped: .*komon-L"):
        load_profile("komon-XL")
    assert load_profile("komon-L.json").name == by_name.name  # the shipped file's own name, too
    with pytest.raises(KitsukeInputError, match=r"komon-XL.json: no such profile file or shipped profile"):
        load_profile("komon-XL.json")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "komon-S").mkdir()  # a folder of that name does not hide the shipped profile
    assert load_profile("komon-S").name == load_profile(resources.files("kitsuke.correction").joinpath(
        "data", "komon-S.json")).name
    # a file of that name in the working folder is the file, not the shipped one
    (tmp_path / "komon-L").write_text("not json")
    with pytest.raises(KitsukeInputError, match="komon-L"):
        load_profile("komon-L")
