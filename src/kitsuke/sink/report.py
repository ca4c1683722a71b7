"""Reports: figures of merit as JSON (atomic), and the printed table."""

from __future__ import annotations

import json
import os

from kitsuke import __version__
from kitsuke.correction.metrics import Report
from kitsuke.correction.profile import ConstraintProfile
from kitsuke.sink.atomic import write_text_atomic


def report_json(source: str, profile: ConstraintProfile, reports: list[Report], extra: dict | None = None) -> dict:
    """The JSON object of a report on one input."""
    return {
        "kitsuke_version": __version__,
        "input": source,
        "profile": profile.name,
        "profile_provisional": profile.provisional,
        "violation_tolerance_m": 0.01,
        "methods": [r.to_dict() for r in reports],
        **(extra or {}),
    }


def write_report(path: str | os.PathLike, data: dict) -> None:
    """Write a report object as indented JSON, atomically."""
    write_text_atomic(path, json.dumps(data, indent=2, ensure_ascii=False) + "\n")
