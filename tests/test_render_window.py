"""The desktop window, on a real X server (Xvfb, which `make test` installs with the GL packages)."""

from __future__ import annotations

import os
import shutil
import subprocess
import time

import numpy as np
import pytest

from kitsuke.errors import KitsukeInputError
from kitsuke.render.camera import Camera, Intrinsics
from kitsuke.render.mesh import MeshLayer, box_mesh
from kitsuke.render.renderer import Renderer


@pytest.fixture(scope="module")
def display():
    xvfb = shutil.which("Xvfb")
    assert xvfb, "Xvfb missing: `make test` installs it (apt-get install xvfb)"
    for n in range(91, 99):
        if not os.path.exists(f"/tmp/.X11-unix/X{n}") and not os.path.exists(f"/tmp/.X{n}-lock"):
            break
    proc = subprocess.Popen([xvfb, f":{n}", "-screen", "0", "800x600x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    for _ in range(100):
        if os.path.exists(f"/tmp/.X11-unix/X{n}"):
            break
        time.sleep(0.05)
    old = os.environ.get("DISPLAY")
    os.environ["DISPLAY"] = f":{n}"
    yield f":{n}"
    if old is None:
        os.environ.pop("DISPLAY", None)
    else:
        os.environ["DISPLAY"] = old
    proc.terminate()
    proc.wait(timeout=10)


def test_window_shows_the_frame_it_is_given(display):
    from kitsuke.render.window import MirrorWindow

    frame = np.zeros((120, 160, 3), np.uint8)
    frame[:60] = (200, 40, 40)  # top half red
    frame[60:] = (30, 60, 220)  # bottom half blue
    with MirrorWindow(160, 120, "test") as win:
        win.show(frame, swap=False)
        seen = win.read_screen()
        assert seen.shape == (120, 160, 3)
        assert np.abs(seen[10, 80].astype(int) - (200, 40, 40)).max() <= 3
        assert np.abs(seen[110, 80].astype(int) - (30, 60, 220)).max() <= 3
        win.press("q")
        assert win.keys_pressed() == ["q"] and win.keys_pressed() == []
        assert win.is_open()


def test_renderer_draws_in_the_windows_context(display):
    from kitsuke.render.window import MirrorWindow

    with MirrorWindow(160, 120, "test", visible=False) as win:
        r = Renderer(win.context, 160, 120)
        v, f, n = box_mesh(np.zeros(3), np.array([0.4, 0.4, 0.4]))
        cam = Camera.look_at(Intrinsics.from_fov(160, 120, 0.8), np.array([0, 0, 2.0]), np.zeros(3))
        img = r.render([MeshLayer("box", v, f, n)], cam)
        assert (img[:, :, 3] > 0).mean() > 0.05
        win.show(img[:, :, :3])
        r.release()


def test_no_display_is_one_clear_line(monkeypatch):
    from kitsuke.render.window import MirrorWindow

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(KitsukeInputError, match="no display"):
        MirrorWindow(160, 120)
