"""Ray and segment queries on a triangle mesh with embree (embreex): the paint simulation's visibility, the robot
body's and the air moves' crossings of the part all ask the same two questions through MeshRays."""
from __future__ import annotations

import functools
import importlib

import numpy as np


class MeshRays:
    """Segment occlusion and first-hit queries on a triangle mesh, in float32 around the mesh centre.

    embreex is required: without it ray casting falls back to pure Python, thousands of times slower.
    (trimesh's RayMeshIntersector wraps the same scene, but offers no ray length limit, which is the query needed here,
    and its conversions cost more than the ray casting itself.)
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        try:
            scene_module = importlib.import_module("embreex.rtcore_scene")
            mesh_module = importlib.import_module("embreex.mesh_construction")
        except ImportError as err:
            raise RuntimeError(
                "ray casting needs the embree ray tracer: install the Python package embreex "
                f"(pip install embreex); it could not be imported ({err})"
            ) from err
        vertices = np.asarray(vertices, float)
        self.offset = (vertices.min(axis=0) + vertices.max(axis=0)) / 2
        self.scene = scene_module.EmbreeScene()
        mesh_module.TriangleMesh(scene=self.scene, vertices=(vertices - self.offset).astype(np.float32),
                                 indices=np.ascontiguousarray(faces, dtype=np.int32))

    def clear(self, origins: np.ndarray, directions: np.ndarray, lengths: np.ndarray) -> np.ndarray:
        """(n,) bool: no triangle crosses the segment origins (n, 3) + [0, lengths (n,)] * unit directions (n, 3)."""
        if not len(origins):
            return np.ones(0, bool)
        return self.scene.run((origins - self.offset).astype(np.float32), directions.astype(np.float32),
                              dists=lengths.astype(np.float32), query="OCCLUDED") == -1

    def first(self, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """(n,) index of the first triangle each ray origins (n, 3) + t unit directions (n, 3), t > 0, hits (-1:
        none)."""
        return self.scene.run((origins - self.offset).astype(np.float32), directions.astype(np.float32),
                              query="INTERSECT")


@functools.lru_cache(maxsize=4)
def mesh_rays(mesh) -> MeshRays:
    """The MeshRays of a trimesh mesh, built once per mesh (a mesh changed in place hashes anew)."""
    return MeshRays(mesh.vertices, mesh.faces)
