"""Image files: the same image gives the same bytes, whenever it is written."""

import time

import numpy as np
import pytest

from whitted.core.image_io import read_image, write_image


@pytest.mark.parametrize("suffix", [".png", ".exr"])
def test_the_same_image_gives_the_same_bytes_on_every_write(tmp_path, suffix):
    image = np.random.default_rng(3).random((6, 8, 3))
    first = write_image(tmp_path / f"a{suffix}", image, metadata={"ImageDescription": "scene.usda"}).read_bytes()
    time.sleep(1.1)  # OpenImageIO's DateTime has a resolution of one second
    second = write_image(tmp_path / f"b{suffix}", image, metadata={"ImageDescription": "scene.usda"}).read_bytes()
    assert first == second
    _, metadata = read_image(tmp_path / f"a{suffix}")
    assert not metadata.get("DateTime")
