"""Shared fixtures: the real clips, the packaged profile, a small synthetic skeleton."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kitsuke.cloth.garment import load_garment
from kitsuke.core.motion import Motion
from kitsuke.core.skeleton import Skeleton
from kitsuke.correction.profile import load_profile
from kitsuke.source.bvh import read_bvh
from tests.coarse import COARSE_SWEEP
from tests.paths import CLIP_STEMS
from tests.paths import MOCAP as MOCAP_DIR

# file stem -> (fps, frames, units, mapping family), from SOURCES.md
CLIPS = {
    "cmu_02_01_walk": (120, 343, "cmu", "cgspeed/mixamo"),
    "cmu_05_06_dance_jete": (120, 885, "cmu", "cgspeed/mixamo"),
    "cmu_135_04_front_kick_daz": (120, 1317, "cm", "daz"),
    "cmu_05_05_leg_above_hip_cc": (60, 458, "cm", "character-creator"),
    "cmu_05_03_side_arabesque_cc": (60, 216, "cm", "character-creator"),
    "bandai_walk_feminine_001": (30, 277, "cm", "bandai"),
    "bandai_bow_normal_001": (30, 138, "cm", "bandai"),
    "bandai_kick_normal_001": (30, 358, "cm", "bandai"),
}
assert sorted(CLIPS) == sorted(CLIP_STEMS)


def pytest_sessionstart(session):
    """Stop at once when the compiled corrector is older than its source (setup.py's record)."""
    from kitsuke.correction.compiled import stale_sources

    stale = stale_sources()
    if stale:
        pytest.exit(
            f"kitsuke.correction: {', '.join(stale)} changed since the mypyc build, which is what "
            "runs; build it again: make test (or .venv/bin/pip install -e .)",
            returncode=2,
        )


def pytest_generate_tests(metafunc):
    """A test taking ``clip_stem`` runs once per clip of SOURCES.md."""
    if "clip_stem" in metafunc.fixturenames:
        metafunc.parametrize("clip_stem", CLIP_STEMS)


@pytest.fixture(scope="session")
def clip_info():
    """Stem -> (fps, frames, units, mapping family), from SOURCES.md."""
    return CLIPS


@pytest.fixture(scope="session")
def mocap_dir() -> Path:
    assert MOCAP_DIR.is_dir(), f"test clips not found at {MOCAP_DIR}"
    return MOCAP_DIR


@pytest.fixture(scope="session")
def clip_paths(mocap_dir) -> list[Path]:
    paths = sorted(mocap_dir.glob("*.bvh"))
    assert sorted(p.stem for p in paths) == sorted(CLIPS), "the 8 clips of SOURCES.md"
    return paths


@pytest.fixture(scope="session")
def read_clip(mocap_dir):
    """``read_clip(name)`` -> BvhClip (name with or without .bvh), read once per session."""
    cache = {}

    def read(name: str):
        stem = name.removesuffix(".bvh")
        if stem not in cache:
            cache[stem] = read_bvh(mocap_dir / f"{stem}.bvh")
        return cache[stem]

    return read


@pytest.fixture(scope="session")
def profile():
    return load_profile()


@pytest.fixture(scope="session")
def komon():
    """The komon preset garment (frozen: shared by the whole session)."""
    return load_garment("komon")


class Synth:
    """A pelvis root and two legs hip -> knee -> ankle -> toe, metres, Y up, facing +Z.

    Names follow cgspeed/Mixamo (``LeftUpLeg`` ...), optionally namespaced.
    Joint order: 0 Hips, 1-4 left hip/knee/ankle/toe, 5-8 right.
    """

    HIP_HALF_WIDTH = 0.1
    THIGH = 0.42
    SHIN = 0.42
    ROOT_HEIGHT = 0.9
    PARTS = ("UpLeg", "Leg", "Foot", "ToeBase")

    def names(self, prefix: str = "") -> tuple[str, ...]:
        out = [f"{prefix}Hips"]
        for side in ("Left", "Right"):
            out += [f"{prefix}{side}{p}" for p in self.PARTS]
        return tuple(out)

    def skeleton(self, prefix: str = "", names: tuple[str, ...] | None = None) -> Skeleton:
        parents = [-1, 0, 1, 2, 3, 0, 5, 6, 7]
        offsets = [[0.0, 0.0, 0.0]]
        for sx in (self.HIP_HALF_WIDTH, -self.HIP_HALF_WIDTH):
            offsets += [[sx, 0.0, 0.0], [0.0, -self.THIGH, 0.0], [0.0, -self.SHIN, 0.0], [0.0, -0.05, 0.12]]
        return Skeleton(names or self.names(prefix), np.array(parents), np.array(offsets))

    def motion(
        self,
        skeleton: Skeleton,
        rotvecs: np.ndarray | None = None,
        root_m: np.ndarray | None = None,
        n_frames: int = 1,
        frame_time_s: float = 1 / 30,
    ) -> Motion:
        """Motion from (F, J, 3) local rotation vectors and (F, 3) root positions."""
        j = skeleton.n_joints
        if rotvecs is not None:
            n_frames = rotvecs.shape[0]
        elif root_m is not None:
            n_frames = root_m.shape[0]
        rot = np.broadcast_to(np.eye(3), (n_frames, j, 3, 3)).copy()
        if rotvecs is not None:
            rot = Rotation.from_rotvec(rotvecs.reshape(-1, 3)).as_matrix().reshape(n_frames, j, 3, 3)
        trans = np.broadcast_to(skeleton.offsets_m, (n_frames, j, 3)).copy()
        trans[:, 0] = [0.0, self.ROOT_HEIGHT, 0.0] if root_m is None else root_m
        return Motion(skeleton, rot, trans, frame_time_s)


@pytest.fixture(scope="session")
def synth() -> Synth:
    return Synth()


@pytest.fixture(scope="session")
def gl_context():
    """One headless OpenGL context (EGL) for every rendering test."""
    from kitsuke.render.context import headless_context

    ctx = headless_context()
    yield ctx
    ctx.release()


def make_current(ctx) -> None:
    """Make ``ctx`` this thread's current context. Not ``with ctx:``: on leaving it that leaves no
    context current, and the next tests' GL calls fail ("cannot create program")."""
    ctx.__enter__()


@pytest.fixture
def gl_context_current(gl_context):
    """The session's context current as a test starts and ends: a context made meanwhile (render_clip
    makes its own) stays current after its release, and the session's objects then read back zeros."""
    make_current(gl_context)
    yield gl_context
    make_current(gl_context)


@pytest.fixture(scope="session")
def photos() -> dict[str, np.ndarray]:
    """The shared photographs as (H, W, 3) uint8 RGB: ``basketball1`` (a man standing), ``messi5`` (a kick)."""
    from kitsuke.source.frames import read_image
    from tests.paths import IMAGES

    return {name: read_image(IMAGES / f"{name}{ext}").image
            for name, ext in (("basketball1", ".png"), ("messi5", ".jpg"))}


@pytest.fixture(scope="session")
def observations(photos):
    """MediaPipe Pose (static images, with segmentation) on each photo: name -> PoseObservation."""
    from kitsuke.pose.mediapipe_pose import PoseEstimator

    with PoseEstimator(static_image=True) as est:
        return {name: est.estimate(img) for name, img in photos.items()}


@pytest.fixture(scope="session")
def display():
    """An X server (Xvfb, which `make test` installs with the GL packages): its DISPLAY."""
    import os
    import shutil
    import subprocess
    import time

    xvfb = shutil.which("Xvfb")
    assert xvfb, "Xvfb missing: `make test` installs it (apt-get install xvfb)"
    for n in range(91, 99):
        if not os.path.exists(f"/tmp/.X11-unix/X{n}") and not os.path.exists(f"/tmp/.X{n}-lock"):
            break
    proc = subprocess.Popen([xvfb, f":{n}", "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    for _ in range(100):
        if os.path.exists(f"/tmp/.X11-unix/X{n}"):
            break
        time.sleep(0.05)
    yield f":{n}"
    proc.terminate()
    proc.wait(timeout=10)


@pytest.fixture(scope="session")
def person_video(tmp_path_factory, photos) -> tuple[Path, np.ndarray]:
    """A 240x240 MP4 from real frames at 30 fps, and its decoded frames (40, 240, 240, 3).

    Frames 0-23 and 30-39: the standing man of basketball1 (half size), the
    view panning; frames 24-29: the bare wall beside him (nobody in view).
    """
    from kitsuke.sink.video import VideoWriter, read_video_frames

    img = photos["basketball1"]
    small = img[::2, ::2]
    wall = img[0:240, 190:430]
    frames = [small[:, 2 * i: 2 * i + 240] for i in range(24)]
    frames += [wall] * 6
    frames += [small[:, 46 - 2 * i: 286 - 2 * i] for i in range(10)]
    path = tmp_path_factory.mktemp("video") / "standing.mp4"
    with VideoWriter(path, 30.0, (240, 240)) as w:
        for f in frames:
            w.write(np.ascontiguousarray(f))
    return path, read_video_frames(path)


@pytest.fixture(scope="session")
def coarse_local():
    """komon M acquired on the coarse mesh every 60°, by the local pool (two workers): the
    acquisition's and its pictures' tests share it."""
    from kitsuke.acquisition.acquire import Job, acquire_many

    return acquire_many([Job("komon", "M")], step_deg=60.0, settings=COARSE_SWEEP, workers=2)[0]
