"""Constraint profile: E(θ) and K's rest ellipse for the knees and the ankles.

E(θ) is the largest floor-plane distance between the left and right joint at
which the kimono does not break, for the direction θ of the line joining them,
measured in the body frame from lateral (θ = 0: side by side) toward forward
(θ = 90°: one in front of the other). θ and θ + 180° are the same line, so E is
stored on a uniform grid over [0°, 180°) and interpolated periodically.

An acquired profile also carries each leg's reach: how far each joint may
move on its own from where it stands (below its hip), per floor direction φ.
E bounds the two joints relative to each other; the reach bounds each against
the pelvis, from which the skirt hangs (kitsuke's addition, README "Correction").
"""

from __future__ import annotations

import difflib
import json
import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from kitsuke.errors import KitsukeInputError, parse_json, read_text_file, shown_number

if TYPE_CHECKING:
    from kitsuke.cloth.garment import Garment

SCHEMA = "kitsuke/constraint-profile"
SCHEMA_VERSION = 2
READABLE_VERSIONS = (1, 2)  # version 1: no reach
SIDES = ("l", "r")
LEVELS = ("knee", "ankle")
DEFAULT_PROFILE = "komon-M.json"  # acquired from the cloth (kitsuke acquire, make profiles)


@dataclass(frozen=True)
class Reach:
    """How far one level's joint may move from below its hip, per leg and floor direction.

    φ runs from lateral toward forward for the right leg and mirrored for the
    left, so 90° is forward, 180° straight out to the leg's own side and 270°
    back, for either leg. The acquisition sweeps the outward half [90°, 270°];
    across the inward half (toward the other leg, where E binds first) R is
    bridged linearly from its value at 270° to its value at 90°.

    Attributes
    ----------
    phi_deg
        (M,) uniform directions from 90° to 270°, degrees.
    R_m
        Side ("l", "r") -> (M,) largest floor-plane distance of the joint from
        its hip's floor point at which the kimono does not break, metres.
    """

    phi_deg: np.ndarray
    R_m: dict[str, np.ndarray]

    def __post_init__(self) -> None:
        problem = reach_grid_problem(self.phi_deg)
        if problem is None and any(sd not in self.R_m or np.shape(self.R_m[sd]) != np.shape(self.phi_deg)
                                  for sd in SIDES):
            problem = "R_m needs one value per phi_deg for each of l and r"
        if problem is not None:
            raise ValueError(f"Reach: {problem}")

    def R(self, side: str, theta_rad: np.ndarray | float) -> np.ndarray:
        """Allowed distance (m) of ``side``'s joint from its hip, at body-frame direction(s) θ (rad).

        θ is the direction of the hip-to-joint floor vector measured from
        lateral (toward the left hip) to forward, as ``region.body_theta``.
        """
        theta = np.asarray(theta_rad, dtype=np.float64)
        phi = np.degrees(theta if side == "r" else math.pi - theta)
        phi = np.mod(phi - 90.0, 360.0) + 90.0  # in [90, 450)
        xs = np.append(self.phi_deg, self.phi_deg[0] + 360.0)
        ys = np.append(self.R_m[side], self.R_m[side][0])
        return np.interp(phi, xs, ys)


