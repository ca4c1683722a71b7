"""The report file: what report_json holds, and write_report's JSON (indented, UTF-8, atomic)."""

from __future__ import annotations

import dataclasses
import importlib.metadata
import json
import math

import pytest

from kitsuke.core.lower_body import lower_body_from_motion
from kitsuke.core.mapping import find_mapping
from kitsuke.correction.baselines import NoCorrection
from kitsuke.correction.metrics import VIOLATION_TOL_M, Report, evaluate
from kitsuke.correction.provisional import provisional_profile
from kitsuke.experiment.paper_motions import paper_motion
from kitsuke.sink.report import report_json, write_report


def _report(method: str, **values) -> Report:
    """A Report with every figure 0 (ints) or 0.0 (floats), but for ``values``."""
    kinds = {f.name: f.type for f in dataclasses.fields(Report)}
    base = {k: (method if k == "method" else 0 if t in ("int", int) else 0.0) for k, t in kinds.items()}
    return Report(**{**base, **values})


def test_report_json_names_version_input_profile_and_every_method(profile):
    reports = [_report("paper", max_outside_m=0.0123456789, frames=90), _report("clamp", violation_frames=3)]
    doc = report_json("in/clip.bvh", profile, reports)
    assert doc["kitsuke_version"] == importlib.metadata.version("kitsuke")  # the installed package's
    assert doc["input"] == "in/clip.bvh"
    assert doc["profile"] == profile.name and doc["profile_provisional"] is profile.provisional
    assert doc["profile_source"] == profile.source == "kitsuke:komon-M.json"  # where it was read from
    assert doc["violation_tolerance_m"] == VIOLATION_TOL_M  # the tolerance evaluate() counts with
    assert [m["method"] for m in doc["methods"]] == ["paper", "clamp"]  # in the order given
    first = doc["methods"][0]
    assert set(first) == {f.name for f in dataclasses.fields(Report)}
    assert first["max_outside_m"] == 0.012346 and first["frames"] == 90  # floats to 6 places (µm)
    assert doc["methods"][1]["violation_frames"] == 3
    assert report_json("in/clip.bvh", profile, reports, tol_m=0.02)["violation_tolerance_m"] == 0.02  # as given


def test_extra_fields_are_added_and_a_provisional_profile_is_flagged():
    prov = provisional_profile()
    doc = report_json("x.bvh", prov, [], extra={"garment": "komon", "frames_total": 12})
    assert doc["profile_provisional"] is True and doc["methods"] == []
    assert doc["garment"] == "komon" and doc["frames_total"] == 12
    assert len(report_json("x.bvh", prov, [])) == len(doc) - 2


def test_a_real_evaluation_written_and_read_back(tmp_path, profile):
    motion = paper_motion("side_spread")
    lower = lower_body_from_motion(motion, find_mapping(motion.skeleton, "side_spread"))
    rep = evaluate(lower, NoCorrection().correct(lower), profile)
    data = report_json("side_spread", profile, [rep], extra={"note": "着付け 0.5 m"})
    path = tmp_path / "sub" / "report.json"
    write_report(path, data)
    text = path.read_text(encoding="utf-8")
    assert json.loads(text) == data
    back = json.loads(text)["methods"][0]
    assert back["frames"] == lower.n_frames and back["method"] == "none"
    assert back["max_step_m"] == back["raw_max_step_m"] and back["step_ratio"] == 1.0  # uncorrected
    assert text.endswith("}\n") and text.splitlines()[1].startswith('  "kitsuke_version"')  # indent 2
    assert "着付け".encode() in path.read_bytes()  # written as UTF-8, not \u escapes
    assert [p.name for p in path.parent.iterdir()] == ["report.json"]


def test_an_unwritable_report_leaves_the_old_one(tmp_path, profile):
    path = tmp_path / "report.json"
    write_report(path, report_json("a.bvh", profile, []))
    before = path.read_bytes()
    with pytest.raises(TypeError):
        write_report(path, {"input": "b.bvh", "bad": object()})
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["report.json"]


def test_a_figure_that_is_not_finite_is_written_as_null(tmp_path):
    """A ratio to a raw motion that never moves is infinite; JSON has no Infinity."""
    path = tmp_path / "report.json"
    write_report(path, {"methods": [{"step_ratio": math.inf, "accel_ratio": -math.inf, "x": math.nan,
                                     "max_step_m": 0.0}], "pair": (1.5, math.inf)})
    back = json.loads(path.read_text(encoding="utf-8"), parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert back == {"methods": [{"step_ratio": None, "accel_ratio": None, "x": None, "max_step_m": 0.0}],
                    "pair": [1.5, None]}
