"""Cavities of a part: compartments, open tops and pockets, found as connected pockets of the empty space in the
part's bounding box that the part closes in on at least four of the six axis directions (a shelf compartment: five,
a bookcase's: four); each with where it opens. The summary says per cavity how much of its inside is painted and
what keeps the rest bare, so that an unpainted region is named by the compartment it is in."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from .surface import PaintSurface

AXES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
AXIS_NAMES = ("+x", "-x", "+y", "-y", "+z", "-z")
MIN_SIDES = 4          # closed in on this many of the six directions
MIN_ACROSS_MM = 80.0   # a cavity spans at least this much along every axis (less: a groove, a window's depth)


@dataclass(frozen=True)
class Cavities:
    """labels (X, Y, Z): cavity of each voxel (-1: none), voxels voxel_mm wide from origin_mm (3,) (the part
    frame's corner of voxel 0); face (F,): cavity whose inside each PaintSurface face lines (-1: none); openings:
    per cavity, the axis directions it opens toward ("-y"), as text."""

    voxel_mm: float
    origin_mm: np.ndarray
    labels: np.ndarray
    face: np.ndarray
    openings: tuple[str, ...]

    @property
    def count(self) -> int:
        return len(self.openings)

    def of_points(self, points_mm: np.ndarray) -> np.ndarray:
        """(n,) cavity of each point (n, 3) in the part frame (-1: in none)."""
        idx = np.floor((np.asarray(points_mm, float).reshape(-1, 3) - self.origin_mm) / self.voxel_mm).astype(int)
        inside = ((idx >= 0) & (idx < self.labels.shape)).all(axis=1)
        out = np.full(len(idx), -1)
        out[inside] = self.labels[tuple(idx[inside].T)]
        return out

    def near(self, points_mm: np.ndarray) -> np.ndarray:
        """(n,) cavity of each point (n, 3) or, for a point on its wall (a deposition point, a patch's centre),
        of the voxel next to it that lies in one (-1: none)."""
        points = np.asarray(points_mm, float).reshape(-1, 3)
        out = self.of_points(points)
        for step in np.array([[i, j, k] for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1) if i or j or k]):
            todo = out < 0
            if not todo.any():
                break
            out[todo] = self.of_points(points[todo] + step * self.voxel_mm)
        return out


def find_cavities(surface: PaintSurface, voxel_mm: float | None = None) -> Cavities:
    """The part's cavities on a grid of voxel_mm (default: the longest extent / 100, at least 8 mm, so that a board
    a hundredth of the part thick still parts two compartments). A voxel is
    empty where its centre is outside the solid (for closed meshes: most of its six rays leave the part through
    a face's front; open shells have no inside) and closed in where at least MIN_SIDES of its rays hit the part."""
    lo, hi = surface.mesh.bounds
    voxel = float(voxel_mm or max(8.0, float((hi - lo).max()) / 100))
    shape = np.maximum(np.ceil((hi - lo) / voxel).astype(int), 1)
    grid = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), axis=-1).reshape(-1, 3)
    centres = lo + (grid + 0.5) * voxel
    hits = np.zeros(len(centres), int)
    leaving = np.zeros(len(centres), int)
    escapes = np.zeros((len(centres), 6), bool)
    for k, d in enumerate(AXES):
        face = surface.first_hit(centres, np.broadcast_to(d, centres.shape))
        hit = face >= 0
        hits += hit
        leaving[hit] += surface.normals[face[hit]] @ d > 0
        escapes[:, k] = ~hit
    solid = (leaving >= 4) if not surface.two_sided else np.zeros(len(centres), bool)
    closed = (hits >= MIN_SIDES) & ~solid
    labels, n = ndimage.label(closed.reshape(shape))
    labels -= 1
    keep, openings = [], []
    for c, box in enumerate(ndimage.find_objects(labels + 1)):
        if box is None or min(s.stop - s.start for s in box) * voxel < MIN_ACROSS_MM:
            continue
        mine = (labels == c).reshape(-1)
        share = escapes[mine].mean(axis=0)
        opening = [AXIS_NAMES[k] for k in range(6) if share[k] >= 0.5] or [AXIS_NAMES[int(share.argmax())]]
        keep.append(c)
        openings.append(", ".join(opening))
    renumber = np.full(n + 1, -1)
    renumber[np.array(keep, int)] = np.arange(len(keep))
    labels = renumber[labels]          # -1 stays -1 (renumber[-1])
    cavities = Cavities(voxel, np.asarray(lo, float), labels, np.full(surface.n_faces, -1), tuple(openings))
    face = cavities.face
    for side in ([1.0, -1.0] if surface.two_sided else [1.0]):
        probe = cavities.of_points(surface.centroids_mm + side * 0.6 * voxel * surface.normals)
        face = np.where(face < 0, probe, face)
    return replace(cavities, face=face)


def cavity_account(cavities: Cavities, surface: PaintSurface, uncovered_faces: np.ndarray,
                   unreachable_mm: np.ndarray, unreachable_why: list[str], patches_left: list[dict]) -> list[dict]:
    """Per cavity: where it is, its opening, the area of its inside (the paintable part and what the cell cannot
    paint), the share of the paintable inside painted, and why the rest is bare: the unreachable poses in it by
    reason, the repair's reasons for the patches left in it. unreachable_mm (U, 3), unreachable_why (U,): the
    unreachable poses' deposition points (part frame) and reasons; patches_left: the repair log's rows (each
    gets its "cavity", or None)."""
    bare = np.zeros(surface.n_faces, bool)
    bare[np.asarray(uncovered_faces, int)] = True
    pose_cavity = cavities.near(unreachable_mm) if len(unreachable_mm) else np.zeros(0, int)
    for row in patches_left:
        c = int(cavities.near(np.asarray(row["centre_mm"], float))[0])
        row["cavity"] = c if c >= 0 else None
    out, area = [], surface.areas_mm2
    for c in range(cavities.count):
        faces = cavities.face == c
        paintable, seen = faces & surface.exterior, faces & surface.visible_faces
        idx = np.argwhere(cavities.labels == c)
        lo = cavities.origin_mm + idx.min(axis=0) * cavities.voxel_mm
        hi = cavities.origin_mm + (idx.max(axis=0) + 1) * cavities.voxel_mm
        why: dict[str, int] = {}
        for reason in (r for r, k in zip(unreachable_why, pose_cavity) if k == c):
            why[reason] = why.get(reason, 0) + 1
        reasons = [f"{n} unreachable pose(s): {r}" for r, n in sorted(why.items(), key=lambda x: -x[1])]
        reasons += sorted({f"patch of {row['area_mm2']:.0f} mm^2: {row['reason']}" for row in patches_left
                           if row.get("cavity") == c})
        cannot = float(area[seen & ~surface.exterior].sum())
        if cannot > 0:
            reasons.append(f"{cannot:.0f} mm^2 outside what the cell can paint (faces looking down)")
        painted = float(area[paintable & ~bare].sum() / area[paintable].sum()) if paintable.any() else 1.0
        out.append({"cavity": c, "centre_mm": [round(float(x), 1) for x in (lo + hi) / 2],
                    "size_mm": [round(float(x), 1) for x in hi - lo], "opens_toward": cavities.openings[c],
                    "inside_area_mm2": round(float(area[seen].sum()), 1), "painted": round(painted, 4),
                    "unpainted_mm2": round(float(area[paintable & bare].sum()) + cannot, 1),
                    "why": reasons if painted < 1.0 or cannot > 0 else []})
    return out
