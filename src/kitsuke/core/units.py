"""Length units of a source skeleton, found from its leg length."""

from __future__ import annotations

import math

from kitsuke.errors import KitsukeInputError

# Metres per file unit. "cmu": the CMU/cgspeed unit, 1/0.45 inch.
UNITS_M: dict[str, float] = {
    "m": 1.0,
    "dm": 0.1,
    "cm": 0.01,
    "mm": 0.001,
    "in": 0.0254,
    "cmu": 0.0254 / 0.45,
    "ft": 0.3048,
}
#: The units inference picks from: not dm, only 1.77 times the CMU unit, so that an adult's CMU
#: clip is never read as a decimetre rig (give --units dm for one).
INFERRED_UNITS = tuple(u for u in UNITS_M if u != "dm")
# What inference takes for an adult's leg (hip to ankle), metres: narrower than the 2.22 times
# between inches and CMU units and the 2.54 between centimetres and inches, so that at most
# one unit lands in it. At 0.35-1.4 a child's clip in cm (a 48 cm leg) read as an adult's in
# inches (1.22 m), silently.
PLAUSIBLE_LEG_M = (0.6, 1.2)
GIVEN_LEG_M = (0.1, 3.0)  # what --units may make of it: a child or a tall rig, not a slip of 10x or 100x


def infer_units(leg_length: float, where: str) -> str:
    """Name of the unit that makes ``leg_length`` (file units) an adult's leg.

    The one unit of ``INFERRED_UNITS`` that puts the leg within
    ``PLAUSIBLE_LEG_M``; refused when none does (a child's clip, a giant: give
    --units). The leg alone cannot tell a small child in centimetres (a leg
    under 0.47 m) from an adult in inches: such a clip must be given its units.
    """
    if not leg_length > 0 or not math.isfinite(leg_length):
        raise KitsukeInputError(where, f"leg length {leg_length} cannot give units")
    lo, hi = PLAUSIBLE_LEG_M
    fits = [u for u in INFERRED_UNITS if lo <= leg_length * UNITS_M[u] <= hi]
    if len(fits) != 1:  # two cannot fit by the range's width; kept as a check
        # a unit inference leaves out (decimetres) that makes it an adult's: that one, named
        never = [u for u in UNITS_M if u not in INFERRED_UNITS and lo <= leg_length * UNITS_M[u] <= hi]
        if not fits and never:
            u = never[0]
            raise KitsukeInputError(
                where, f"cannot infer units from a leg length of {leg_length:g} file units: in {u} it is "
                       f"{leg_length * UNITS_M[u]:.3g} m, an adult's, but {u} is never inferred (it is 1.77 times "
                       f"the CMU unit: some legs would read as an adult's in both); give --units {u}")
        readings = ", ".join(f"{leg_length * UNITS_M[u]:.3g} m in {u}" for u in INFERRED_UNITS
                             if GIVEN_LEG_M[0] <= leg_length * UNITS_M[u] <= GIVEN_LEG_M[1])
        raise KitsukeInputError(
            where, f"cannot infer units from a leg length of {leg_length:g} file units (no unit makes it an "
                   f"adult's, {lo:g}-{hi:g} m{'; it reads ' + readings if readings else ''}: a child's clip, "
                   "or a giant's?); give --units"
        )
    return fits[0]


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
