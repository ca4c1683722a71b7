"""kitsuke: kimono virtual try-on.

Data flows one way, one sub-package per stage::

    source -> pose -> correction -> cloth -> render -> composite -> sink
                          ^
               acquisition (offline: measures E and K from the cloth)

Units are SI throughout: metres, radians, seconds; Y up, right-handed, floor
plane X-Z. The thin public API is re-exported here, one name per step of a
script (``examples/`` runs each):

- motion in: ``read_bvh`` (a ``BvhClip``: motion, joint mapping, units),
  ``paper_clip`` (one of the paper's two experiment motions, as a clip),
  ``lower_body_from_motion``;
- correction: ``load_profile`` (by name or file), ``profile_for`` (the one
  a garment and body are corrected with), ``make_corrector`` (by name, ``METHODS``;
  ``correct(lower)`` for a clip, ``step(pose)`` for a stream), ``evaluate``;
- BVH out: ``corrected_document``, ``document_for``, ``write_bvh``;
- cloth: ``load_garment``, ``corrected_pose``, ``simulate_pose``;
- try-on: ``TryOnOptions``, ``dress_image``, ``dress_video``.

The cloth and try-on names load their stages (numba, MediaPipe, OpenGL) on
first use, so ``import kitsuke`` stays quick.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"  # before the imports: modules below read it

from kitsuke.core.lower_body import LowerBody, lower_body_from_motion
from kitsuke.core.motion import Motion
from kitsuke.core.skeleton import Skeleton
from kitsuke.correction.baselines import METHODS, make_corrector
from kitsuke.correction.metrics import evaluate
from kitsuke.correction.profile import ConstraintProfile, load_profile, profile_for
from kitsuke.errors import KitsukeInputError
from kitsuke.experiment.paper_motions import paper_clip, paper_motion
from kitsuke.source.bvh import BvhClip, read_bvh

#: Public names whose stage is imported on first use: name -> module.
_LAZY = {
    "corrected_document": "kitsuke.sink.bvh",
    "document_for": "kitsuke.sink.bvh",
    "write_bvh": "kitsuke.sink.bvh",
    "load_garment": "kitsuke.cloth.garment",
    "corrected_pose": "kitsuke.cloth.run",
    "simulate_pose": "kitsuke.cloth.run",
    "TryOnOptions": "kitsuke.live.app",
    "dress_image": "kitsuke.live.app",
    "dress_video": "kitsuke.live.app",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # later lookups skip this function
        return value
    raise AttributeError(f"module 'kitsuke' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))  # the lazy names too, before their first use


__all__ = [  # the names in _LAZY load on first use
    "METHODS",
    "BvhClip",
    "ConstraintProfile",
    "KitsukeInputError",
    "LowerBody",
    "Motion",
    "Skeleton",
    "TryOnOptions",
    "__version__",
    "corrected_document",
    "corrected_pose",
    "document_for",
    "dress_image",
    "dress_video",
    "evaluate",
    "load_garment",
    "load_profile",
    "lower_body_from_motion",
    "make_corrector",
    "paper_clip",
    "paper_motion",
    "profile_for",
    "read_bvh",
    "simulate_pose",
    "write_bvh",
]