@dataclass(frozen=True)
class LevelRegion:
    """E and K for one level (knees or ankles).

    Attributes
    ----------
    E_m
        (N,) allowed separation in metres at θ = i · π/N, i = 0..N-1.
    rest_semi_axes_m
        (2,) K's rest cross-section ellipse: semi-axis along lateral, along forward.
    reach
        Each leg's reach at this level, or None (provisional and version-1 profiles).
    """

    E_m: np.ndarray
    rest_semi_axes_m: np.ndarray
    reach: Reach | None = None

    def __post_init__(self) -> None:
        e, axes = np.asarray(self.E_m, dtype=float), np.asarray(self.rest_semi_axes_m, dtype=float)
        lo, hi = LENGTH_RANGE_M
        # built in code, not read from a file: E of zero divided by zero, NaN or negative never corrected
        if e.ndim != 1 or len(e) < 2 or not (np.isfinite(e).all() and (e >= lo).all() and (e <= hi).all()):
            raise ValueError(f"LevelRegion: E_m must be 2 or more lengths of {lo:g}-{hi:g} m, got {self.E_m!r}")
        if axes.shape != (2,) or not (np.isfinite(axes).all() and (axes >= lo).all() and (axes <= hi).all()):
            raise ValueError(f"LevelRegion: rest_semi_axes_m must be 2 lengths of {lo:g}-{hi:g} m, "
                             f"got {self.rest_semi_axes_m!r}")

    @property
    def area_m2(self) -> float:
        """K's area A, m^2 (kept at run time: b = A / (π a))."""
        return float(math.pi * self.rest_semi_axes_m[0] * self.rest_semi_axes_m[1])

    @property
    def step_rad(self) -> float:
        """Spacing of the E samples over the half turn, radians (E is symmetric: θ and θ + π share a value)."""
        return math.pi / len(self.E_m)

    def E(self, theta_rad: np.ndarray | float) -> np.ndarray:
        """Allowed separation (m) at body-frame direction(s) θ (rad), period π."""
        n = len(self.E_m)
        x = np.mod(np.asarray(theta_rad, dtype=np.float64), math.pi) / self.step_rad
        i0 = np.floor(x).astype(np.int64) % n
        w = x - np.floor(x)
        return (1.0 - w) * self.E_m[i0] + w * self.E_m[(i0 + 1) % n]


@dataclass(frozen=True)
class ConstraintProfile:
    """Both levels' regions plus where they came from.

    Attributes
    ----------
    name
        Short label, e.g. "komon-M".
    knee, ankle
        The two levels.
    provisional
        True for a profile not measured from the cloth simulation.
    provenance
        Free-form record of how it was made (method, garment, body, version, date).
    source
        Where it was read from: a file's path, ``kitsuke:NAME.json`` for a shipped one, empty
        for one made in memory (not compared: the same profile read from two places is equal).
    """

    name: str
    knee: LevelRegion
    ankle: LevelRegion
    provisional: bool
    provenance: dict = field(default_factory=dict)
    source: str = field(default="", compare=False)

    @property
    def label(self) -> str:
        """Its name, and the file it came from where that is not a shipped one: an acquired
        profile bears its garment's and body's name (``komon-M``), as the shipped one does."""
        shipped = not self.source or self.source.startswith("kitsuke:")
        return self.name if shipped else f"{self.name} from {self.source}"

    def level(self, name: str) -> LevelRegion:
        """The region of ``name``, "knee" or "ankle" (KeyError otherwise)."""
        if name not in LEVELS:
            raise KeyError(name)
        return self.knee if name == "knee" else self.ankle

    def to_json(self) -> dict:
        """The profile as the JSON object ``load_profile`` reads (schema ``SCHEMA``)."""
        n = len(self.knee.E_m)
        return {
            "schema": SCHEMA,
            "schema_version": SCHEMA_VERSION,
            "name": self.name,
            "provisional": self.provisional,
            "theta_deg": [round(i * 180.0 / n, 9) for i in range(n)],
            "levels": {lv: _level_json(self.level(lv)) for lv in LEVELS},
            "provenance": self.provenance,
        }


def _level_json(level: LevelRegion) -> dict:
    out = {
        "E_m": [round(float(v), 9) for v in level.E_m],
        "rest_ellipse": {
            "semi_axis_lateral_m": round(float(level.rest_semi_axes_m[0]), 9),
            "semi_axis_forward_m": round(float(level.rest_semi_axes_m[1]), 9),
            "area_m2": round(level.area_m2, 9),
        },
    }
    if level.reach is not None:
        out["reach"] = {
            "phi_deg": [round(float(v), 9) for v in level.reach.phi_deg],
            "R_m": {sd: [round(float(v), 9) for v in level.reach.R_m[sd]] for sd in SIDES},
        }
    return out


