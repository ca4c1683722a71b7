"""Rendering: headless OpenGL, pinhole camera, fabric patterns, compositing over the frame.

Modules: ``context`` (an OpenGL context, headless through EGL), ``camera``
(pinhole intrinsics in pixels, world-to-camera pose), ``patterns`` (Japanese
fabric textures), ``mesh`` (GPU meshes of the kimono and body), ``renderer``
(mesh layers to colour, depth in metres and per-layer masks), ``scene``
(what is drawn, and the view cameras), ``clip`` (a whole clip to video),
``composite`` (render over a video frame), ``erase`` (the raw body removed
where the correction moved it), ``window`` (the mirror's window).
"""
