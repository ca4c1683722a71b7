"""A desktop window that shows frames: the mirror's screen (glfw, whose wheel ships the library).

    with MirrorWindow(1280, 720, "kitsuke") as win:
        while win.is_open():
            win.show(frame)                  # (H, W, 3) uint8, row 0 = top
            for key in win.keys_pressed():   # "q", "c", "d", "g", "p", "s", "space", ...
                ...

The window has its own OpenGL context; ``context`` hands it to a
``Renderer`` so the same renderer draws offscreen either way. Without a
display, opening it is one clear line (``KitsukeInputError``).
"""

from __future__ import annotations

import os
import warnings
from typing import TYPE_CHECKING, Any, Self

import numpy as np

from kitsuke.errors import KitsukeInputError, first_line

if TYPE_CHECKING:
    import moderngl

_VERTEX = """
#version 330
in vec2 in_pos;
out vec2 uv;
void main() {
    uv = vec2(in_pos.x * 0.5 + 0.5, 0.5 - in_pos.y * 0.5);  // image row 0 at the top
    gl_Position = vec4(in_pos, 0.0, 1.0);
}
"""
_FRAGMENT = """
#version 330
uniform sampler2D image;
in vec2 uv;
out vec4 colour;
void main() { colour = vec4(texture(image, uv).rgb, 1.0); }
"""


def letterbox(image_w: int, image_h: int, screen_w: int, screen_h: int) -> tuple[int, int, int, int]:
    """(x, y, w, h) of the largest rectangle with the image's aspect centred on the screen
    (a 640x480 camera on a 16:9 screen is not stretched), pixels."""
    scale = min(screen_w / image_w, screen_h / image_h)
    w, h = max(1, round(image_w * scale)), max(1, round(image_h * scale))
    return (screen_w - w) // 2, (screen_h - h) // 2, w, h


class MirrorWindow:
    """A window of ``width_px`` x ``height_px`` that shows one image per call.

    Parameters
    ----------
    width_px, height_px
        Client area size.
    title
        Window title.
    fullscreen
        On the primary monitor, at its own resolution.
    visible
        False for tests (the window exists, drawn into, not mapped).
    """

    def __init__(self, width_px: int, height_px: int, title: str = "kitsuke", fullscreen: bool = False,
                 visible: bool = True) -> None:
        import glfw

        from kitsuke.render.context import window_context

        self._glfw = glfw
        with warnings.catch_warnings():  # glfw warns of the missing display too: kitsuke's one line says it
            warnings.simplefilter("ignore", glfw.GLFWError)
            ok = glfw.init()
        if not ok:
            named = os.environ.get("DISPLAY")
            raise KitsukeInputError(
                "display", f"cannot open a window: nothing answers on DISPLAY={named} (start the X server there, "
                "or run under Xvfb)" if named else "cannot open a window: no display (set DISPLAY, or run under Xvfb)")
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.VISIBLE, glfw.TRUE if visible else glfw.FALSE)
        monitor = glfw.get_primary_monitor() if fullscreen else None
        if monitor is not None:
            mode = glfw.get_video_mode(monitor)
            width_px, height_px = mode.size.width, mode.size.height
        # glfw's window pointer; None once closed
        self._win: Any = glfw.create_window(int(width_px), int(height_px), title, monitor, None)
        if not self._win:
            glfw.terminate()
            raise KitsukeInputError("display", "cannot open a window: no OpenGL 3.3 context on this display")
        glfw.make_context_current(self._win)
        glfw.swap_interval(0)  # latency over tearing: never wait for vsync
        try:
            self.context = window_context(advice="this display gives no OpenGL 3.3 context")
            self._prog = self.context.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
        except Exception as exc:  # noqa: BLE001 - any GL failure: the window goes, one line
            self.close()
            why = exc.problem if isinstance(exc, KitsukeInputError) else first_line(exc)
            raise KitsukeInputError("display", f"cannot draw in the window: {why}") from None
        self.width_px, self.height_px = int(width_px), int(height_px)
        quad = np.array([-1, -1, 1, -1, -1, 1, 1, 1], dtype="f4")
        self._vbo = self.context.buffer(quad.tobytes())
        self._vao = self.context.vertex_array(self._prog, [(self._vbo, "2f", "in_pos")])
        self._tex: moderngl.Texture | None = None
        self._keys: list[str] = []
        glfw.set_key_callback(self._win, self._on_key)

    def _on_key(self, _win, key, _scancode, action, _mods) -> None:
        glfw = self._glfw
        if action != glfw.PRESS:
            return
        name = glfw.get_key_name(key, 0)
        special = {glfw.KEY_SPACE: "space", glfw.KEY_ESCAPE: "escape", glfw.KEY_LEFT: "left",
                   glfw.KEY_RIGHT: "right", glfw.KEY_UP: "up", glfw.KEY_DOWN: "down"}
        self._keys.append(name or special.get(key, f"key{key}"))

    def press(self, key: str) -> None:
        """Queue a key as if pressed (scripted runs, tests)."""
        self._keys.append(key)

    def keys_pressed(self) -> list[str]:
        """Keys pressed since the last call (events are polled here)."""
        self._glfw.poll_events()
        keys, self._keys = self._keys, []
        return keys

    def is_open(self) -> bool:
        """False once the user has closed the window."""
        return not self._glfw.window_should_close(self._win)

    def show(self, frame: np.ndarray, swap: bool = True) -> None:
        """Draw ``frame`` (H, W, 3) uint8 scaled to the window, and swap (unless ``swap`` is False)."""
        h, w = frame.shape[:2]
        tex = self._tex
        if tex is None or tex.size != (w, h):
            if tex is not None:
                tex.release()
            tex = self._tex = self.context.texture((w, h), 3)
            tex.filter = (self.context.LINEAR, self.context.LINEAR)
        tex.write(np.ascontiguousarray(frame, dtype=np.uint8).tobytes())
        self.context.screen.use()
        fw, fh = self._glfw.get_framebuffer_size(self._win)
        self.context.clear(0.0, 0.0, 0.0)
        self.context.viewport = letterbox(w, h, fw, fh)
        tex.use(0)
        self._vao.render(self.context.TRIANGLE_STRIP)
        if swap:
            self._glfw.swap_buffers(self._win)

    def read_screen(self) -> np.ndarray:
        """(H, W, 3) uint8 what the window's back buffer holds now, row 0 = top (tests)."""
        w, h = self._glfw.get_framebuffer_size(self._win)
        data = self.context.screen.read(viewport=(0, 0, w, h), components=3)
        return np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1]

    def close(self) -> None:
        """Destroy the window and end GLFW; safe to call twice."""
        if self._win is not None:
            self._glfw.destroy_window(self._win)
            self._win = None
            self._glfw.terminate()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
