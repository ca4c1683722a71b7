"""A kimono from the measurements a kimono maker uses, read from TOML.

The file gives centimetres and grams per square metre as a maker writes
them (身丈, 後幅, 前幅, 衽幅, 袖丈, 袖幅, 裄, obi width and height); ``Garment``
holds them in metres and kilograms. Presets: ``komon``, ``furisode``,
``yukata`` (``cloth/data/*.toml``). Every bad field gets its own message:
``FILE: [section] field: problem``.
"""

from __future__ import annotations

import difflib
import hashlib
import os
import re
import tomllib
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

from kitsuke.cloth.body import BODY_PRESETS
from kitsuke.errors import KitsukeInputError, read_text_file, shown_number

PRESETS = ("komon", "furisode", "yukata")
PATTERNS = ("asanoha", "seigaiha", "ichimatsu", "yagasuri", "plain")  # render.patterns.PATTERNS draws all but plain (tested)

# field -> (low, high) in the file's unit (cm, g/m², fraction)
_MEASURES_CM = {
    "mitake_cm": (120.0, 190.0),
    "ushiro_haba_cm": (22.0, 40.0),
    "mae_haba_cm": (16.0, 32.0),
    "okumi_haba_cm": (10.0, 20.0),
    "sode_take_cm": (25.0, 125.0),
    "sode_haba_cm": (20.0, 45.0),
    "yuki_cm": (50.0, 80.0),
    "obi_width_cm": (5.0, 35.0),
    "obi_height_cm": (0.0, 25.0),
}
_FABRIC = {
    "mass_g_m2": (30.0, 1000.0),
    "stretch_limit": (0.001, 0.3),
    "bending": (0.0, 1.0),
    "friction": (0.0, 2.0),
}


@dataclass(frozen=True)
class Garment:
    """One kimono, SI units.

    Attributes
    ----------
    name, kind
        Its name and kind (komon, furisode, yukata, or the file's own).
    mitake_m, ushiro_haba_m, mae_haba_m, okumi_haba_m
        身丈 body length; 後幅 back, 前幅 front and 衽幅 overlap widths at the hem.
    sode_take_m, sode_haba_m, yuki_m
        袖丈 sleeve drop, 袖幅 sleeve width along the arm, 裄 centre back to wrist.
    obi_width_m, obi_height_m
        The obi band's worn height, and its lower edge above the hip joints.
    mass_kg_m2, stretch_limit, bending, friction
        Fabric mass per area; the largest edge strain allowed (fraction);
        bending stiffness 0..1; friction coefficient against the body.
    pattern, ground, figure, obi_colour, obi_pattern
        The look: pattern name or image path (a garment file's relative one read from its
        folder), colours ``#rrggbb``.
    source, sha256
        The TOML file and its hash (provenance for acquired profiles).
    """

    name: str
    kind: str
    mitake_m: float
    ushiro_haba_m: float
    mae_haba_m: float
    okumi_haba_m: float
    sode_take_m: float
    sode_haba_m: float
    yuki_m: float
    obi_width_m: float
    obi_height_m: float
    mass_kg_m2: float
    stretch_limit: float
    bending: float
    friction: float
    pattern: str
    ground: str
    figure: str
    obi_colour: str
    obi_pattern: str
    source: str
    sha256: str

    @property
    def cut(self) -> tuple[str | float, ...]:
        """What shapes the cloth, and so a profile acquired on it: kind, measurements, fabric
        (not its name, look or file). Two garments of one cut share their profiles."""
        return (self.kind, *(round(getattr(self, f), 9) for f in _CUT_FIELDS))

    @property
    def hem_width_m(self) -> float:
        """Width of the skirt panels laid flat, edge to edge: 2 (後幅 + 前幅 + 衽幅), metres."""
        return 2.0 * (self.ushiro_haba_m + self.mae_haba_m + self.okumi_haba_m)


_CUT_FIELDS = ("mitake_m", "ushiro_haba_m", "mae_haba_m", "okumi_haba_m", "sode_take_m", "sode_haba_m", "yuki_m",
               "obi_width_m", "obi_height_m", "mass_kg_m2", "stretch_limit", "bending", "friction")
