"""Length units of a source skeleton, found from its leg length."""

from __future__ import annotations

import math

from kitsuke.errors import KitsukeInputError

# Metres per file unit. "cmu": the CMU/cgspeed unit, 1/0.45 inch.
UNITS_M: dict[str, float] = {
    "m": 1.0,
    "cm": 0.01,
    "mm": 0.001,
    "in": 0.0254,
    "cmu": 0.0254 / 0.45,
    "ft": 0.3048,
}
TYPICAL_LEG_M = 0.85  # hip to ankle of an adult, metres
PLAUSIBLE_LEG_M = (0.35, 1.4)  # what inference accepts as an adult's leg
GIVEN_LEG_M = (0.1, 3.0)  # what --units may make of it: a child or a tall rig, not a slip of 10x or 100x


def infer_units(leg_length: float, where: str) -> str:
    """Name of the unit that makes ``leg_length`` (file units) an adult's leg.

    Picks the unit closest to ``TYPICAL_LEG_M`` in log ratio, and refuses when
    even that lies outside ``PLAUSIBLE_LEG_M``.
    """
    if not leg_length > 0 or not math.isfinite(leg_length):
        raise KitsukeInputError(where, f"leg length {leg_length} cannot give units")
    name = min(UNITS_M, key=lambda u: abs(math.log(leg_length * UNITS_M[u] / TYPICAL_LEG_M)))
    metres = leg_length * UNITS_M[name]
    lo, hi = PLAUSIBLE_LEG_M
    if not lo <= metres <= hi:
        raise KitsukeInputError(
            where, f"cannot infer units from a leg length of {leg_length:g} file units; give --units"
        )
    return name


def check_given_units(leg_length: float, units: str, where: str) -> None:
    """Refuse units given by hand that make ``leg_length`` (file units) no person's leg: a cm
    clip read as m (80 m legs) or as mm (8 cm). Wider than inference's range, so that a
    child's clip or a tall rig, which inference refuses, can be read by giving its units.

    Raises
    ------
    KitsukeInputError
        The leg in metres outside ``GIVEN_LEG_M``, naming the unit the leg
        length points to where there is one.
    """
    metres = leg_length * scale_for(units)
    lo, hi = GIVEN_LEG_M
    if lo <= metres <= hi:
        return
    try:
        hint = f"; the leg length points to --units {infer_units(leg_length, where)}"
    except KitsukeInputError:
        hint = ""
    raise KitsukeInputError(
        where, f"--units {units} makes the legs {metres:.3g} m long, not a person's ({lo:g}-{hi:g} m){hint}"
    )


def scale_for(units: str, where: str = "--units") -> float:
    """Metres per file unit for a unit name (see ``UNITS_M``)."""
    try:
        return UNITS_M[units]
    except KeyError:
        raise KitsukeInputError(where, f"unknown unit {units!r} (known: {', '.join(UNITS_M)})") from None
