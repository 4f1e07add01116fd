"""What a part's report shows, kept in the part folder as `report.npz` so `ocmg report` can redraw it without
re-planning or re-simulating.

Stored rather than re-simulated from waypoints.csv: re-simulating needs the part file (which may have moved) and takes
as long as the run's simulation, while the displayed mesh, its film and the trajectory compress to a few hundred kB.
The displayed mesh is the simulated one when it has at most MAX_DISPLAY_FACES faces; a larger one is replaced, for
display only, by a coarser subdivision of the input mesh (decimated first when the input itself is too fine), whose
faces take the area-weighted film of the simulated faces nearest to them (the simulation itself is never coarsened).
"""
from __future__ import annotations

import io
from dataclasses import asdict, dataclass, fields

import numpy as np
import trimesh
from scipy.spatial import cKDTree

MAX_DISPLAY_FACES = 45_000
MAX_DISPLAY_POINTS = 20_000
HISTOGRAM_BINS = 40
FORMAT = 2


@dataclass(frozen=True)
class ReportData:
    """The arrays of one part's report (all in the part frame, mm, seconds, um, degrees).

    mesh_vertices_mm (V, 3), mesh_faces (F, 3): displayed mesh (empty for a point cloud; then points_mm (N, 3)).
    thickness_um (F,): film per displayed face (NaN where not simulated); exterior (F,), uncovered (F,) bool.
    histogram_edges_um (B + 1,), histogram_area_mm2 (B,): film over the paintable exterior of the simulated mesh.
    time_s (n,), positions_mm (n, 3), path_id (n,), spray (n,), presentation (n,), speed_mm_s (n,), joints_deg (n, 6):
        the timed trajectory (positions in the part frame of each sample's presentation).
    path_presentation (P,), path_poses (P,), path_length_mm (P,): per planned (simplified) path (presentation -1:
        never painted).
    unreachable_positions_mm (U, 3), unreachable_path (U,), unreachable_index (U,), unreachable_reason (U,) str.
    joint_limits_deg (6, 2), paint_speed_mm_s (), presentation_labels (K,) str: from the cell (what each
        presentation is: the turntable's angle, the tilt, the lift, the station).
    """

    mesh_vertices_mm: np.ndarray
    mesh_faces: np.ndarray
    thickness_um: np.ndarray
    exterior: np.ndarray
    uncovered: np.ndarray
    points_mm: np.ndarray
    histogram_edges_um: np.ndarray
    histogram_area_mm2: np.ndarray
    time_s: np.ndarray
    positions_mm: np.ndarray
    path_id: np.ndarray
    spray: np.ndarray
    presentation: np.ndarray
    speed_mm_s: np.ndarray
    joints_deg: np.ndarray
    path_presentation: np.ndarray
    path_poses: np.ndarray
    path_length_mm: np.ndarray
    unreachable_positions_mm: np.ndarray
    unreachable_path: np.ndarray
    unreachable_index: np.ndarray
    unreachable_reason: np.ndarray
    joint_limits_deg: np.ndarray
    paint_speed_mm_s: np.ndarray
    presentation_labels: np.ndarray

    @property
    def simulated(self) -> bool:
        return bool(len(self.thickness_um)) and bool(np.isfinite(self.thickness_um).any())

    def to_bytes(self) -> bytes:
        buffer = io.BytesIO()
        np.savez_compressed(buffer, format=np.array(FORMAT), **asdict(self))
        return buffer.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes, source: str = "report.npz") -> "ReportData":
        """Read a report.npz; ValueError naming the file when it is not one (no pickles are ever loaded)."""
        try:
            with np.load(io.BytesIO(data), allow_pickle=False) as z:
                if int(z["format"]) != FORMAT:
                    raise ValueError(f"format {int(z['format'])}, this ocmg reads {FORMAT}")
                return cls(**{f.name: z[f.name] for f in fields(cls)})
        except (OSError, KeyError, ValueError) as err:
            raise ValueError(f"{source}: not a report data file of this ocmg version ({err})") from err


