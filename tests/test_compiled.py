"""correction.compiled: mypyc's build of the corrector is in use, and the same to the bit as its source."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

from kitsuke.core.lower_body import lower_body_from_motion
from kitsuke.correction import compiled, paper, region
from kitsuke.correction.profile import load_profile
from kitsuke.source.bvh import read_bvh
from tests.paths import CLIPS


def test_the_corrector_is_compiled():
    """setup.py compiled both modules; KITSUKE_PURE=1 at build time is the one way to ask it not to."""
    if os.environ.get("KITSUKE_PURE") == "1":
        assert not compiled.is_compiled()
        return
    for module in (paper, region):
        assert not str(module.__file__).endswith(".py"), (
            f"{module.__name__} runs as Python ({module.__file__}): build it with `make` (setup.py)"
        )
    assert compiled.is_compiled()


def test_source_paper_is_python_and_separate():
    src = compiled.source_paper()
    assert src.__file__.endswith("paper.py")
    assert src is not paper and src.Ellipse is not region.Ellipse  # its own region.py under it
    assert src.region_from_pair.__module__ == "kitsuke.correction._source_region"
    assert compiled.source_paper() is src  # loaded once


def _digest(module, lowers) -> str:
    """sha256 over every output of ``module.PaperCorrector``: batch with every shipped profile,
    reach on and off, and the stream on three clips."""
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
        "the compiled corrector differs from paper.py/region.py: build it again (`make`, or "
        "`pip install -e .`) after editing either"
    )
