"""The OpenGL context: a real headless EGL context (Mesa llvmpipe here) that draws, and one-line errors."""

from __future__ import annotations

import re
import threading

import moderngl
import numpy as np
import pytest

from kitsuke.errors import KitsukeInputError
from kitsuke.render.context import (
    EGL_PACKAGES,
    REQUIRED_GL,
    headless_context,
    window_context,
)
from tests.conftest import make_current
from tests.paths import REPO

pytestmark = pytest.mark.usefixtures("gl_context_current")

_TRIANGLE_VS = """
#version 330
in vec2 in_pos;
void main() { gl_Position = vec4(in_pos, 0.0, 1.0); }
"""
_TRIANGLE_FS = """
#version 330
uniform vec3 u_colour;
out vec4 f_colour;
void main() { f_colour = vec4(u_colour, 1.0); }
"""


def clear_and_read(ctx: moderngl.Context, rgb: tuple[float, float, float], size=(8, 6)) -> np.ndarray:
    """Clear a fresh framebuffer of ``ctx`` to ``rgb`` and read it back: (H, W, 4) uint8."""
    fbo = ctx.simple_framebuffer(size, components=4)
    fbo.use()
    ctx.clear(*rgb, 1.0)
    out = np.frombuffer(fbo.read(components=4), np.uint8).reshape(size[1], size[0], 4)
    fbo.release()
    return out


def test_headless_context_is_at_least_gl_330(gl_context):
    """The context the renderer needs: OpenGL 3.3 or later, from a named driver."""
    assert isinstance(gl_context, moderngl.Context)
    assert REQUIRED_GL == 330 and gl_context.version_code >= REQUIRED_GL
    assert gl_context.info["GL_RENDERER"]  # e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
    major, minor = (int(x) for x in re.match(r"(\d+)\.(\d+)", gl_context.info["GL_VERSION"]).groups())
    assert 100 * major + 10 * minor >= REQUIRED_GL


def test_context_clears_and_reads_back_exact_colours(gl_context):
    """Clear to (0.2, 0.4, 0.6): every pixel reads back round(255 x) = (51, 102, 153, 255)."""
    img = clear_and_read(gl_context, (0.2, 0.4, 0.6))
    assert img.shape == (6, 8, 4)
    np.testing.assert_array_equal(img, np.broadcast_to([51, 102, 153, 255], img.shape))


def test_context_runs_glsl_330_and_rasterises_a_triangle(gl_context):
    """A #version 330 shader compiles; a triangle over the lower-left half of the view covers the
    pixel centres below the diagonal (x + y < 0 in clip space) and nothing above it."""
    ctx = gl_context
    w, h = 40, 40
    prog = ctx.program(vertex_shader=_TRIANGLE_VS, fragment_shader=_TRIANGLE_FS)
    prog["u_colour"].value = (1.0, 0.0, 0.0)
    vbo = ctx.buffer(np.array([[-1, -1], [1, -1], [-1, 1]], np.float32).tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "2f", "in_pos")])
    fbo = ctx.simple_framebuffer((w, h), components=4)
    try:
        fbo.use()
        ctx.clear(0.0, 0.0, 1.0, 1.0)
        vao.render(moderngl.TRIANGLES)
        img = np.frombuffer(fbo.read(components=4), np.uint8).reshape(h, w, 4)  # row 0 = bottom in GL
    finally:
        for obj in (vao, vbo, prog, fbo):
            obj.release()
    col, row = np.meshgrid(np.arange(w), np.arange(h))
    # pixel centres in clip space: x + y = (col + row + 1) / 20 - 2, on the diagonal when col + row = 39
    s = col + row
    red = (img[..., 0] == 255) & (img[..., 2] == 0)
    blue = (img[..., 0] == 0) & (img[..., 2] == 255)
    assert (red | blue).all()  # no third colour, no blending
    np.testing.assert_array_equal(red[s != w - 1], (s < w - 1)[s != w - 1])
    assert red[s < w - 1].sum() == (w * h - w) // 2  # 780 pixel centres below the diagonal


def test_a_second_context_leaves_the_first_ones_objects_intact(gl_context):
    """A framebuffer drawn in one context keeps its pixels while a second context is made and drawn in;
    each context's GL calls go where they belong once it is made current again."""
    mine = gl_context.simple_framebuffer((8, 6), components=4)
    mine.use()
    gl_context.clear(0.0, 1.0, 0.0, 1.0)
    other = headless_context()  # now current
    try:
        assert other.version_code >= REQUIRED_GL
        theirs = clear_and_read(other, (1.0, 0.0, 0.0))
        make_current(gl_context)
        kept = np.frombuffer(mine.read(components=4), np.uint8).reshape(6, 8, 4)
        mine.release()
    finally:
        other.release()
    np.testing.assert_array_equal(theirs, np.broadcast_to([255, 0, 0, 255], theirs.shape))
    np.testing.assert_array_equal(kept, np.broadcast_to([0, 255, 0, 255], kept.shape))
    assert type(other.mglo).__name__ == "InvalidObject"  # released: its GL objects are gone


@pytest.mark.parametrize("kwargs, named", [
    ({"libegl": "libEGL_not_installed.so.1"}, "libEGL_not_installed.so.1"),
    ({"libgl": "libGL_not_installed.so.1"}, "libGL_not_installed.so.1"),
    ({"device_index": 99}, "device index 99"),
])
def test_unusable_egl_is_one_line_naming_the_cause_and_the_packages(kwargs, named):
    """A missing library or device: KitsukeInputError, one line, the cause and apt-get with every package."""
    with pytest.raises(KitsukeInputError) as e:
        headless_context(**kwargs)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("OpenGL (EGL): no headless OpenGL context (")
    assert named in msg
    assert f"apt-get install {' '.join(EGL_PACKAGES)}" in msg
    assert e.value.__suppress_context__  # glcontext's traceback is not chained on


def test_the_packages_named_are_the_ones_make_test_installs():
    """EGL_PACKAGES: the Makefile's GL_PACKAGES less the X server (xvfb, for the window's tests)."""
    makefile = (REPO / "Makefile").read_text(encoding="utf-8")
    listed = re.search(r"^GL_PACKAGES\s*:=\s*(.+)$", makefile, re.MULTILINE).group(1).split()
    assert tuple(p for p in listed if p != "xvfb") == EGL_PACKAGES


def test_window_context_without_a_window_says_what_to_do():
    """No window's context current (a thread of its own): one line pointing at headless_context."""
    caught: list[BaseException] = []

    def attach() -> None:
        try:
            window_context()
        except BaseException as exc:  # noqa: BLE001 - handed to the test thread
            caught.append(exc)

    t = threading.Thread(target=attach)
    t.start()
    t.join(30)
    assert len(caught) == 1 and isinstance(caught[0], KitsukeInputError), caught
    msg = str(caught[0])
    assert msg.startswith("OpenGL (window): no current OpenGL context to attach to (")
    assert "\n" not in msg and "open the window first, or use headless_context()" in msg
