"""Picture files read as a viewer shows them: EXIF orientation, CMYK, by every reader that uses them."""

from __future__ import annotations

import numpy as np
import pytest

from kitsuke.render.patterns import load_pattern
from kitsuke.source.frames import read_image
from kitsuke.source.picture import read_picture
from tests.paths import IMAGES

MESSI = IMAGES / "messi5.jpg"  # 548x342 colour


@pytest.fixture(scope="module")
def pictures(tmp_path_factory):
    """messi5 stored on its side with an EXIF orientation, and as CMYK JPEG and TIFF."""
    from PIL import Image

    folder = tmp_path_factory.mktemp("pictures")
    photo = Image.open(MESSI)
    exif = Image.Exif()
    exif[0x0112] = 6  # Orientation: the stored picture is to be turned 90° clockwise to view it
    photo.transpose(Image.Transpose.ROTATE_90).save(folder / "portrait.jpg", exif=exif, quality=95)
    photo.convert("CMYK").save(folder / "cmyk.jpg", quality=95)
    photo.convert("CMYK").save(folder / "cmyk.tif")  # imageio's own pick for a TIFF is tifffile
    return folder


@pytest.mark.parametrize("name", ["portrait.jpg", "cmyk.jpg", "cmyk.tif"])
@pytest.mark.parametrize("reader", [lambda p: read_picture(p), lambda p: read_image(p).image, load_pattern],
                         ids=["read_picture", "read_image", "load_pattern"])
def test_a_picture_reads_as_a_viewer_shows_it(pictures, name, reader):
    """Read without its orientation, a phone's portrait lay on its side and the kimono was drawn
    on a lying figure; a CMYK file's four channels were taken for RGBA, a colour negative."""
    upright = np.asarray(read_picture(MESSI), dtype=int)
    image = np.asarray(reader(pictures / name))
    assert image.shape == upright.shape
    assert np.abs(image.astype(int) - upright).mean() < 3.0


@pytest.mark.filterwarnings("ignore:ImageIO's vendored tifffile backend is deprecated:DeprecationWarning")
def test_a_picture_pillow_cannot_open_is_read_by_imageios_own_plugin(tmp_path):
    import imageio.v3 as iio

    rgb = np.linspace(0, 1, 4 * 5 * 3, dtype=np.float32).reshape(4, 5, 3)
    iio.imwrite(tmp_path / "float.tiff", rgb)  # a float RGB TIFF: tifffile's, not Pillow's
    np.testing.assert_array_equal(read_picture(tmp_path / "float.tiff"), rgb)
