"""Reports: figures of merit as JSON (atomic); the printed table is ``correction.metrics.format_table``."""

from __future__ import annotations

import os

from kitsuke import __version__
from kitsuke.correction.metrics import VIOLATION_TOL_M, Report
from kitsuke.correction.profile import ConstraintProfile
from kitsuke.sink.atomic import write_json_atomic


def report_json(
    source: str, profile: ConstraintProfile, reports: list[Report], extra: dict | None = None,
    tol_m: float = VIOLATION_TOL_M,
) -> dict:
    """The JSON object of a report on one input; ``tol_m`` the violation tolerance ``reports`` were evaluated with."""
    return {
        "kitsuke_version": __version__,
        "input": source,
        "profile": profile.name,
        "profile_source": profile.source,
        "profile_provisional": profile.provisional,
        "violation_tolerance_m": tol_m,
        "methods": [r.to_dict() for r in reports],
        **(extra or {}),
    }


def write_report(path: str | os.PathLike, data: dict) -> None:
    """Write a report object as indented JSON, atomically.

    A figure that is not finite (a ratio to a raw motion that never moves) is written as
    null: JSON has no Infinity, and strict readers refuse Python's.
    """
    write_json_atomic(path, data)
