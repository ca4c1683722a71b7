"""OpenGL contexts: headless through EGL for the renderer, and the mirror window's.

The renderer takes any ``moderngl.Context``; this module is the one place that
makes one: ``headless_context`` for rendering off screen, ``window_context``
for the live mirror's window (``render/window.py``), which makes its own
context current first.
"""

from __future__ import annotations

from typing import Any

import moderngl

from kitsuke.errors import KitsukeInputError, first_line

#: Debian packages that give headless OpenGL (EGL + Mesa's software driver, llvmpipe).
EGL_PACKAGES = ("libegl1", "libgl1", "libegl-mesa0", "libgl1-mesa-dri")

#: The OpenGL version the renderer's shaders need (GLSL 330).
REQUIRED_GL = 330


def headless_context(**backend_kwargs: str) -> moderngl.Context:
    """A standalone OpenGL context through EGL (no display needed).

    Parameters
    ----------
    **backend_kwargs
        Passed to glcontext's EGL backend (``libegl``, ``libgl``, ``device_index``).

    Returns
    -------
    moderngl.Context
        A context of at least OpenGL 3.3; on a machine without a GPU, Mesa's
        llvmpipe software rasteriser.

    Raises
    ------
    KitsukeInputError
        One line naming the system packages to install, when EGL or a usable
        OpenGL driver is missing.
    """
    try:
        settings: dict[str, Any] = {"backend": "egl", **backend_kwargs}  # moderngl's stub types them as dicts
        ctx = moderngl.create_standalone_context(require=REQUIRED_GL, **settings)
    except Exception as exc:  # noqa: BLE001 - glcontext raises bare Exception, OSError, ImportError
        raise KitsukeInputError(
            "OpenGL (EGL)",
            f"no headless OpenGL context ({first_line(exc)}); "
            f"install the system packages: apt-get install {' '.join(EGL_PACKAGES)}",
        ) from None
    return ctx


def window_context(advice: str = "open the window first, or use headless_context()") -> moderngl.Context:
    """Wrap the OpenGL context already current in a window (glfw, pyglet, Qt).

    The live mirror's window (``render/window.MirrorWindow``, glfw) makes its
    context current, then wraps it here and draws each composited frame as a
    texture on a full-window quad. ``advice`` ends the error's line (what the
    caller's user can do).

    Raises
    ------
    KitsukeInputError
        When no OpenGL context is current in this thread.
    """
    try:
        return moderngl.create_context(require=REQUIRED_GL)
    except Exception as exc:  # noqa: BLE001 - as above, per window backend
        raise KitsukeInputError(
            "OpenGL (window)",
            f"no current OpenGL context to attach to ({first_line(exc)}); {advice}",
        ) from None