PRESET_HEIGHT_M = BODY_PRESETS["M"].height_m  # the presets are cut for the M body (1.60 m)
_LENGTHS = ("mitake_m", "ushiro_haba_m", "mae_haba_m", "okumi_haba_m", "sode_take_m", "sode_haba_m",
            "yuki_m", "obi_width_m", "obi_height_m")


def tailored(garment: Garment, height_m: float) -> Garment:
    """``garment`` cut for a body ``height_m`` tall: every measurement times height / 1.60 m.

    The presets are written for a 1.60 m body; a kimono is made to measure,
    so a taller character (the Character Creator clips, 1.9 m) gets the same
    kimono in proportion. The fabric is unchanged.
    """
    if not height_m > 0:
        raise ValueError(f"height must be positive, got {height_m}")
    f = height_m / PRESET_HEIGHT_M
    return replace(garment, name=f"{garment.name} (tailored x{f:.2f})",
                   **{k: getattr(garment, k) * f for k in _LENGTHS})


def _number(table: dict, section: str, key: str, bounds: tuple[float, float], where: str) -> float:
    if key not in table:
        raise KitsukeInputError(where, f"[{section}] {key}: missing")
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise KitsukeInputError(where, f"[{section}] {key}: must be a number, got {value!r}")
    lo, hi = bounds
    if not lo <= value <= hi:  # compared as read: float() of a whole number past 1e308 overflows
        raise KitsukeInputError(where, f"[{section}] {key}: {shown_number(value)} is outside {lo:g}..{hi:g}")
    return float(value)


def _colour(table: dict, key: str, default: str, where: str) -> str:
    value = table.get(key, default)
    if not (isinstance(value, str) and re.fullmatch(r"#[0-9a-fA-F]{6}", value)):  # int(, 16) took ' ', '-', '_'
        raise KitsukeInputError(where, f"[look] {key}: must be a colour '#rrggbb', got {value!r}")
    return value


_LOOK = ("pattern", "ground", "figure", "obi", "obi_pattern")
_FIELDS = {"garment": ("name", "kind"), "measures": tuple(_MEASURES_CM), "fabric": tuple(_FABRIC), "look": _LOOK}


def _unknown_fields(data: dict, where: str) -> None:
    """Refuse a section or field the garment does not have: a misspelt one would be ignored."""
    for section, table in data.items():
        if section not in _FIELDS:
            raise KitsukeInputError(where, f"[{section}]: not a section of a garment ({', '.join(_FIELDS)})")
        for key in table if isinstance(table, dict) else ():
            if key not in _FIELDS[section]:
                near = difflib.get_close_matches(key, _FIELDS[section], n=1)
                hint = f"did you mean {near[0]}?" if near else f"the fields are {', '.join(_FIELDS[section])}"
                raise KitsukeInputError(where, f"[{section}] {key}: not a field of a garment ({hint})")