def reach_grid_problem(phi_deg: np.ndarray) -> str | None:
    """What is wrong with a reach's direction grid (None: a uniform grid from 90° to 270°)."""
    phi = np.asarray(phi_deg, dtype=float)
    if phi.ndim != 1 or len(phi) < 2:
        return "phi_deg must list at least 2 angles"
    if not (np.isclose(phi[0], 90.0) and np.isclose(phi[-1], 270.0)
            and np.allclose(np.diff(phi), 180.0 / (len(phi) - 1), atol=1e-6)):
        return "phi_deg must be a uniform grid from 90 to 270"
    return None


def _reach_from_json(d, where: str, lv: str) -> Reach:
    if not isinstance(d, dict):
        raise KitsukeInputError(where, _not_object(f"levels.{lv}.reach", d))
    _known_fields(d, "reach", where, f"levels.{lv}.reach.")
    phi = d.get("phi_deg")
    if not isinstance(phi, list) or len(phi) < 2:
        raise KitsukeInputError(where, f"levels.{lv}.reach.phi_deg must be a list of at least 2 angles")
    phi_deg = np.array([_finite(v, where, f"levels.{lv}.reach.phi_deg[{i}]") for i, v in enumerate(phi)])
    problem = reach_grid_problem(phi_deg)
    if problem is not None:
        raise KitsukeInputError(where, f"levels.{lv}.reach.{problem}")
    r = d.get("R_m")
    if not isinstance(r, dict):
        raise KitsukeInputError(where, f"levels.{lv}.reach.R_m missing" if r is None
                                else _not_object(f"levels.{lv}.reach.R_m", r))
    _known_fields(r, "R_m", where, f"levels.{lv}.reach.R_m.")
    R_m = {}
    for sd in SIDES:
        vals = r.get(sd)
        if not isinstance(vals, list) or len(vals) != len(phi_deg):
            raise KitsukeInputError(where, f"levels.{lv}.reach.R_m.{sd} must list {len(phi_deg)} values, one per phi_deg")
        R_m[sd] = np.array([_positive(v, where, f"levels.{lv}.reach.R_m.{sd}[{i}]") for i, v in enumerate(vals)])
    return Reach(phi_deg, R_m)


#: The fields each object of a profile has (provenance is free-form): a misspelt one, read as
#: absent, made a profile without its reach that corrected quietly to other figures.
_FIELDS = {
    "": ("schema", "schema_version", "name", "provisional", "theta_deg", "levels", "provenance"),
    "levels": LEVELS,
    "level": ("E_m", "rest_ellipse", "reach"),
    "rest_ellipse": ("semi_axis_lateral_m", "semi_axis_forward_m", "area_m2"),
    "reach": ("phi_deg", "R_m"),
    "R_m": SIDES,
}


def _known_fields(obj: dict, kind: str, where: str, path: str) -> None:
    """Refuse a key of ``obj`` (at ``path``, dotted) that a profile's ``kind`` of object does not have."""
    for key in obj:
        if key not in _FIELDS[kind]:
            near = difflib.get_close_matches(str(key), _FIELDS[kind], n=1)
            hint = f"did you mean {near[0]}?" if near else f"the fields are {', '.join(_FIELDS[kind])}"
            raise KitsukeInputError(where, f"{path}{key}: not a field of a constraint profile ({hint})")


def _finite(value, where: str, field_name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):  # true read as 1 (a 1 m region), "0.3" as 0.3
        raise KitsukeInputError(where, f"{field_name} must be a number, got {json.dumps(value)}")
    try:
        v = float(value)
    except OverflowError:  # a whole number past 1e308
        v = math.inf
    if not math.isfinite(v):
        raise KitsukeInputError(where, f"{field_name} must be finite, got {shown_number(value)}")
    return v


#: The lengths a profile may hold (E, K's semi-axes, the reach), metres: a region smaller than a
#: millimetre or wider than a body is a broken file (the corrector's arithmetic overflows on 1e-300).
LENGTH_RANGE_M = (1e-3, 3.0)


