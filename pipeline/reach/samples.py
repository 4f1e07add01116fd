"""The motion between poses sampled densely, and the TCP frames along a path."""
from __future__ import annotations

import numba
import numpy as np
from scipy.spatial.transform import Rotation

from ..paths import Paths

ROT_STEP_DEG = 5.0     # orientation step of the densified motion


def densify(positions_mm: np.ndarray, rotations: np.ndarray, groups: np.ndarray, grid_mm: float):
    """Insert samples between consecutive poses of the same group: position linear, rotation slerp, at most grid_mm
    and ROT_STEP_DEG apart. positions (w, 3), rotations (w, 3, 3), groups (w,).

    Returns positions (D, 3), rotations (D, 3, 3), source (D,) index of the pose at or before each sample, and
    is_source (D,) True on the original poses.
    """
    w = len(positions_mm)
    same = np.r_[groups[1:] == groups[:-1], False] if w else np.zeros(0, bool)
    nxt = np.minimum(np.arange(w) + 1, max(w - 1, 0))
    rel = Rotation.from_matrix(np.swapaxes(rotations, 1, 2) @ rotations[nxt]).as_rotvec().reshape(-1, 3) if w else \
        np.zeros((0, 3))
    dist = np.linalg.norm(positions_mm[nxt] - positions_mm, axis=1)
    steps = np.maximum.reduce([np.ones(w, int), np.ceil(dist / grid_mm - 1e-9).astype(int),
                               np.ceil(np.degrees(np.linalg.norm(rel, axis=1)) / ROT_STEP_DEG - 1e-9).astype(int)])
    count = np.where(same, steps, 1)
    src = np.repeat(np.arange(w), count)
    local = np.arange(len(src)) - np.repeat(np.cumsum(count) - count, count)
    t = (local / steps[src])[:, None]
    pos = positions_mm[src] + t * (positions_mm[nxt[src]] - positions_mm[src])
    rot = rotations[src] @ Rotation.from_rotvec(t * rel[src]).as_matrix().reshape(-1, 3, 3)
    return pos, rot, src, local == 0


def reference_frames(paths: Paths) -> np.ndarray:
    """(P, 3, 3) TCP frames in the part frame with z = approach and x carried along each path by the least rotation.

    The first x of a path is the part's +z ("up") made perpendicular to the spray axis (+x when spraying vertically),
    so roll 0 means the same thing on every pose of a path and a constant roll keeps J6 steady.
    """
    z = np.asarray(paths.approach, float)
    z = z / np.linalg.norm(z, axis=1, keepdims=True)
    x = _carry(np.ascontiguousarray(z), np.r_[True, np.diff(paths.path_ids) != 0])
    return np.stack([x, np.cross(z, x), z], axis=2)


@numba.njit(cache=True, nogil=True)
def _carry(z, starts):
    """(P, 3) x axes: the previous one made perpendicular to z, or at a path start (or where that vanishes) "up"
    (+z, or +x when z is near vertical) made perpendicular to z."""
    x = np.empty_like(z)
    for i in range(len(z)):
        g = x[i - 1].copy() if i > 0 and not starts[i] else np.zeros(3)
        g -= (g @ z[i]) * z[i]
        if np.sqrt(g @ g) < 1e-6:
            g[:] = 0.0
            g[0 if abs(z[i, 2]) >= 0.9 else 2] = 1.0
            g -= (g @ z[i]) * z[i]
        x[i] = g / np.sqrt(g @ g)
    return x
