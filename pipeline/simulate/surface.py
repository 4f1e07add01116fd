"""The painted surface: the part mesh subdivided to small faces, with its visibility (embree) queries, and the rule
of which faces are paintable (visible from outside)."""
from __future__ import annotations

import functools
import math

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from ..rays import MeshRays
from .config import SimConfig

CONTACT_MM = 2.0   # faces looking down this close to a standing part's lowest point rest on its support


def subdivide_triangles(triangles: np.ndarray, max_edge_mm: float,
                        max_faces: int = 2_000_000) -> tuple[np.ndarray, np.ndarray]:
    """Split triangles (T, 3, 3) at the midpoint of their longest edge until no edge is longer than max_edge_mm.

    Returns (triangles (T', 3, 3), source (T',) index of the input triangle each piece came from); winding is kept.
    Longest-edge bisection keeps the pieces of a long sliver few and well shaped (a 4-way split would keep them
    slivers and multiply them); neighbours are split independently, which leaves T-junctions but no gaps.
    Raises ValueError, before memory runs out, when the result would exceed max_faces.
    """
    tri = np.asarray(triangles, float)
    source = np.arange(len(tri))
    done_tri, done_src, n_done = [], [], 0
    while True:
        edges = np.linalg.norm(tri[:, [1, 2, 0]] - tri, axis=2)  # edge k runs from corner k to corner k+1
        if not np.isfinite(edges).all():
            raise ValueError("the mesh has non-finite vertex coordinates")
        longest = edges.argmax(axis=1)
        split = edges[np.arange(len(tri)), longest] > max_edge_mm
        done_tri.append(tri[~split])
        done_src.append(source[~split])
        n_done += int((~split).sum())
        tri, source, longest = tri[split], source[split], longest[split]
        if not len(tri):
            break
        if n_done + 2 * len(tri) > max_faces:
            area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1) / 2
            longest_mm = edges[split].max(axis=1)  # pieces still to come: by length (slivers) or by area
            estimate = n_done + np.maximum(2 * longest_mm / max_edge_mm, 5 * area / max_edge_mm ** 2).sum()
            raise ValueError(
                f"subdividing the mesh to {max_edge_mm:g} mm edges gives about {estimate:,.0f} faces, over the "
                f"limit of {max_faces:,}; simulate with a larger max_edge_mm (about "
                f"{max_edge_mm * estimate / max_faces:.0f}) or a coarser mesh")
        rows = np.arange(len(tri))
        a, b, c = tri[rows, longest], tri[rows, (longest + 1) % 3], tri[rows, (longest + 2) % 3]
        mid = (a + b) / 2
        tri = np.concatenate([np.stack([a, mid, c], axis=1), np.stack([mid, b, c], axis=1)])
        source = np.concatenate([source, source])
    return np.concatenate(done_tri), np.concatenate(done_src)