def report_data(part, paths, reached, trajectory, coverage, cell) -> ReportData:
    """Collect the report's arrays from one run's values: the ingested Part, the simplified Paths, the Reach, the
    Trajectory, the Coverage (None when not simulated) and the CellConfig."""
    f4 = np.float32
    if coverage is not None:
        vertices, faces, thickness, exterior, uncovered = display_mesh(part.mesh, coverage)
        ext = coverage.exterior
        top = max(float(np.percentile(coverage.thickness_um[ext], 99.5)), 1e-9)
        edges = np.linspace(0.0, top * 1.0001, HISTOGRAM_BINS + 1)
        area, _ = np.histogram(np.minimum(coverage.thickness_um[ext], edges[-1] * 0.99999), edges,
                               weights=coverage.face_areas_mm2[ext])
    else:
        edges, area = np.zeros(0), np.zeros(0)
        if part.mesh is not None:  # one colour: no need to subdivide
            vertices, faces = _coarse_input_mesh(part.mesh, subdivide=False)
        else:
            vertices, faces = np.zeros((0, 3)), np.zeros((0, 3), int)
        thickness = np.full(len(faces), np.nan)
        exterior = uncovered = np.zeros(len(faces), bool)
    points = np.zeros((0, 3))
    if part.mesh is None and part.points_mm is not None:
        step = max(1, -(-len(part.points_mm) // MAX_DISPLAY_POINTS))
        points = np.asarray(part.points_mm)[::step]
    starts = paths.starts
    un = sorted(reached.unreachable)
    pres = cell.presentation
    return ReportData(
        mesh_vertices_mm=np.asarray(vertices, f4), mesh_faces=np.asarray(faces, np.int32),
        thickness_um=np.asarray(thickness, f4), exterior=np.asarray(exterior, bool),
        uncovered=np.asarray(uncovered, bool), points_mm=np.asarray(points, f4),
        histogram_edges_um=np.asarray(edges, f4), histogram_area_mm2=np.asarray(area, f4),
        time_s=np.asarray(trajectory.time_s, float), positions_mm=np.asarray(trajectory.positions_mm, f4),
        path_id=np.asarray(trajectory.path_id, np.int32), spray=np.asarray(trajectory.spray, bool),
        presentation=np.asarray(trajectory.presentation, np.int32),
        speed_mm_s=np.asarray(trajectory.speed_mm_s, f4), joints_deg=np.asarray(trajectory.joints_deg, f4),
        path_presentation=_path_presentation(trajectory, paths.n_paths),
        path_poses=np.diff(starts).astype(np.int32), path_length_mm=np.asarray(paths.lengths_mm(), f4),
        unreachable_positions_mm=np.asarray([paths.positions_mm[starts[p] + i] for p, i, _ in un], f4).reshape(-1, 3),
        unreachable_path=np.asarray([p for p, _, _ in un], np.int32),
        unreachable_index=np.asarray([i for _, i, _ in un], np.int32),
        unreachable_reason=np.asarray([str(r) for _, _, r in un], dtype=str),
        joint_limits_deg=np.asarray(cell.robot.limits_deg, f4),
        paint_speed_mm_s=np.asarray(cell.motion.paint_speed_mm_s, f4),
        presentation_labels=np.array([pres.label(k) for k in range(pres.count)], dtype=str))


def _path_presentation(trajectory, n_paths: int) -> np.ndarray:
    """(P,) presentation in which each path is painted (that of its first painting sample; -1: never painted)."""
    out = np.full(n_paths, -1, np.int32)
    painting = np.flatnonzero(trajectory.spray & (trajectory.path_id >= 0))
    paths, first = np.unique(trajectory.path_id[painting], return_index=True)
    out[paths] = trajectory.presentation[painting[first]]
    return out


def display_mesh(input_mesh: trimesh.Trimesh | None, coverage) -> tuple[np.ndarray, ...]:
    """(vertices (V, 3), faces (F, 3), thickness (F,), exterior (F,), uncovered (F,)) of the mesh to draw.

    The simulated mesh itself (vertices merged) when small enough; else a coarser mesh whose faces average the
    simulated faces nearest to them (nearest in position and normal, so the two sides of a thin sheet stay apart)."""
    sim_vertices, sim_faces = np.asarray(coverage.vertices_mm), np.asarray(coverage.faces)
    uncovered = np.zeros(len(sim_faces), bool)
    uncovered[coverage.uncovered_faces] = True
    if len(sim_faces) <= MAX_DISPLAY_FACES or input_mesh is None:
        vertices, faces = _welded(sim_vertices, sim_faces)
        return vertices, faces, coverage.thickness_um, coverage.exterior, uncovered
    vertices, faces = _coarse_input_mesh(input_mesh)
    tri_sim, tri = sim_vertices[sim_faces], vertices[faces]
    normal_weight_mm = 0.2 * float(np.linalg.norm(np.ptp(vertices, axis=0)))

    def key(triangles):
        normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        return np.hstack([triangles.mean(axis=1), normal_weight_mm * normals])

    sim_key, key_display = key(tri_sim), key(tri)
    owner = cKDTree(key_display).query(sim_key)[1]  # display face nearest each simulated face
    w = np.asarray(coverage.face_areas_mm2, float)
    total = np.bincount(owner, weights=w, minlength=len(faces))

    def mean(values):
        s = np.bincount(owner, weights=w * values, minlength=len(faces))
        return np.divide(s, total, out=np.zeros(len(faces)), where=total > 0)

    thickness, exterior, unc = mean(coverage.thickness_um), mean(coverage.exterior), mean(uncovered)
    empty = total == 0  # display faces no simulated face chose: take their nearest simulated face
    if empty.any():
        nearest = cKDTree(sim_key).query(key_display[empty])[1]
        thickness[empty] = coverage.thickness_um[nearest]
        exterior[empty], unc[empty] = coverage.exterior[nearest], uncovered[nearest]
    return vertices, faces, thickness, exterior > 0.5, unc > 0.5


def _welded(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A triangle soup with its coincident vertices merged (a third of the vertices to store)."""
    unique, inverse = np.unique(np.asarray(vertices, np.float32), axis=0, return_inverse=True)
    return unique, inverse.reshape(-1)[faces]


def _coarse_input_mesh(mesh: trimesh.Trimesh, subdivide: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The input mesh with at most MAX_DISPLAY_FACES faces: decimated when finer than that, then (subdivide=True)
    subdivided by longest-edge bisection as finely as the budget allows, so that the film's variation across large
    faces still shows."""
    from ..simulate import subdivide_triangles

    vertices, faces = np.asarray(mesh.vertices, float), np.asarray(mesh.faces)
    if len(faces) > MAX_DISPLAY_FACES // 2:
        import open3d as o3d

        o3d_mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(vertices), o3d.utility.Vector3iVector(faces))
        o3d_mesh = o3d_mesh.simplify_quadric_decimation(MAX_DISPLAY_FACES // 2)
        vertices, faces = np.asarray(o3d_mesh.vertices), np.asarray(o3d_mesh.triangles)
    triangles = vertices[faces]
    edge_mm = float(np.linalg.norm(np.ptp(vertices, axis=0))) / 8
    while subdivide:  # halve the edge while the result stays within budget
        try:
            finer, _ = subdivide_triangles(triangles, edge_mm / 2, MAX_DISPLAY_FACES)
        except ValueError:
            break
        triangles, edge_mm = finer, edge_mm / 2
        if edge_mm < 1.0:
            break
    return _welded(triangles.reshape(-1, 3), np.arange(3 * len(triangles)).reshape(-1, 3))


def reachability_text(summary: dict) -> str:
    """What the part's summary says of reach, in a few words: 'all poses reachable', else the unreachable poses,
    the path length lost between reached poses and the reached pieces no clear air move leads to."""
    if summary.get("reachable"):
        return "all poses reachable"
    out = []
    if summary.get("unreachable_poses"):
        out.append(f"{summary['unreachable_poses']} unreachable poses")
    if summary.get("unreached_length_mm"):
        out.append(f"{summary['unreached_length_mm'] / 1000:.2f} m of path not reached")
    if summary.get("unpainted_pieces"):
        out.append(f"{len(summary['unpainted_pieces'])} reached pieces left unpainted (no clear air move)")
    return ", ".join(out) or "not reachable"
