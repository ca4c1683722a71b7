"""Where the shared test data lives (beside the repository, as in CI)."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MOCAP = REPO.parent / "shared" / "data" / "mocap"
# the eight clips of SOURCES.md, named, so that a folder missing or short fails the tests that
# read them (a glob over it gave an empty parameter set, which pytest skips)
CLIP_STEMS = (
    "bandai_bow_normal_001", "bandai_kick_normal_001", "bandai_walk_feminine_001", "cmu_02_01_walk",
    "cmu_05_03_side_arabesque_cc", "cmu_05_05_leg_above_hip_cc", "cmu_05_06_dance_jete",
    "cmu_135_04_front_kick_daz",
)
CLIPS = [MOCAP / f"{stem}.bvh" for stem in CLIP_STEMS]
IMAGES = REPO.parent / "shared" / "data" / "images"
