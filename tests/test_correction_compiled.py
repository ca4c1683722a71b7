"""correction.compiled: mypyc's build of the corrector is in use, current, and the same to the bit
as its source."""

from __future__ import annotations

import hashlib
import os
import sys
import threading
from pathlib import Path

import pytest

from kitsuke.core.lower_body import lower_body_from_motion
from kitsuke.correction import compiled, paper, region
from kitsuke.correction.profile import load_profile
from kitsuke.source.bvh import read_bvh
from tests.paths import CLIPS


def test_the_build_is_what_its_record_says():
    """setup.py compiled both modules unless asked not to (KITSUKE_PURE=1), and recorded which."""
    record = compiled.build_record()
    assert record is not None, f"no build record at {compiled.RECORD}: build with `make` (setup.py)"
    assert set(record["sources"]) == {"paper.py", "region.py"}
    assert record["compiled"] or os.environ.get("KITSUKE_PURE") == "1", "built as Python unasked"
    assert compiled.is_compiled() == record["compiled"]
    if record["compiled"]:
        for module in (paper, region):
            assert not str(module.__file__).endswith(".py"), module.__file__


def test_stale_sources_names_an_edited_source(tmp_path, monkeypatch):
    """A source whose sha256 differs from the record is named (the real ones are current: the
    session would not have started otherwise); running as Python, nothing is stale."""
    for name in ("paper.py", "region.py"):
        (tmp_path / name).write_bytes((compiled.FOLDER / name).read_bytes())
    (tmp_path / "region.py").write_bytes(b"# edited\n" + (tmp_path / "region.py").read_bytes())
    monkeypatch.setattr(compiled, "FOLDER", tmp_path)
    assert compiled.stale_sources() == (["region.py"] if compiled.is_compiled() else [])


def test_stale_sources_passes_over_a_source_not_installed(tmp_path, monkeypatch):
    """An install without a module's source beside it (a stripped wheel) names nothing for it,
    rather than stopping on the missing file; a changed source beside it is still named."""
    (tmp_path / "paper.py").write_bytes(b"# edited\n" + (compiled.FOLDER / "paper.py").read_bytes())
    monkeypatch.setattr(compiled, "FOLDER", tmp_path)
    assert compiled.stale_sources() == (["paper.py"] if compiled.is_compiled() else [])


def test_source_paper_is_python_and_separate():
    src = compiled.source_paper()
    assert src.__file__.endswith("paper.py")
    assert src is not paper and src.Ellipse is not region.Ellipse  # its own region.py under it
    assert src.region_from_pair.__module__ == "kitsuke.correction._source_region"
    assert sys.modules["kitsuke.correction.region"] is region  # the package's own left as it was
    assert compiled.source_paper() is src  # loaded once


def test_source_paper_loads_once_across_threads():
    got = []
    threads = [threading.Thread(target=lambda: got.append(compiled.source_paper())) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len({id(m) for m in got}) == 1 and hasattr(got[0], "PaperCorrector")


def _digest(module, lowers) -> str:
    """sha256 over every output of ``module.PaperCorrector``: batch on every clip with every
    shipped profile, reach on and off, and the stream on three clips with the default profile."""
    h = hashlib.sha256()
    profiles = sorted((Path(paper.__file__).parent / "data").glob("*.json"))
    assert len(profiles) >= 5
    for pf in profiles:
        for reach in (True, False):
            c = module.PaperCorrector(load_profile(pf), reach=reach)
            for lb in lowers:
                r = c.correct(lb)
                for a in (r.positions_m, r.rotvec_rad, r.needed, r.unreachable):
                    h.update(a.tobytes())
    c = module.PaperCorrector(load_profile())
    for lb in lowers[:3]:
        c.reset()
        for pose in lb.positions_m:
            fc = c.step(pose)
            h.update(fc.positions_m.tobytes())
            h.update(fc.rotvec_rad.tobytes())
    return h.hexdigest()


@pytest.mark.slow
def test_compiled_equals_source_to_the_bit():
    lowers = []
    for p in CLIPS:
        clip = read_bvh(p)
        lowers.append(lower_body_from_motion(clip.motion, clip.mapping))
    assert len(lowers) == 8
    assert _digest(paper, lowers) == _digest(compiled.source_paper(), lowers), (
        "the compiled corrector's results differ from paper.py/region.py run as Python (the "
        "sources are current: the session checks): look for C arithmetic that Python does not do, "
        "such as fused multiply-add (setup.py keeps -ffp-contract=off)"
    )
