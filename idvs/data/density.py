"""The object density map layout (InterFuser's "traffic meta", §3.6), shared by labels, models and control.

``density[i, j, c]`` with R = DENSITY_R = 20 and 1 m cells: row ``i`` indexes x (forward), row 0 nearest,
cell centre ``x = (i + 0.5) * CELL``; column ``j`` indexes y (lateral), column 0 rightmost, cell centre
``y = (j + 0.5) * CELL - R / 2``. Channels: DensityChannel. Ego frame, metres, radians.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

DENSITY_R = 20  # R, density map rows = columns (20 x 20 x 7, §3.6)
DENSITY_CHANNELS = 7
CELL = 1.0  # [m] density map cell size (R cells over R metres, §3.6)


class DensityChannel(IntEnum):
    """Channel index of the object density map."""

    PROB = 0
    OFFSET_X = 1  # [m], ego x, from the cell centre
    OFFSET_Y = 2  # [m], ego y, from the cell centre
    HEADING = 3  # [rad], CCW relative to the ego's heading
    LENGTH = 4  # [m]
    WIDTH = 5  # [m]
    SPEED = 6  # [m/s]


# Columns of the (N, 7) array returned by ``density_to_objects``.
OBJ_X, OBJ_Y, OBJ_HEADING, OBJ_LENGTH, OBJ_WIDTH, OBJ_SPEED, OBJ_PROB = range(7)


def cell_center(i: int | np.ndarray, j: int | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ego-frame centre (x, y) [m] of density cell (row i, column j).

    x = (i + 0.5) * CELL,  y = (j + 0.5) * CELL - R * CELL / 2
    """
    i = np.asarray(i)
    j = np.asarray(j)
    return (i + 0.5) * CELL, (j + 0.5) * CELL - DENSITY_R * CELL / 2


def cell_index(x: float | np.ndarray, y: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of ``cell_center``: the (row, column) of the cell containing ego point (x, y).

    i = floor(x / CELL),  j = floor((y + R * CELL / 2) / CELL). Points outside the map give indices
    outside [0, R); check with ``in_map``.
    """
    i = np.floor(np.asarray(x, dtype=np.float64) / CELL).astype(np.int64)
    j = np.floor((np.asarray(y, dtype=np.float64) + DENSITY_R * CELL / 2) / CELL).astype(np.int64)
    return i, j


def in_map(i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """True where (i, j) is a valid density cell."""
    return (i >= 0) & (i < DENSITY_R) & (j >= 0) & (j < DENSITY_R)


def objects_to_density(objects: np.ndarray) -> np.ndarray:
    """Write ego-frame objects (N, 7) [x, y, heading, length, width, speed, prob] into a density map.

    Each object goes to the cell containing its centre (offsets = centre - cell centre); objects outside
    the map are dropped; where two share a cell the later one wins. The inverse of ``density_to_objects``
    for well-separated objects; used by tests and the synthetic profiler (the simulator's oracle may use it).
    """
    density = np.zeros((DENSITY_R, DENSITY_R, DENSITY_CHANNELS), np.float32)
    if len(objects) == 0:
        return density
    i, j = cell_index(objects[:, OBJ_X], objects[:, OBJ_Y])
    ok = in_map(i, j)
    objects, i, j = objects[ok], i[ok], j[ok]
    cx, cy = cell_center(i, j)
    density[i, j, DensityChannel.PROB] = objects[:, OBJ_PROB]
    density[i, j, DensityChannel.OFFSET_X] = objects[:, OBJ_X] - cx
    density[i, j, DensityChannel.OFFSET_Y] = objects[:, OBJ_Y] - cy
    density[i, j, DensityChannel.HEADING] = objects[:, OBJ_HEADING]
    density[i, j, DensityChannel.LENGTH] = objects[:, OBJ_LENGTH]
    density[i, j, DensityChannel.WIDTH] = objects[:, OBJ_WIDTH]
    density[i, j, DensityChannel.SPEED] = objects[:, OBJ_SPEED]
    return density
