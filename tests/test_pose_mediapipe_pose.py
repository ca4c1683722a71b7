"""MediaPipe Pose on the shared photographs, offline."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from kitsuke.pose.mediapipe_pose import LEG_LANDMARKS, LM, PoseEstimator


def test_a_standing_man_is_found(observations, photos):
    obs = observations["basketball1"]
    assert obs is not None
    assert obs.size_px == (640, 480)
    assert obs.visibility[list(LEG_LANDMARKS)].min() > 0.8
    # metres, camera axes (y down): ankles below the hips by most of a leg
    drop = obs.camera_m[LM["ankle_l"], 1] - obs.camera_m[LM["hip_l"], 1]
    assert 0.55 < drop < 1.0
    # the man stands on the left of the picture; his hips lie on his mask
    u, v = obs.image_px[LM["hip_l"]]
    assert u < 200
    assert obs.person_prob.shape == (480, 640)
    assert obs.person_prob[int(v), int(u)] > 0.5
    assert obs.person_prob[50, 400] < 0.1  # the wall


def test_the_kick_is_found(observations):
    obs = observations["messi5"]
    assert obs is not None and obs.size_px == (548, 342)
    # one ankle far out to the side of the other: the kick
    a = obs.camera_m[[LM["ankle_l"], LM["ankle_r"]]]
    assert np.linalg.norm(a[0, [0, 2]] - a[1, [0, 2]]) > 0.4


def test_nobody_in_an_empty_frame():
    with PoseEstimator(static_image=True) as est:
        assert est.estimate(np.full((240, 320, 3), 128, np.uint8)) is None


def test_an_empty_room_does_not_keep_stderr_closed():
    """MediaPipe's start-up lines are kept off stderr over the first frames with a person, and
    the process's stderr was closed on every frame until one came: a camera facing an empty room
    lost every other thread's line (183 written, 1 seen). Now no longer than QUIET_CALLS frames."""
    import subprocess
    import sys

    code = (
        "import os, sys, threading, time, numpy as np\n"
        "from kitsuke.pose.mediapipe_pose import PoseEstimator\n"
        "est = PoseEstimator(static_image=False)\n"
        "blank = np.full((240, 320, 3), 128, np.uint8)\n"
        "for i in range(40):\n"
        "    est.estimate(blank)\n"
        "stop, written = threading.Event(), [0]\n"
        "def other_thread():\n"
        "    while not stop.is_set():\n"
        "        os.write(2, b'line\\n'); written[0] += 1; time.sleep(0.001)\n"
        "t = threading.Thread(target=other_thread); t.start()\n"
        "for i in range(20):\n"
        "    est.estimate(blank)\n"
        "stop.set(); t.join(); est.close()\n"
        "print(written[0])\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 0, r.stderr
    written = int(r.stdout.split()[-1])
    assert written > 20 and r.stderr.count("line\n") == written, (written, r.stderr.count("line\n"))


def test_bad_images_and_closed_estimator():
    est = PoseEstimator(static_image=True, segmentation=False)
    with pytest.raises(ValueError, match="uint8 RGB"):
        est.estimate(np.zeros((240, 320), np.uint8))
    est.close()
    with pytest.raises(RuntimeError, match="closed"):
        est.estimate(np.zeros((240, 320, 3), np.uint8))


_OFFLINE = """
import socket, sys
attempts = []
def refuse(*args, **kwargs):
    attempts.append(args)
    raise OSError("network unreachable (test)")
socket.socket.connect = refuse
socket.socket.connect_ex = refuse
socket.create_connection = refuse
socket.getaddrinfo = refuse
import numpy as np
from kitsuke.pose.mediapipe_pose import PoseEstimator
from kitsuke.source.frames import read_image
img = read_image(sys.argv[1]).image
with PoseEstimator(static_image=True) as est:
    obs = est.estimate(img)
assert obs is not None and obs.person_prob is not None
assert not attempts, attempts
print("offline ok")
"""


def test_runs_with_the_network_unreachable():
    """Every socket call fails in the child process: the model still loads from the wheel."""
    from tests.paths import IMAGES

    out = subprocess.run([sys.executable, "-c", _OFFLINE, str(IMAGES / "basketball1.png")],
                         check=False, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "offline ok" in out.stdout
