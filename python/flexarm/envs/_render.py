"""A small rasterizer for `render_mode="rgb_array"`: links as thick segments on a white
square, numpy only (no display, no matplotlib figure per frame)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

SIZE = 256
_LINK = np.array([0, 92, 170], dtype=np.uint8)
_JOINT = np.array([230, 120, 0], dtype=np.uint8)
_TARGET = np.array([150, 150, 150], dtype=np.uint8)


def _pixels(points: np.ndarray, extent: float) -> np.ndarray:
    """Metres (x right, y up, origin at the centre) to pixel coordinates (col, row)."""
    scale = (SIZE - 1) / (2.0 * extent)
    return np.stack([(points[:, 0] + extent) * scale, (extent - points[:, 1]) * scale], axis=1)


def render_chain(
    points: Sequence[tuple[float, float]],
    extent: float,
    target_height: float | None = None,
    width: float = 5.0,
) -> np.ndarray:
    """`(SIZE, SIZE, 3)` uint8 image of the polyline through `points` (m), the view spanning
    `[-extent, extent]` in both axes; a grey line at `target_height` (m) if given."""
    img = np.full((SIZE, SIZE, 3), 255, dtype=np.uint8)
    rows, cols = np.mgrid[0:SIZE, 0:SIZE]
    grid = np.stack([cols.ravel(), rows.ravel()], axis=1).astype(np.float64)
    if target_height is not None:
        row = _pixels(np.array([[0.0, target_height]]), extent)[0, 1]
        if 0 <= row < SIZE:
            img[int(row), :] = _TARGET
    p = _pixels(np.asarray(points, dtype=np.float64), extent)
    for a, b in zip(p[:-1], p[1:], strict=True):
        ab = b - a
        length2 = float(ab @ ab) or 1.0
        t = np.clip((grid - a) @ ab / length2, 0.0, 1.0)
        d = np.linalg.norm(grid - (a + t[:, None] * ab), axis=1)
        img.reshape(-1, 3)[d <= width] = _LINK
    for c in p:
        d = np.linalg.norm(grid - c, axis=1)
        img.reshape(-1, 3)[d <= width * 0.9] = _JOINT
    return img
