"""Garment TOML: presets, validation messages, fit against the body."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from kitsuke.cloth.body import CollisionBody, body_measures
from kitsuke.cloth.garment import (
    PRESET_HEIGHT_M,
    PRESETS,
    garment_from_toml,
    load_garment,
    tailored,
)
from kitsuke.cloth.mesh import RestBody
from kitsuke.cloth.simulation import check_fit
from kitsuke.errors import KitsukeInputError


@pytest.mark.parametrize("name", PRESETS)
def test_presets_load_in_si_units(name):
    g = load_garment(name)
    assert g.name == name
    assert 0.2 < g.sode_take_m < 1.2 and 0.1 < g.mass_kg_m2 < 1.0
    import tomllib
    from importlib import resources

    written = tomllib.loads(resources.files("kitsuke.cloth").joinpath(f"data/{name}.toml").read_text(encoding="utf-8"))
    assert g.mass_kg_m2 == pytest.approx(_find(written, "mass_g_m2") / 1000)  # g/m² as written, kg/m² read
    assert len(g.sha256) == 64


def test_furisode_has_long_sleeves_and_yukata_is_light():
    assert load_garment("furisode").sode_take_m >= 0.95 > load_garment("komon").sode_take_m
    assert load_garment("yukata").mass_kg_m2 < load_garment("komon").mass_kg_m2


def _komon_text() -> str:
    from importlib import resources

    return resources.files("kitsuke.cloth").joinpath("data/komon.toml").read_text("utf-8")


@pytest.mark.parametrize(
    "old, new, expect",
    [
        ("sode_take_cm = 49", "sode_take_cm = 5", "[measures] sode_take_cm: 5 is outside"),
        ("sode_take_cm = 49", "sode_take_cm = \"long\"", "[measures] sode_take_cm: must be a number"),
        ("yuki_cm = 65", "", "[measures] yuki_cm: missing"),
        ("stretch_limit = 0.03", "stretch_limit = 0.9", "[fabric] stretch_limit"),
        ('ground = "#2b4c7e"', 'ground = "blue"', "[look] ground: must be a colour"),
        # int(s, 16) reads each of these: a traceback in the renderer, or another colour
        ('ground = "#2b4c7e"', 'ground = "#2b4c7 "', "[look] ground: must be a colour '#rrggbb', got '#2b4c7 '"),
        ('ground = "#2b4c7e"', 'ground = "# 2b4c7"', "[look] ground: must be a colour"),
        ('ground = "#2b4c7e"', 'ground = "#-2b4c7"', "[look] ground: must be a colour"),
        ('ground = "#2b4c7e"', 'ground = "#2b_4c7"', "[look] ground: must be a colour"),
        ('kind = "komon"', 'kind = ["a", "b"]', "[garment] kind: must be a word"),
        ('kind = "komon"', 'kind = ""', "[garment] kind: must be a word"),
        ('pattern = "asanoha"', 'pattern = "paisley"', "[look] pattern"),
        ("[fabric]", "[fabrik]", "[fabric]: section missing"),
        ("mitake_cm = 160", "mitake_cm = = 160", "not valid TOML"),
        # float() of the first overflowed; Python will not read the second as a whole number at all
        ("mitake_cm = 160", "mitake_cm = 1" + "0" * 400, "[measures] mitake_cm: a number of 401 digits is outside"),
        ("mitake_cm = 160", "mitake_cm = 1" + "0" * 5000, "not valid TOML (Exceeds the limit (4300 digits)"),
        ("ushiro_haba_cm = 30", "ushiro_haba_cm = 30\nushiro_haba = 40",
         "[measures] ushiro_haba: not a field of a garment (did you mean ushiro_haba_cm?)"),
        ("stretch_limit = 0.03", "stretch_limit = 0.03\nzzz = 1", "[fabric] zzz: not a field of a garment (the fields are"),
        ("[look]", "[lining]\ncolour = 1\n[look]", "[lining]: not a section of a garment (garment, measures, fabric, look)"),
        ("bending = 0.5", "bending = true", "[fabric] bending: must be a number, got True"),  # TOML's true is no 1.0
        ("mass_g_m2 = 250", "mass_g_m2 = 20", "[fabric] mass_g_m2: 20 is outside 30..1000"),
        ('name = "komon"', 'name = ".hidden"', "[garment] name: must be a name without"),
        ('name = "komon"', 'name = "   "', "[garment] name: must be a name without"),
        ('obi_pattern = "ichimatsu"', 'obi_pattern = "paisley"', "[look] obi_pattern: one of"),
    ],
)
def test_bad_fields_get_one_message_each(old, new, expect):
    text = _komon_text().replace(old, new)
    with pytest.raises(KitsukeInputError) as exc:
        garment_from_toml(text, "bad.toml")
    assert str(exc.value).startswith("bad.toml: ")
    assert expect in str(exc.value)


def test_a_sleeve_as_wide_as_the_reach_less_10_cm_leaves_no_shoulder():
    """裄 is centre back to wrist: a 45 cm sleeve on a 54 cm yuki leaves 9 cm of shoulder, under the 10."""
    text = _komon_text().replace("sode_haba_cm = 33", "sode_haba_cm = 45", 1).replace("yuki_cm = 65", "yuki_cm = 54", 1)
    with pytest.raises(KitsukeInputError, match=r"\[measures\] sode_haba_cm: 45 leaves no shoulder inside yuki_cm 54"):
        garment_from_toml(text, "bad.toml")
    garment_from_toml(text.replace("yuki_cm = 54", "yuki_cm = 56", 1), "ok.toml")  # 11 cm: taken


@pytest.mark.parametrize("old, new", [("obi_height_cm = 8", "obi_height_cm = 0"), ("mitake_cm = 160", "mitake_cm = 190"),
                                      ("mass_g_m2 = 250", "mass_g_m2 = 30")])
def test_a_measure_at_the_end_of_its_range_is_taken(old, new):
    """The ranges include their ends (an obi's lower edge at the hip joints, 0 cm, is allowed)."""
    from kitsuke.cloth.garment import _FABRIC, _MEASURES_CM

    key, value = new.split(" = ")
    assert float(value) in ({**_MEASURES_CM, **_FABRIC}[key])  # one of the two ends
    text = _komon_text().replace(old, new, 1)
    assert text != _komon_text()
    garment_from_toml(text, "edge.toml")


def test_kind_defaults_to_the_name_and_the_cut_follows_kind_and_measures():
    """Without a kind line a garment's kind is its name; two garments share a cut (and so their
    profiles) only with the same kind and measurements, to the micrometre."""
    komon = garment_from_toml(_komon_text(), "k.toml")
    unnamed = garment_from_toml(_komon_text().replace('kind = "komon"\n', "", 1).replace('name = "komon"', 'name = "x"', 1),
                                "x.toml")
    assert unnamed.kind == "x" and unnamed.cut != komon.cut
    renamed = garment_from_toml(_komon_text().replace('name = "komon"', 'name = "mine"', 1), "m.toml")
    assert renamed.cut == komon.cut  # the name is not the cut
    longer = garment_from_toml(_komon_text().replace("mitake_cm = 160", "mitake_cm = 160.5", 1), "l.toml")
    assert longer.cut != komon.cut


def test_missing_garment_file_names_the_presets(tmp_path):
    with pytest.raises(KitsukeInputError, match="no such garment file \\(presets: komon"):
        load_garment(tmp_path / "nope.toml")
    with pytest.raises(KitsukeInputError, match="a folder, not a garment file \\(presets: komon"):
        load_garment(tmp_path)  # there: "no such garment file" sent the user looking


def test_tailored_scales_every_measure_and_keeps_the_fabric():
    komon = load_garment("komon")
    big = tailored(komon, 1.2 * PRESET_HEIGHT_M)
    assert big.mitake_m == pytest.approx(1.2 * komon.mitake_m)
    assert big.hem_width_m == pytest.approx(1.2 * komon.hem_width_m)
    assert big.yuki_m == pytest.approx(1.2 * komon.yuki_m) and big.obi_width_m == pytest.approx(1.2 * komon.obi_width_m)
    assert big.obi_height_m == pytest.approx(1.2 * komon.obi_height_m) and komon.obi_height_m > 0
    assert (big.mass_kg_m2, big.stretch_limit, big.friction, big.pattern) == (
        komon.mass_kg_m2, komon.stretch_limit, komon.friction, komon.pattern)
    assert "tailored x1.20" in big.name
    # an L body 1.2x taller than the preset's: too small as cut, fits when tailored
    body = CollisionBody.from_measures(body_measures("L").scaled(1.2))
    with pytest.raises(KitsukeInputError, match=r"garment too small for the body: .* needed to wrap hips of \d+ cm$"):
        check_fit(komon, body, RestBody.standard(body.measures))  # no hint: the caller's to give
    with pytest.raises(KitsukeInputError, match=r"hips of \d+ cm \(try this\)$"):
        check_fit(komon, body, RestBody.standard(body.measures), "(try this)")
    check_fit(tailored(komon, body.measures.height_m), body, RestBody.standard(body.measures))
    with pytest.raises(ValueError):
        tailored(komon, 0.0)


@pytest.mark.parametrize(
    "old, new, expect",
    [
        ("[look]", "[look_]", "[look]: must be a section"),
        ('name = "komon"', 'name = "../../evil"', "[garment] name: must be a name without"),
        ('name = "komon"', "name = 5", "[garment] name: must be a name without"),
    ],
)
def test_a_name_that_would_leave_its_folder_or_a_look_that_is_no_table(old, new, expect):
    text = _komon_text().replace(old, new, 1)
    assert text != _komon_text()
    if new == "[look_]":
        text = 'look = "x"\n' + text  # a key at the top, where the table should be
    with pytest.raises(KitsukeInputError, match=re.escape(expect)):
        garment_from_toml(text, "bad.toml")


def test_toml_nested_too_deep_is_one_line():
    with pytest.raises(KitsukeInputError, match="bad.toml: TOML nested too deep"):
        garment_from_toml("x = " + "[" * 100_000 + "]" * 100_000, "bad.toml")


@pytest.mark.parametrize("name", ["振袖・赤", "ゆかた（夏）", "浴衣　紺", "komon, blue", "Mother's furisode", "yukata #2"])
def test_a_name_as_a_shop_writes_it_is_taken(name):
    text = _komon_text().replace('name = "komon"', f'name = "{name}"', 1)
    assert garment_from_toml(text, "shop.toml").name == name


def test_the_recorded_hash_is_the_files_own(tmp_path):
    """A file saved with CRLF endings and a byte-order mark (as on Windows) is recorded by the
    SHA-256 of its bytes, what ``sha256sum`` says of it, not of the text read from it."""
    import hashlib

    path = tmp_path / "komon-crlf.toml"
    path.write_bytes(b"\xef\xbb\xbf" + _komon_text().replace("\n", "\r\n").encode("utf-8"))
    g = load_garment(path)
    assert g.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert g.mitake_m == load_garment("komon").mitake_m


def _find(table: dict, key: str):
    """``key``'s value wherever it sits in a parsed TOML document."""
    for k, v in table.items():
        if k == key:
            return v
        if isinstance(v, dict) and (found := _find(v, key)) is not None:
            return found
    return None


def test_an_image_pattern_is_read_from_beside_the_garment_file(tmp_path, monkeypatch):
    """``pattern = "pat.png"`` was looked for in the folder the command ran from: the same garment
    file dressed from its own folder and failed from any other."""
    import imageio.v3 as iio

    from kitsuke.render.scene import Look

    shop = tmp_path / "shop"
    shop.mkdir()
    iio.imwrite(shop / "pat.png", np.full((8, 8, 3), 200, np.uint8))
    (shop / "g.toml").write_text(_komon_text().replace('pattern = "asanoha"', 'pattern = "pat.png"'), "utf-8")
    monkeypatch.chdir(tmp_path)  # elsewhere
    g = load_garment("shop/g.toml")
    assert Path(g.pattern).resolve() == tmp_path / "shop" / "pat.png"
    assert Look.of(g).kimono.pattern is not None
    (shop / "pat.png").unlink()
    with pytest.raises(KitsukeInputError, match=r"^shop/g.toml: \[look\] pattern: no such image file 'pat.png'"):
        load_garment("shop/g.toml")
