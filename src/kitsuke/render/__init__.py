"""Rendering room (issue 5): headless OpenGL, pinhole camera, fabric patterns, compositing.

Modules: ``context`` (an OpenGL context, headless through EGL), ``camera``
(pinhole intrinsics in pixels, world-to-camera pose), ``patterns`` (Japanese
fabric textures), ``renderer`` (mesh layers to colour, depth in metres and
per-layer masks), ``composite`` (render over a video frame).
"""
