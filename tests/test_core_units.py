"""Unit inference from the leg length."""

import math

import pytest

from kitsuke.core.mapping import leg_length_m
from kitsuke.core.units import UNITS_M, infer_units, scale_for
from kitsuke.errors import KitsukeInputError

LEG_M = 0.84


@pytest.mark.parametrize(
    "units, leg",
    [
        ("m", LEG_M),
        ("cm", LEG_M * 100),
        ("mm", LEG_M * 1000),
        ("in", LEG_M / 0.0254),
        ("cmu", LEG_M * 0.45 / 0.0254),  # 1 CMU unit = 1/0.45 inch
        ("ft", LEG_M / 0.3048),
    ],
)
def test_infer_units_typical_leg(units, leg):
    assert infer_units(leg, "f.bvh") == units
    assert leg * scale_for(units) == pytest.approx(LEG_M)


@pytest.mark.parametrize("leg_m", [0.7, 0.85, 1.0, 1.1])
def test_inches_versus_cmu_over_adult_legs(leg_m):
    # inches and CMU units differ by only 2.22x: over adult leg lengths
    # (0.7-1.1 m, the range the real clips span) both must still be told apart
    assert infer_units(leg_m / 0.0254, "f") == "in"
    assert infer_units(leg_m / UNITS_M["cmu"], "f") == "cmu"
    assert infer_units(leg_m * 100, "f") == "cm"


def test_cmu_unit_value():
    assert UNITS_M["cmu"] == pytest.approx(0.05644, abs=1e-5)


@pytest.mark.parametrize("leg", [0.0, -1.0, math.nan, math.inf, 1e-3, 0.1, 1e7, 268.8])
def test_implausible_leg_raises(leg):
    with pytest.raises(KitsukeInputError) as e:
        infer_units(leg, "weird.bvh")
    assert str(e.value).startswith("weird.bvh: ")


def test_scale_for_unknown_unit():
    with pytest.raises(KitsukeInputError, match="unknown unit 'furlong'") as e:
        scale_for("furlong")
    assert e.value.where == "--units"
    assert scale_for("cm") == 0.01


def test_real_clip_units(read_clip, clip_info, clip_stem):
    stem = clip_stem
    clip = read_clip(stem)
    assert clip.units == clip_info[stem][2]
    assert clip.units_inferred
    assert clip.scale_m == UNITS_M[clip.units]
    leg = leg_length_m(clip.motion.skeleton, clip.mapping.joints)
    assert 0.7 <= leg <= 1.1
    # the file-unit leg length gives back the same unit
    assert infer_units(leg / clip.scale_m, stem) == clip.units


def test_forced_units_are_used(mocap_dir):
    from kitsuke.source.bvh import read_bvh

    clip = read_bvh(mocap_dir / "bandai_bow_normal_001.bvh", units="cm")
    assert clip.units == "cm" and not clip.units_inferred
    leg = leg_length_m(clip.motion.skeleton, clip.mapping.joints)
    assert leg == pytest.approx(0.801, abs=0.01)
    # units that make no person's legs are refused, pointing at the ones the leg length gives
    for units, metres in (("mm", "0.0801"), ("m", "80.1")):
        with pytest.raises(KitsukeInputError, match=rf"--units {units} makes the legs {metres} m long, not a "
                                                    r"person's \(0.1-3 m\); the leg length points to --units cm"):
            read_bvh(mocap_dir / "bandai_bow_normal_001.bvh", units=units)
    with pytest.raises(KitsukeInputError, match="unknown unit"):
        read_bvh(mocap_dir / "bandai_bow_normal_001.bvh", units="parsec")


def test_given_units_may_make_a_child_or_a_tall_rig_that_inference_refuses():
    from kitsuke.core.units import check_given_units

    with pytest.raises(KitsukeInputError, match="cannot infer units"):
        infer_units(144.0, "giant.bvh")  # 1.44 m legs in cm: past what inference takes for an adult
    check_given_units(144.0, "cm", "giant.bvh")
    check_given_units(30.0, "cm", "child.bvh")
    with pytest.raises(KitsukeInputError, match="makes the legs 0.03 m long"):
        check_given_units(30.0, "mm", "child.bvh")


@pytest.mark.parametrize(("leg", "readings"), [
    (48.0, "0.48 m in cm, 1.22 m in in"),  # a child in cm: it was read as an adult in inches, 1.22 m legs
    (53.0, "0.53 m in cm, 1.35 m in in"),
])
def test_a_leg_no_unit_makes_an_adults_is_refused_not_guessed(leg, readings):
    with pytest.raises(KitsukeInputError, match=r"no unit makes it an adult's, 0.6-1.2 m; it reads .*give --units$") as e:
        infer_units(leg, "child.bvh")
    assert readings in str(e.value)


def test_an_adult_in_decimetres_is_told_to_give_them():
    """An adult's leg in decimetres (8.2: once read as CMU units, 0.46 m) is refused, and the
    refusal says that dm would make it one, not that it is a child's or a giant's."""
    with pytest.raises(KitsukeInputError, match=r"in dm it is 0.82 m, an adult's, but dm is never inferred .*"
                                                r"give --units dm$") as e:
        infer_units(8.2, "rig.bvh")
    assert "giant" not in str(e.value)


def test_decimetres_are_given_not_guessed():
    from kitsuke.core.units import check_given_units

    check_given_units(8.2, "dm", "rig.bvh")  # 0.82 m legs
    assert scale_for("dm") == 0.1
    assert infer_units(0.65 / UNITS_M["cmu"], "short.bvh") == "cmu"  # a short adult's CMU clip: 1.15 m in dm


@pytest.mark.parametrize("leg, units", [(60.0, "cm"), (120.0, "cm"), (0.6, "m"), (1.2, "m")])
def test_the_plausible_range_takes_its_ends(leg, units):
    """A leg of exactly 0.6 or 1.2 m (PLAUSIBLE_LEG_M's ends) is an adult's."""
    assert infer_units(leg, "f.bvh") == units
