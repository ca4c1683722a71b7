"""kitsuke: kimono virtual try-on.

Data flows one way, one sub-package per stage::

    source -> pose -> correction -> cloth -> render -> composite -> sink
                          ^
               acquisition (offline: measures E and K from the cloth)

Units are SI throughout: metres, radians, seconds; Y up, right-handed, floor
plane X-Z. The thin public API is re-exported here.
"""

from kitsuke.core.lower_body import LowerBody, lower_body_from_motion
from kitsuke.core.motion import Motion
from kitsuke.core.skeleton import Skeleton
from kitsuke.correction.profile import ConstraintProfile, load_profile
from kitsuke.errors import KitsukeInputError
from kitsuke.source.bvh import BvhClip, read_bvh

__version__ = "0.1.0"

__all__ = [
    "BvhClip",
    "ConstraintProfile",
    "KitsukeInputError",
    "LowerBody",
    "Motion",
    "Skeleton",
    "__version__",
    "load_profile",
    "lower_body_from_motion",
    "read_bvh",
]
