"""Where the shared test data lives (beside the repository, as in CI)."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MOCAP = REPO.parent / "shared" / "data" / "mocap"
CLIPS = sorted(MOCAP.glob("*.bvh"))
IMAGES = REPO.parent / "shared" / "data" / "images"
