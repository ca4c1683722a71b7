"""Constraint profile: E(θ) and K's rest ellipse for the knees and the ankles.

E(θ) is the largest floor-plane distance between the left and right joint at
which the kimono does not break, for the direction θ of the line joining them,
measured in the body frame from lateral (θ = 0: side by side) toward forward
(θ = 90°: one in front of the other). θ and θ + 180° are the same line, so E is
stored on a uniform grid over [0°, 180°) and interpolated periodically.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from kitsuke.errors import KitsukeInputError

SCHEMA = "kitsuke/constraint-profile"
SCHEMA_VERSION = 1
LEVELS = ("knee", "ankle")
DEFAULT_PROFILE = "komon-M.json"  # acquired from the cloth (kitsuke acquire, make profiles)


@dataclass(frozen=True)
class LevelRegion:
    """E and K for one level (knees or ankles).

    Attributes
    ----------
    E_m
        (N,) allowed separation in metres at θ = i · π/N, i = 0..N-1.
    rest_semi_axes_m
        (2,) K's rest cross-section ellipse: semi-axis along lateral, along forward.
    """

    E_m: np.ndarray
    rest_semi_axes_m: np.ndarray

    @property
    def area_m2(self) -> float:
        """K's area A, m^2 (kept at run time: b = A / (π a))."""
        return float(math.pi * self.rest_semi_axes_m[0] * self.rest_semi_axes_m[1])

    @property
    def step_rad(self) -> float:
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
    """

    name: str
    knee: LevelRegion
    ankle: LevelRegion
    provisional: bool
    provenance: dict = field(default_factory=dict)

    def level(self, name: str) -> LevelRegion:
        if name not in LEVELS:
            raise KeyError(name)
        return self.knee if name == "knee" else self.ankle

    def to_json(self) -> dict:
        n = len(self.knee.E_m)
        return {
            "schema": SCHEMA,
            "schema_version": SCHEMA_VERSION,
            "name": self.name,
            "provisional": self.provisional,
            "theta_deg": [round(i * 180.0 / n, 9) for i in range(n)],
            "levels": {
                lv: {
                    "E_m": [round(float(v), 9) for v in self.level(lv).E_m],
                    "rest_ellipse": {
                        "semi_axis_lateral_m": round(float(self.level(lv).rest_semi_axes_m[0]), 9),
                        "semi_axis_forward_m": round(float(self.level(lv).rest_semi_axes_m[1]), 9),
                        "area_m2": round(self.level(lv).area_m2, 9),
                    },
                }
                for lv in LEVELS
            },
            "provenance": self.provenance,
        }


def _positive(value, where: str, field_name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise KitsukeInputError(where, f"{field_name} must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise KitsukeInputError(where, f"{field_name} must be positive and finite, got {value!r}")
    return v


def profile_from_json(data: dict, where: str) -> ConstraintProfile:
    """Validate and build a profile from its JSON object; one clear error per bad field."""
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise KitsukeInputError(where, f"not a kitsuke constraint profile (schema must be {SCHEMA!r})")
    if data.get("schema_version") != SCHEMA_VERSION:
        raise KitsukeInputError(
            where, f"schema_version {data.get('schema_version')!r} unsupported (expected {SCHEMA_VERSION})"
        )
    theta = data.get("theta_deg")
    if not isinstance(theta, list) or len(theta) < 2:
        raise KitsukeInputError(where, "theta_deg must be a list of at least 2 angles")
    n = len(theta)
    expected = np.arange(n) * 180.0 / n
    if not np.allclose(np.asarray(theta, dtype=float), expected, atol=1e-6):
        raise KitsukeInputError(where, f"theta_deg must be the uniform grid 0, {180 / n:g}, ... < 180")
    levels = data.get("levels")
    if not isinstance(levels, dict):
        raise KitsukeInputError(where, "levels missing")
    built = {}
    for lv in LEVELS:
        d = levels.get(lv)
        if not isinstance(d, dict):
            raise KitsukeInputError(where, f"levels.{lv} missing")
        e = d.get("E_m")
        if not isinstance(e, list) or len(e) != n:
            raise KitsukeInputError(where, f"levels.{lv}.E_m must list {n} values, one per theta_deg")
        e_m = np.array([_positive(v, where, f"levels.{lv}.E_m[{i}]") for i, v in enumerate(e)])
        ell = d.get("rest_ellipse")
        if not isinstance(ell, dict):
            raise KitsukeInputError(where, f"levels.{lv}.rest_ellipse missing")
        axes = np.array(
            [
                _positive(ell.get(k), where, f"levels.{lv}.rest_ellipse.{k}")
                for k in ("semi_axis_lateral_m", "semi_axis_forward_m")
            ]
        )
        built[lv] = LevelRegion(e_m, axes)
    return ConstraintProfile(
        name=str(data.get("name", Path(where).stem)),
        knee=built["knee"],
        ankle=built["ankle"],
        provisional=bool(data.get("provisional", False)),
        provenance=dict(data.get("provenance", {})),
    )


def load_profile(path: str | os.PathLike | None = None) -> ConstraintProfile:
    """Load a profile JSON file; the packaged default when ``path`` is None."""
    if path is None:
        ref = resources.files("kitsuke.correction").joinpath("data", DEFAULT_PROFILE)
        where, text = f"kitsuke:{DEFAULT_PROFILE}", ref.read_text(encoding="utf-8")
    else:
        where = str(path)
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as exc:
            raise KitsukeInputError(where, f"cannot read profile: {exc.strerror or exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise KitsukeInputError(f"{where}:{exc.lineno}", f"invalid JSON: {exc.msg}") from None
    return profile_from_json(data, where)
