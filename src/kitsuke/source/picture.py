"""A picture file as a viewer shows it: turned by its EXIF orientation, CMYK as RGB.

Shared by the photographs (``source.frames.read_image``) and the garment's
fabric images (``render.patterns.load_pattern``). A phone stores a portrait's
pixels on their side with an EXIF orientation that every viewer applies, and
a CMYK JPEG or TIFF has four channels that are not RGBA (read as such, a
colour negative); imageio does neither unless asked, and only its Pillow
plugin can be asked.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np

#: Pillow's modes that are not gray, RGB or their alpha: read converted to RGB.
CONVERTED_MODES = frozenset({"CMYK", "YCbCr", "LAB", "HSV"})


def read_picture(path: str | os.PathLike) -> np.ndarray:
    """The pixels of ``path`` as imageio reads them, upright and in RGB(A) or grey.

    Pillow reads it where it can (EXIF orientation applied, CMYK, YCbCr, LAB and
    HSV converted to RGB); anything Pillow cannot open (a float TIFF) is read
    by imageio's own choice of plugin, as it is.

    Returns
    -------
    np.ndarray
        (H, W), (H, W, C) or, for an animation, (N, H, W, C); the file's dtype.

    Raises
    ------
    Exception
        Whatever imageio's plugins raise for a file that is not a picture.
    """
    import imageio.v3 as iio

    path = Path(path)  # imageio's stub names Path, not os.PathLike
    with warnings.catch_warnings():  # a non-image makes imageio try its deprecated plugins
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            mode = iio.immeta(path, plugin="pillow").get("mode")
        except Exception:  # noqa: BLE001 - not for Pillow: imageio's other plugins, and their errors
            return np.asarray(iio.imread(path))
        return np.asarray(iio.imread(path, plugin="pillow", rotate=True,
                                     mode="RGB" if mode in CONVERTED_MODES else None))