def _positive(value, where: str, field_name: str) -> float:
    """A length in ``LENGTH_RANGE_M``, metres."""
    v = _finite(value, where, field_name)
    lo, hi = LENGTH_RANGE_M
    if v <= 0:
        raise KitsukeInputError(where, f"{field_name} must be positive and finite, got {value!r}")
    if not lo <= v <= hi:
        raise KitsukeInputError(where, f"{field_name} must be a length of {lo:g}-{hi:g} m, got {value!r}")
    return v


def _not_object(field: str, value: object) -> str:
    """``levels must be an object, got a list``: a field of the wrong JSON type (it read "missing")."""
    kinds = {list: "a list", str: "a string", bool: "true or false", int: "a number", float: "a number"}
    return f"{field} must be an object, got {kinds.get(type(value), type(value).__name__)}"


def profile_from_json(data: dict, where: str) -> ConstraintProfile:
    """Validate and build a profile from its JSON object; one clear error per bad field."""
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise KitsukeInputError(where, f"not a kitsuke constraint profile (schema must be {SCHEMA!r})")
    version = data.get("schema_version")
    if isinstance(version, bool) or version not in READABLE_VERSIONS:  # true == 1
        raise KitsukeInputError(
            where,
            f"schema_version {json.dumps(version)} unsupported (this kitsuke reads "
            f"{' or '.join(str(v) for v in READABLE_VERSIONS)})" if "schema_version" in data
            else f"no schema_version (this kitsuke reads {' or '.join(str(v) for v in READABLE_VERSIONS)})",
        )
    _known_fields(data, "", where, "")
    theta = data.get("theta_deg")
    if not isinstance(theta, list) or len(theta) < 2:
        raise KitsukeInputError(where, "theta_deg must be a list of at least 2 angles")
    n = len(theta)
    expected = np.arange(n) * 180.0 / n
    theta_deg = np.array([_finite(v, where, f"theta_deg[{i}]") for i, v in enumerate(theta)])
    if not np.allclose(theta_deg, expected, atol=1e-6):
        raise KitsukeInputError(where, f"theta_deg must be the uniform grid 0, {180 / n:g}, ... < 180")
    levels = data.get("levels")
    if not isinstance(levels, dict):
        raise KitsukeInputError(where, "levels missing" if levels is None else _not_object("levels", levels))
    _known_fields(levels, "levels", where, "levels.")
    built = {}
    for lv in LEVELS:
        d = levels.get(lv)
        if not isinstance(d, dict):
            raise KitsukeInputError(where, f"levels.{lv} missing" if d is None else _not_object(f"levels.{lv}", d))
        _known_fields(d, "level", where, f"levels.{lv}.")
        e = d.get("E_m")
        if not isinstance(e, list) or len(e) != n:
            raise KitsukeInputError(where, f"levels.{lv}.E_m must list {n} values, one per theta_deg")
        e_m = np.array([_positive(v, where, f"levels.{lv}.E_m[{i}]") for i, v in enumerate(e)])
        ell = d.get("rest_ellipse")
        if not isinstance(ell, dict):
            raise KitsukeInputError(where, f"levels.{lv}.rest_ellipse missing" if ell is None
                                    else _not_object(f"levels.{lv}.rest_ellipse", ell))
        _known_fields(ell, "rest_ellipse", where, f"levels.{lv}.rest_ellipse.")
        for k in ("semi_axis_lateral_m", "semi_axis_forward_m"):
            if k not in ell:
                raise KitsukeInputError(where, f"levels.{lv}.rest_ellipse.{k} missing")
        axes = np.array(
            [
                _positive(ell.get(k), where, f"levels.{lv}.rest_ellipse.{k}")
                for k in ("semi_axis_lateral_m", "semi_axis_forward_m")
            ]
        )
        if "area_m2" in ell:  # written for readers, derived from the semi-axes: an edit to it alone would be ignored
            area = _finite(ell["area_m2"], where, f"levels.{lv}.rest_ellipse.area_m2")
            derived = math.pi * axes[0] * axes[1]
            if not math.isclose(area, derived, rel_tol=1e-6, abs_tol=1e-8):
                raise KitsukeInputError(
                    where, f"levels.{lv}.rest_ellipse.area_m2 is {area!r} but the semi-axes give π a b = "
                           f"{derived:.9f} (it is derived from them: change the semi-axes, or remove it)")
        reach = _reach_from_json(d["reach"], where, lv) if "reach" in d else None
        built[lv] = LevelRegion(e_m, axes, reach)
    has = [lv for lv in LEVELS if built[lv].reach is not None]
    if len(has) == 1:  # the corrector takes the reach at both levels or neither: it was dropped quietly
        other = next(lv for lv in LEVELS if lv not in has)
        raise KitsukeInputError(where, f"levels.{other}.reach missing where levels.{has[0]} has one "
                                       "(each leg's reach is at both levels or neither)")
    name = data.get("name", Path(where).stem)
    if not isinstance(name, str) or not name.strip():
        raise KitsukeInputError(where, f"name must be a non-empty string, got {name!r}")
    if not isinstance(data.get("provisional", False), bool):
        raise KitsukeInputError(where, f"provisional must be true or false, got {data.get('provisional')!r}")
    provenance = data.get("provenance", {})
    if not isinstance(provenance, dict):
        raise KitsukeInputError(where, f"provenance must be an object, got {type(provenance).__name__}")
    return ConstraintProfile(
        name=name,
        knee=built["knee"],
        ankle=built["ankle"],
        provisional=data.get("provisional", False),
        provenance=dict(provenance),
        source=where,
    )


