"""Which faces of a part are paintable: visible from outside along some direction."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .surface import PaintSurface


def _fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) unit vectors spread evenly over the sphere (deterministic)."""
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    r = np.sqrt(1 - z ** 2)
    phi = math.pi * (1 + 5 ** 0.5) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def paintable_exterior(surface: PaintSurface, n_directions: int = 64, floor: bool = False) -> np.ndarray:
    """(F,) bool: faces whose centroid can be seen from outside the part's bounding box along at least one of
    `n_directions` evenly spread directions on the face's paintable side(s). Faces inside closed cavities or pressed
    against another body are not paintable. With floor=True the part rests on the plane z = its lowest vertex and no
    ray may arrive from below that plane (so a resting part's bottom counts only where it is visible)."""
    dirs = _fibonacci_sphere(n_directions)
    stride = next(k for k in range(int(n_directions * 0.618), n_directions) if math.gcd(k, n_directions) == 1)
    dirs = dirs[(np.arange(n_directions) * stride) % n_directions]  # consecutive tries point far apart
    reach = 2.0 * float(np.linalg.norm(surface.mesh.extents)) + 1.0
    exterior = np.zeros(surface.n_faces, dtype=bool)
    for d in dirs:
        if floor and d[2] <= 1e-6:
            continue
        facing = surface.normals @ d
        usable = (np.abs(facing) > 0.1) if surface.two_sided else (facing > 0.1)
        f = np.flatnonzero(usable & ~exterior)
        if not len(f):
            continue
        origins = surface.centroids_mm[f] + reach * d
        seen = surface.visible(origins, np.broadcast_to(-d, (len(f), 3)), np.full(len(f), reach))
        exterior[f[seen]] = True
    return exterior