def garment_from_toml(text: str, where: str, sha256: str | None = None) -> Garment:
    """Parse and validate a garment file's text; ``where`` names it in errors; ``sha256`` the
    file's own (of its bytes as stored), default that of ``text`` in UTF-8."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise KitsukeInputError(where, f"not valid TOML ({exc})") from None
    except RecursionError:
        raise KitsukeInputError(where, "TOML nested too deep to read") from None
    except ValueError as exc:  # a whole number of over 4,300 digits (Python's limit on reading one)
        raise KitsukeInputError(where, f"not valid TOML ({str(exc).split(':')[0]})") from None
    for section in ("garment", "measures", "fabric"):
        if not isinstance(data.get(section), dict):
            raise KitsukeInputError(where, f"[{section}]: section missing")
    g, m, f = data["garment"], data["measures"], data["fabric"]
    look = data.get("look", {})
    if not isinstance(look, dict):
        raise KitsukeInputError(where, f"[look]: must be a section, got {look!r}")
    _unknown_fields(data, where)
    name = g.get("name")
    if not isinstance(name, str) or not name.strip() or name.startswith(".") or re.search(r"[/\\\x00-\x1f\x7f]", name):
        raise KitsukeInputError(where, f"[garment] name: must be a name without / \\ or control characters, "
                                       f"not starting with '.' (it names the output files), got {name!r}")
    metres = {k: _number(m, "measures", k, b, where) / 100.0 for k, b in _MEASURES_CM.items()}  # keys as written
    fab = {k: _number(f, "fabric", k, b, where) for k, b in _FABRIC.items()}
    if metres["sode_haba_cm"] >= metres["yuki_cm"] - 0.1:  # at least 10 cm of shoulder inside the reach
        raise KitsukeInputError(
            where, f"[measures] sode_haba_cm: {m['sode_haba_cm']} leaves no shoulder inside yuki_cm {m['yuki_cm']}"
        )
    kind = g.get("kind", name)
    if not isinstance(kind, str) or not kind.strip():
        raise KitsukeInputError(where, f"[garment] kind: must be a word such as 'komon', got {kind!r}")
    pattern = look.get("pattern", "plain")
    if not isinstance(pattern, str) or not (pattern in PATTERNS or Path(pattern).suffix):
        raise KitsukeInputError(where, f"[look] pattern: one of {', '.join(PATTERNS)} or an image file, got {pattern!r}")
    obi_pattern = look.get("obi_pattern", "plain")
    if obi_pattern not in PATTERNS:
        raise KitsukeInputError(where, f"[look] obi_pattern: one of {', '.join(PATTERNS)}, got {obi_pattern!r}")
    return Garment(
        name=name,
        kind=kind,
        mitake_m=metres["mitake_cm"],
        ushiro_haba_m=metres["ushiro_haba_cm"],
        mae_haba_m=metres["mae_haba_cm"],
        okumi_haba_m=metres["okumi_haba_cm"],
        sode_take_m=metres["sode_take_cm"],
        sode_haba_m=metres["sode_haba_cm"],
        yuki_m=metres["yuki_cm"],
        obi_width_m=metres["obi_width_cm"],
        obi_height_m=metres["obi_height_cm"],
        mass_kg_m2=fab["mass_g_m2"] / 1000.0,
        stretch_limit=fab["stretch_limit"],
        bending=fab["bending"],
        friction=fab["friction"],
        pattern=pattern,
        ground=_colour(look, "ground", "#2b4c7e", where),
        figure=_colour(look, "figure", "#e8dcc0", where),
        obi_colour=_colour(look, "obi", "#b8860b", where),
        obi_pattern=obi_pattern,
        source=where,
        sha256=sha256 or hashlib.sha256(text.encode("utf-8")).hexdigest(),
    )


def load_garment(name_or_path: str | os.PathLike = "komon") -> Garment:
    """A preset by name (``komon``, ``furisode``, ``yukata``) or a TOML file by path."""
    if str(name_or_path) in PRESETS:
        raw = resources.files("kitsuke.cloth").joinpath(f"data/{name_or_path}.toml").read_bytes()
        return garment_from_toml(raw.decode("utf-8"), f"{name_or_path} (preset)", hashlib.sha256(raw).hexdigest())
    path = Path(name_or_path)
    if path.is_dir():  # it is there: "no such garment file" sent the user looking for it
        raise KitsukeInputError(str(path), f"a folder, not a garment file (presets: {', '.join(PRESETS)})")
    if not path.is_file():
        raise KitsukeInputError(str(path), f"no such garment file (presets: {', '.join(PRESETS)})")
    text = read_text_file(path, "garment file")  # its checks first: a file it refuses is not hashed
    garment = garment_from_toml(text, str(path), hashlib.sha256(path.read_bytes()).hexdigest())
    if garment.pattern in PATTERNS:
        return garment
    # An image named in the file is found beside it, as a web page's is: it was looked for in
    # whatever folder the command ran from, so a garment file worked from one folder only.
    image = path.parent / Path(garment.pattern).expanduser()
    if not image.is_file():
        raise KitsukeInputError(str(path), f"[look] pattern: no such image file {garment.pattern!r} "
                                           f"(a relative one is read from the garment file's folder)")
    return replace(garment, pattern=str(image))
