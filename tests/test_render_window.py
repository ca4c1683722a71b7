"""The desktop window, on a real X server (Xvfb, which `make test` installs with the GL packages)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

# The window checks run in a child process: a window's GLX context and the
# suite's EGL context in one process crash Mesa's dispatch (seen in CI), and a
# live mirror is its own process anyway.
_SHOWS = """
import numpy as np
from kitsuke.render.window import MirrorWindow
frame = np.zeros((120, 160, 3), np.uint8)
frame[:60] = (200, 40, 40)
frame[60:] = (30, 60, 220)
with MirrorWindow(160, 120, "test") as win:
    win.show(frame, swap=False)
    seen = win.read_screen()
    assert seen.shape == (120, 160, 3), seen.shape
    assert np.abs(seen[10, 80].astype(int) - (200, 40, 40)).max() <= 3, seen[10, 80]
    assert np.abs(seen[110, 80].astype(int) - (30, 60, 220)).max() <= 3, seen[110, 80]
    win.press("q")
    assert win.keys_pressed() == ["q"] and win.keys_pressed() == []
    assert win.is_open()
print("ok")
"""

_RENDERS = """
import numpy as np
from kitsuke.render.camera import Camera, Intrinsics
from kitsuke.render.mesh import MeshLayer, box_mesh
from kitsuke.render.renderer import Renderer
from kitsuke.render.window import MirrorWindow
with MirrorWindow(160, 120, "test", visible=False) as win:
    r = Renderer(win.context, 160, 120)
    v, f, n = box_mesh(np.zeros(3), np.array([0.4, 0.4, 0.4]))
    cam = Camera.look_at(Intrinsics.from_fov(160, 120, 0.8), np.array([0, 0, 2.0]), np.zeros(3))
    img = r.render([MeshLayer("box", v, f, n)], cam)
    assert (img[:, :, 3] > 0).mean() > 0.05, (img[:, :, 3] > 0).mean()
    win.show(img[:, :, :3])
    r.release()
print("ok")
"""


@pytest.mark.parametrize("script", [_SHOWS, _RENDERS], ids=["shows-the-frame", "renderer-in-its-context"])
def test_window_in_its_own_process(display, script):
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "DISPLAY": display}, check=False)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-2000:]


def test_no_display_is_one_clear_line():
    script = ("from kitsuke.render.window import MirrorWindow\n"
              "from kitsuke.errors import KitsukeInputError\n"
              "try:\n    MirrorWindow(160, 120)\nexcept KitsukeInputError as e:\n    print(e)\n")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=60, env=env, check=False)
    assert r.returncode == 0 and "no display" in r.stdout and r.stdout.count("\n") == 1, (r.stdout, r.stderr)
    assert r.stderr == ""  # glfw's own warning of the missing display is not shown beside it
    # a DISPLAY that no X server answers on was told to set DISPLAY, which it had
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=60, env={**env, "DISPLAY": ":87"}, check=False)
    assert r.stdout == "display: cannot open a window: nothing answers on DISPLAY=:87 (start the X server there, " \
        "or run under Xvfb)\n" and r.stderr == "", (r.stdout, r.stderr)


def test_letterbox_keeps_the_image_aspect():
    from kitsuke.render.window import letterbox

    assert letterbox(640, 480, 1920, 1080) == (240, 0, 1440, 1080)  # pillar-boxed
    assert letterbox(640, 480, 640, 1000) == (0, 260, 640, 480)  # letter-boxed
    assert letterbox(640, 480, 640, 480) == (0, 0, 640, 480)
