"""Checks that a saved figure drew something, from its pixels, not its file size."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def drawn_colour_share(png: Path) -> float:
    """Share of the image's pixels in colour (HSV saturation above 0.3 and not near white or
    black). Matplotlib's empty axes, ticks, labels and titles are black, white and grey only:
    anything above zero is a plotted line, marker, patch or image."""
    import matplotlib.image as mpimg
    rgb = np.asarray(mpimg.imread(png), float)[..., :3]
    hi, lo = rgb.max(axis=-1), rgb.min(axis=-1)
    saturation = np.where(hi > 0, (hi - lo) / np.maximum(hi, 1e-12), 0.0)
    return float(np.mean((saturation > 0.3) & (hi > 0.15)))


def assert_drawn(png: Path, at_least: float = 0.002) -> None:
    """The PNG is a PNG and at least `at_least` of it is colour: not an empty axes."""
    assert Path(png).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n', png
    share = drawn_colour_share(png)
    assert share >= at_least, f'{png}: {share:.4f} of it in colour, an empty plot?'
