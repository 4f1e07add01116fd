"""Where the gun can spray each face of the paintable exterior from, and the sweepable regions those faces form.

A face side is sprayable along a direction when the nozzle, `standoff_mm` back from the face centroid against that
direction, sees the centroid (one embree segment query through PaintSurface.visible) and, on a floor, stands above
it (with room for the gun behind the nozzle). Directions are tried straight on first, then tilted ever further from
the normal, so a face gets the smallest tilt that works (pocket walls, shelf insides, overhangs only visible at an
angle); among the azimuths of one tilt the one with the most free room behind the nozzle wins (then the one leaning
most away from the part's centre), so neighbouring faces agree and the gun leans out of a pocket, not into it.

Regions: faces whose spray directions fall in the same of 26 direction bins (cube faces, edges and corners, at most
~27 degrees off), connected through shared corners. A plane is one region, a gently curved patch a few, a cylinder a
ring of strips; a pocket's floor is apart from the face around it (the walls between have other directions).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..simulate import PaintSurface

BINS = np.array([v for v in itertools.product((-1, 0, 1), repeat=3) if any(v)], float)
BINS /= np.linalg.norm(BINS, axis=1, keepdims=True)


@dataclass(frozen=True)
class Sides:
    """Sprayable face sides of a surface. Arrays over the S sides.

    face (S,): face of the PaintSurface; normal (S, 3): outward normal of the side; approach (S, 3): unit spray
    direction chosen for it; tilt_deg (S,): its angle from straight on (-normal).
    """

    face: np.ndarray
    normal: np.ndarray
    approach: np.ndarray
    tilt_deg: np.ndarray


def perpendicular_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (n, 3), (n, 3) completing each unit row of n (n, 3) to a right-handed orthonormal frame."""
    helper = np.where(np.abs(n[:, [0]]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return e1, np.cross(n, e1)


def nozzle_clear(surface: PaintSurface, points_mm: np.ndarray, approach: np.ndarray, standoff_mm: float,
                 floor_z_mm: float | None, behind_mm: float = 0.0) -> np.ndarray:
    """(n,) bool: a nozzle standoff_mm behind points (n, 3) against approach (n, 3) sees the point, with behind_mm
    of free room behind it for the gun, and stands above the floor plane when there is one."""
    reach = standoff_mm + behind_mm
    ok = surface.visible(points_mm - reach * approach, approach, np.full(len(points_mm), reach))
    nozzles = points_mm - standoff_mm * approach
    if floor_z_mm is not None:
        ok &= nozzles[:, 2] > floor_z_mm
    return ok


def back_clearance(surface: PaintSurface, nozzles_mm: np.ndarray, approach: np.ndarray, standoff_mm: float,
                   steps: tuple[float, ...] = (1.0, 3.0)) -> np.ndarray:
    """(n,) how many of the lengths steps x standoff behind each nozzle (against the approach) are free of the part:
    room for the gun body and the arm behind it."""
    free = np.zeros(len(nozzles_mm))
    for k in steps:
        free += surface.visible(nozzles_mm, -approach, np.full(len(nozzles_mm), k * standoff_mm))
    return free


def sprayable_sides(surface: PaintSurface, standoff_mm: float, floor_z_mm: float | None,
                    tilts_deg: tuple[float, ...], azimuths: int, behind_mm: float,
                    faces: np.ndarray | None = None) -> Sides:
    """The sides of the paintable exterior the gun can reach at its stand-off, each with its spray direction.

    One-sided surfaces (closed solids) offer the outward side of each exterior face; two-sided ones (open shells)
    both sides. Sides no direction reaches are left out (the repair step reports what stays unpainted). behind_mm: free
    room needed behind the nozzle (see nozzle_clear). faces: only these (default: the whole paintable exterior)."""
    faces = np.flatnonzero(surface.exterior) if faces is None else np.asarray(faces, int)
    signs = [1.0, -1.0] if surface.two_sided else [1.0]
    face = np.concatenate([faces for _ in signs])
    normal = np.concatenate([s * surface.normals[faces] for s in signs])
    centre = surface.centroids_mm[face]
    outward = centre - surface.centroids_mm.mean(axis=0)
    e1, e2 = perpendicular_basis(normal)
    approach = np.full((len(face), 3), np.nan)
    tilt = np.full(len(face), np.nan)
    todo = np.arange(len(face))
    for t in tilts_deg:
        if not len(todo):
            break
        phis = [0.0] if t == 0 else [2 * math.pi * k / azimuths for k in range(azimuths)]
        best_score = np.full(len(todo), -np.inf)
        best = np.full((len(todo), 3), np.nan)
        ct, st = math.cos(math.radians(t)), math.sin(math.radians(t))
        for phi in phis:
            lean = math.cos(phi) * e1[todo] + math.sin(phi) * e2[todo]
            a = -(ct * normal[todo] + st * lean)
            ok = np.flatnonzero(nozzle_clear(surface, centre[todo], a, standoff_mm, floor_z_mm, behind_mm))
            score = np.full(len(todo), -np.inf)
            score[ok] = 0.1 * np.einsum("ij,ij->i", lean[ok], outward[todo[ok]])
            if t > 0:  # several azimuths compete: the most room behind the nozzle first
                score[ok] += back_clearance(surface, centre[todo[ok]] - standoff_mm * a[ok], a[ok], standoff_mm)
            better = score > best_score
            best_score[better], best[better] = score[better], a[better]
        found = np.isfinite(best_score)
        approach[todo[found]], tilt[todo[found]] = best[found], t
        todo = todo[~found]
    keep = np.isfinite(tilt)
    return Sides(face[keep], normal[keep], approach[keep], tilt[keep])


def corner_components(surface: PaintSurface, faces: np.ndarray, labels: np.ndarray) -> list[np.ndarray]:
    """Connected groups of faces (indices into surface, (n,)) with equal labels (n,): faces are linked when they
    share a corner point (the simulated mesh is a triangle soup with T-junctions, so corners are matched by position,
    to 1 um). Returns arrays of positions into `faces`, largest area first."""
    if not len(faces):
        return []
    corners = np.asarray(surface.mesh.vertices, float)[np.asarray(surface.mesh.faces)[faces]]  # (n, 3, 3)
    key = np.round(corners.reshape(-1, 3) * 1e3).astype(np.int64)
    key = np.concatenate([key, np.repeat(labels, 3)[:, None]], axis=1)
    _, node = np.unique(key, axis=0, return_inverse=True)
    n, m = len(faces), int(node.max()) + 1
    graph = coo_matrix((np.ones(3 * n), (np.repeat(np.arange(n), 3), n + node.ravel())), shape=(n + m, n + m))
    comp = connected_components(graph, directed=False)[1][:n]
    order = np.argsort(comp, kind="stable")
    groups = np.split(order, np.flatnonzero(np.diff(comp[order])) + 1)
    area = surface.areas_mm2[faces]
    return sorted(groups, key=lambda g: -area[g].sum())


def find_regions(surface: PaintSurface, sides: Sides) -> list[np.ndarray]:
    """Sweepable regions: arrays of side indices, largest area first; sides whose spray directions share a bin and
    whose faces share corners form one region."""
    return corner_components(surface, sides.face, np.argmax(-sides.approach @ BINS.T, axis=1))