def shipped_profiles() -> tuple[str, ...]:
    """The names of the profiles shipped with kitsuke (``komon-M``, ..., ``provisional_komon_M``)."""
    data = resources.files("kitsuke.correction").joinpath("data")
    return tuple(sorted(p.name.removesuffix(".json") for p in data.iterdir() if p.name.endswith(".json")))


def load_profile(path: str | os.PathLike | None = None) -> ConstraintProfile:
    """Load a profile: a JSON file by path, or a shipped one by name (``komon-L``:
    ``shipped_profiles``); the packaged default (komon M) when ``path`` is None."""
    name = DEFAULT_PROFILE.removesuffix(".json") if path is None else str(path).removesuffix(".json")
    if name in shipped_profiles() and (path is None or not Path(path).is_file()):
        ref = resources.files("kitsuke.correction").joinpath("data", f"{name}.json")
        where, text = f"kitsuke:{name}.json", ref.read_text(encoding="utf-8")
    else:
        where = str(path)
        if not Path(where).exists():
            raise KitsukeInputError(where, f"no such profile file or shipped profile (shipped: "
                                           f"{', '.join(shipped_profiles())})")
        if Path(where).suffix.lower() == ".toml":  # read as JSON: "mine.toml:1: invalid JSON"
            raise KitsukeInputError(where, "a garment file (TOML), not a constraint profile (JSON); "
                                           "kitsuke acquire --garment measures one from it")
        text = read_text_file(where, "profile")
    return profile_from_json(parse_json(text, where), where)


def profile_for(garment: Garment | str, body: str = "M", path: str | os.PathLike | None = None) -> ConstraintProfile:
    """The profile a run that dresses ``garment`` on ``body`` (S, M, L) corrects with: ``path``
    when given (as ``load_profile``); else the shipped profile acquired for that garment on that
    body (``furisode-M``) where one ships and the garment is of its cut (a preset's name, or a
    ``Garment``: a copy of a preset with a new pattern is, one with a narrower 前幅 is not); else
    the default."""
    from kitsuke.cloth.body import body_measures
    from kitsuke.cloth.garment import PRESETS, Garment, load_garment

    body_measures(body)  # "XL" gave komon M without a word, where the cloth refuses it
    if path is not None:
        return load_profile(path)
    name = garment.name if isinstance(garment, Garment) else garment
    own = f"{name}-{body}"
    ships = own in shipped_profiles() and name in PRESETS
    if ships and isinstance(garment, Garment) and garment.cut != load_garment(name).cut:
        ships = False  # a garment named as a preset but cut otherwise: the preset's profile is not its
    return load_profile(own if ships else None)
