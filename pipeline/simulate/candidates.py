"""Which faces each gun pose may reach: k-d tree range queries around the spray cone, culled per patch."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

if TYPE_CHECKING:
    from .surface import PaintSurface


def cone_sections(half_slope: float, standoff: float, max_range: float) -> np.ndarray:
    """Balls that together cover the spray cone from the nozzle to max_range, for k-d tree range queries.

    Returns (S, 4): [h_start, h_end, ball centre along the axis, ball radius] per axial section. Sections end at
    the standoff, then at 3x, 9x, ... the standoff: the first ball meets the standoff plane exactly in the footprint and
    the second barely beyond it, so surfaces near the standoff (the usual case) bring few needless candidates."""
    bounds = [0.0]
    while bounds[-1] < max_range:
        bounds.append(min(max_range, standoff if bounds[-1] == 0 else 3 * bounds[-1]))
    rows = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        c = min(b, (1 + half_slope ** 2) * (a + b) / 2)
        radius = max(math.hypot(c - a, half_slope * a), math.hypot(b - c, half_slope * b)) * (1 + 1e-9) + 1e-6
        rows.append((a, b, c, radius))
    return np.asarray(rows, float)


def candidate_pairs(surface: PaintSurface, nozzles: np.ndarray, approach: np.ndarray, poses: np.ndarray,
                sections: np.ndarray, half_slope: float) -> tuple[np.ndarray, ...]:
    """(pose, face, d, h, dd) for the face centroids inside the round cone of slope half_slope (radius / distance)
    of each pose, out to the last section's end: d (n, 3) = centroid - nozzle, h (n,) = its distance along the axis,
    dd (n,) = |d|^2.
    Faces whose plane the nozzle is behind are left out (unless the surface is two-sided). An elliptical footprint's
    exact test is the caller's.

    One k-d tree range query per axial section (and class of patch size) finds, for all poses at once, the patches
    near the section's ball; patches behind the nozzle or surely outside the cone (tested with their radius as
    margin) are dropped before their faces are expanded, once per pose."""
    k = half_slope
    n_patches = len(surface.patch_count)
    found = []
    for a, b, c, radius in sections:
        balls = cKDTree(nozzles[poses] + c * approach[poses])
        pose, patch = [], []
        for ids, tree, largest in surface.patch_trees:
            m = balls.sparse_distance_matrix(tree, radius + largest, output_type="ndarray")
            pose.append(poses[m["i"]])
            patch.append(ids[m["j"]])
        pose, patch = np.concatenate(pose), np.concatenate(patch)
        rel = surface.patch_centres_mm[patch] - nozzles[pose]
        hq = np.einsum("ij,ij->i", rel, approach[pose])
        rq2 = np.einsum("ij,ij->i", rel, rel) - hq ** 2
        rp = surface.patch_radii_mm[patch]
        reach = k * (hq + rp) + rp * (1 + k)  # a point of the patch is in the cone only if radial <= reach
        keep = (hq + rp > a) & (hq - rp <= b) & (reach >= 0) & (rq2 <= reach ** 2)
        if not surface.two_sided:
            first = surface.patch_start[patch]
            keep &= np.einsum("ij,ij->i", nozzles[pose], surface.normals[first]) > surface.plane_offsets_mm[first]
        found.append(pose[keep] * n_patches + patch[keep])
    # a patch near two sections' balls is expanded once (np.unique hashes int64 ids: ~40x slower here than a sort)
    pair = np.sort(np.concatenate(found))
    pair = pair[np.r_[True, pair[1:] != pair[:-1]]] if len(pair) else pair
    pose, patch = pair // n_patches, pair % n_patches
    counts = surface.patch_count[patch]
    face = np.repeat(surface.patch_start[patch] - (np.cumsum(counts) - counts), counts) + np.arange(counts.sum())
    pose = np.repeat(pose, counts)
    d = surface.centroids_mm[face] - nozzles[pose]
    h = np.einsum("ij,ij->i", d, approach[pose])
    dd = np.einsum("ij,ij->i", d, d)
    keep = (h > 0) & (h <= sections[-1, 1]) & (dd < (1 + k * k) * h * h)
    return pose[keep], face[keep], d[keep], h[keep], dd[keep]
