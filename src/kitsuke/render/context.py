"""An OpenGL context for the renderer: headless through EGL now, a window's later.

The renderer takes any ``moderngl.Context``; this module is the one place that
makes one, so a window (issue 6, live mirror) only adds a function here.
"""

from __future__ import annotations

import moderngl

from kitsuke.errors import KitsukeInputError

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
        ctx = moderngl.create_standalone_context(
            require=REQUIRED_GL, backend="egl", **backend_kwargs
        )
    except Exception as exc:  # noqa: BLE001 - glcontext raises bare Exception, OSError, ImportError
        raise KitsukeInputError(
            "OpenGL (EGL)",
            f"no headless OpenGL context ({_first_line(exc)}); "
            f"install the system packages: apt-get install {' '.join(EGL_PACKAGES)}",
        ) from None
    return ctx


def window_context() -> moderngl.Context:
    """Wrap the OpenGL context already current in a window (glfw, pyglet, Qt).

    The seam for the live mirror: the window library makes the context current,
    then the renderer draws into its own framebuffer and the window blits it.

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
            f"no current OpenGL context to attach to ({_first_line(exc)}); "
            "open the window first, or use headless_context()",
        ) from None


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0]