class PaintSurface:
    """The surface the simulator paints: the part mesh subdivided to `max_edge_mm`, with what every step needs.

    mesh:        subdivided trimesh (mm), a triangle soup (3 vertices of its own per face); thickness arrays are per
                 face of this mesh.
    source_face: (F,) index of the input mesh face each face came from.
    centroids_mm (F, 3), normals (F, 3) unit, areas_mm2 (F,).
    two_sided:   whether paint reaches both sides of a face.
    exterior:    (F,) bool, faces visible from outside the part (see `paintable_exterior`).
    """

    def __init__(self, mesh: trimesh.Trimesh, config: SimConfig):
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            raise ValueError("simulation needs a triangle mesh with at least one face")
        triangles, index = subdivide_triangles(np.asarray(mesh.vertices, float)[np.asarray(mesh.faces)],
                                               config.max_edge_mm, config.max_faces)
        keep = trimesh.triangles.area(triangles) > 0  # degenerate faces have no normal and no area
        triangles, index = triangles[keep], index[keep]
        vertices = triangles.reshape(-1, 3)
        faces = np.arange(len(vertices)).reshape(-1, 3)
        centroids = triangles.mean(axis=1)
        # Patches: the pieces of one input face within one cube of 1.5 edge sizes. Their faces are coplanar, so a
        # pose's whole patch is culled at once when the nozzle is behind the plane or the patch clearly off the cone.
        cell = np.floor(centroids / (1.5 * config.max_edge_mm)).astype(np.int64)
        cell -= cell.min(axis=0)
        dims = cell.max(axis=0) + 1
        key = ((index * dims[0] + cell[:, 0]) * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]
        _, patch = np.unique(key, return_inverse=True)
        order = np.argsort(patch, kind="stable")
        patch = patch[order]
        self.mesh = trimesh.Trimesh(vertices, faces[order], process=False)
        self.source_face = index[order]
        self.centroids_mm = centroids[order]
        self.normals = np.asarray(self.mesh.face_normals, float)
        self.areas_mm2 = np.asarray(self.mesh.area_faces, float)
        self.plane_offsets_mm = np.einsum("ij,ij->i", self.centroids_mm, self.normals)
        self.patch_count = np.bincount(patch)
        self.patch_start = np.cumsum(self.patch_count) - self.patch_count
        self.patch_centres_mm = np.add.reduceat(self.centroids_mm, self.patch_start) / self.patch_count[:, None]
        self.patch_radii_mm = np.maximum.reduceat(
            np.linalg.norm(self.centroids_mm - self.patch_centres_mm[patch], axis=1), self.patch_start)
        # One k-d tree per class of patch radius, so that a range query is grown by its class's largest radius,
        # not the mesh's (a CAD mesh of tiny facets with a few large ones would otherwise query far too wide).
        largest = float(self.patch_radii_mm.max())
        size = np.searchsorted(largest * np.array([1 / 64, 1 / 16, 1 / 4]), self.patch_radii_mm)
        self.patch_trees = [(ids, cKDTree(self.patch_centres_mm[ids]), float(self.patch_radii_mm[ids].max()))
                            for ids in (np.flatnonzero(size == k) for k in range(4)) if len(ids)]
        if config.two_sided is None:  # closed solids are painted from outside only; open shells on both sides
            merged = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
            merged.merge_vertices()
            self.two_sided = not merged.is_watertight
        else:
            self.two_sided = bool(config.two_sided)
        self._occlusion = MeshRays(vertices, self.mesh.faces)
        self.exterior = paintable_exterior(self, config.exterior_directions, config.floor, config.floor_tilt_deg)
        self._floor, self._directions = config.floor, config.exterior_directions

    @functools.cached_property
    def visible_faces(self) -> np.ndarray:
        """(F,) bool: the whole visible surface, seen from any side, less where a part standing on a floor touches
        it (faces looking down within CONTACT_MM of its lowest point). The exterior the cell can paint is a subset:
        with a floor, nothing is sprayed from below (faces that look down stay unpainted unless the part hangs or a
        positioner tilts it)."""
        if not self._floor:
            return self.exterior
        seen = paintable_exterior(self, self._directions, floor=False)
        lowest = float(self.mesh.vertices[:, 2].min())
        contact = (self.normals[:, 2] < -0.9) & (self.centroids_mm[:, 2] <= lowest + CONTACT_MM)
        return (seen & ~contact) | self.exterior

    @property
    def n_faces(self) -> int:
        return len(self.centroids_mm)

    def first_hit(self, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """(n,) the face each ray from origins (n, 3) along unit directions (n, 3) meets first (-1: none)."""
        return np.asarray(self._occlusion.first(origins, directions), int)

    def visible(self, origins: np.ndarray, directions: np.ndarray, distances: np.ndarray) -> np.ndarray:
        """(n,) bool: the points origins (n, 3) + distances (n,) * unit directions (n, 3), on the surface, are seen
        from the origins: no part of the mesh lies on the way (stopping 0.01 % + 0.01 mm short of the point keeps
        the target face itself out)."""
        return self._occlusion.clear(origins, directions, distances * (1 - 1e-4) - 1e-2)


def _fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) unit vectors spread evenly over the sphere (deterministic)."""
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    r = np.sqrt(1 - z ** 2)
    phi = math.pi * (1 + 5 ** 0.5) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def paintable_exterior(surface: PaintSurface, n_directions: int = 64, floor: bool = False,
                       tilt_deg: float = 0.0) -> np.ndarray:
    """(F,) bool: faces whose centroid can be seen from outside the part's bounding box along at least one of
    `n_directions` evenly spread directions on the face's paintable side(s). Faces inside closed cavities or pressed
    against another body are not paintable. With floor=True the part rests on the plane z = its lowest vertex and no
    ray may arrive from below the horizontal (so a resting part's bottom counts only where it is visible); a
    positioner that leans the part up to tilt_deg lets rays arrive up to that far below the part's horizontal, never
    on the faces it rests on (looking down within CONTACT_MM of its lowest point)."""
    dirs = _fibonacci_sphere(n_directions)
    stride = next(k for k in range(int(n_directions * 0.618), n_directions) if math.gcd(k, n_directions) == 1)
    dirs = dirs[(np.arange(n_directions) * stride) % n_directions]  # consecutive tries point far apart
    reach = 2.0 * float(np.linalg.norm(surface.mesh.extents)) + 1.0
    lowest_z = -math.sin(math.radians(min(abs(tilt_deg), 90.0))) + 1e-6
    resting = (surface.normals[:, 2] < -0.9) & (surface.centroids_mm[:, 2] <= surface.mesh.bounds[0][2] + CONTACT_MM)
    exterior = np.zeros(surface.n_faces, dtype=bool)
    for d in dirs:
        if floor and d[2] <= lowest_z:
            continue
        facing = surface.normals @ d
        usable = (np.abs(facing) > 0.1) if surface.two_sided else (facing > 0.1)
        if floor and d[2] <= 1e-6:
            usable &= ~resting
        f = np.flatnonzero(usable & ~exterior)
        if not len(f):
            continue
        origins = surface.centroids_mm[f] + reach * d
        seen = surface.visible(origins, np.broadcast_to(-d, (len(f), 3)), np.full(len(f), reach))
        exterior[f[seen]] = True
    return exterior
