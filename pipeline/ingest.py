"""The `ingest` stage: a part file -> Part (mesh in millimetres, repaired, with a log of every decision).

Meshes: OBJ, STL (ASCII or binary), PLY, OFF, GLB/GLTF. Scanned point clouds: PLY without faces, PCD, XYZ.
Units: an explicit choice wins, then what the file declares, then an inference from the bounding box.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from .fileformats import FormatProblem, check_ply, read_pcd

MM_PER_UNIT = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "inch": 25.4}
MESH_SUFFIXES = {".obj", ".stl", ".ply", ".off", ".glb", ".gltf"}
CLOUD_SUFFIXES = {".pcd", ".xyz"}
PART_SUFFIXES = MESH_SUFFIXES | CLOUD_SUFFIXES

# Words a file may use to declare its unit, in a comment or header line.
_UNIT_WORDS = {
    "mm": "mm", "millimeter": "mm", "millimeters": "mm", "millimetre": "mm", "millimetres": "mm",
    "cm": "cm", "centimeter": "cm", "centimeters": "cm",
    "m": "m", "meter": "m", "meters": "m", "metre": "m", "metres": "m",
    "in": "inch", "inch": "inch", "inches": "inch",
}
_UNIT_DECLARATION = re.compile(rb"^\s*(?:#|comment|solid)?[^\n]*?\bunits?\s*[:=]?\s*([a-z]+)\b", re.I | re.M)


class IngestError(ValueError):
    """A part file that cannot be used; the message names the file and the problem."""

    def __init__(self, path, problem: str):
        super().__init__(f"{path}: {problem}")
        self.path = str(path)
        self.problem = problem


@dataclass(frozen=True)
class IngestConfig:
    """units: force the file's unit (mm, cm, m, inch); None to read or infer it.
    typical_size_mm: the size range of painting-cell parts used to infer units from the bounding box.
    max_faces / max_file_mb: larger inputs are refused rather than stalling a batch.
    min_cloud_points / min_extent_mm: smaller scans and parts are refused rather than planned (a scan of three
    points is a broken file, not a part); so are coordinates beyond max_coordinate_mm (10 km) from the origin."""

    units: str | None = None
    typical_size_mm: tuple[float, float] = (100.0, 3000.0)
    max_faces: int = 2_000_000
    max_file_mb: float = 512.0
    min_cloud_points: int = 500
    min_extent_mm: float = 10.0
    max_coordinate_mm: float = 1e7


@dataclass(frozen=True)
class Part:
    """A part ready for planning, in millimetres, in the file's own frame.

    name:      identifier safe for file names and program identifiers.
    source:    the file it came from.
    mesh:      triangle mesh in mm, or None for a scanned point cloud.
    points_mm: (n, 3) scanned points when there is no mesh, else None.
    units:     unit the file was read in ("mm", "cm", "m", "inch").
    units_reason: why that unit was chosen (flag, file header, or bounding-box inference).
    log:       what ingest repaired or decided, one line each.
    """

    name: str
    source: str
    mesh: trimesh.Trimesh | None
    points_mm: np.ndarray | None
    units: str
    units_reason: str
    log: tuple[str, ...] = field(default_factory=tuple)

    @property
    def extents_mm(self) -> np.ndarray:
        pts = self.mesh.vertices if self.mesh is not None else self.points_mm
        return np.ptp(np.asarray(pts), axis=0)


def safe_name(text: str, max_len: int = 48) -> str:
    """A name usable as a file name and as a robot program identifier: [A-Za-z0-9_], starts with a letter."""
    name = re.sub(r"[^A-Za-z0-9_]+", "_", text).strip("_")
    if not name or not name[0].isalpha():
        name = "part_" + name
    return name[:max_len].rstrip("_")


def find_part_files(inputs) -> list[Path]:
    """Expand files and folders (recursively) into the sorted list of part files they hold."""
    files: list[Path] = []
    for item in map(Path, inputs):
        if item.is_dir():
            files.extend(sorted(p for p in item.rglob("*") if p.is_file() and p.suffix.lower() in PART_SUFFIXES))
        else:
            files.append(item)
    return files


def declared_units(path: Path, head: bytes) -> str | None:
    """The unit a file states for itself: glTF is metres by specification; text formats may say so in a comment."""
    if path.suffix.lower() in {".glb", ".gltf"}:
        return "m"
    for match in _UNIT_DECLARATION.finditer(head):
        unit = _UNIT_WORDS.get(match.group(1).decode("ascii", "ignore").lower())
        if unit:
            return unit
    return None


def infer_units(max_extent: float, typical_size_mm=(100.0, 3000.0)) -> tuple[str, str]:
    """Pick the unit that makes the largest extent a typical painting-cell part size; mm, m, inch, cm in that
    order of preference when several fit, else the one that comes closest."""
    lo, hi = typical_size_mm
    readings = {u: max_extent * k for u, k in MM_PER_UNIT.items()}
    for unit in ("mm", "m", "inch", "cm"):
        if lo <= readings[unit] <= hi:
            break
    else:
        unit = min(readings, key=lambda u: abs(np.log(readings[u] / np.sqrt(lo * hi))))
    others = ", ".join(f"{u}: {v:.0f} mm" for u, v in readings.items() if u != unit)
    fits = "within" if lo <= readings[unit] <= hi else "closest to"
    reason = (f"inferred from the bounding box: largest extent {max_extent:.4g} file units reads as "
              f"{readings[unit]:.0f} mm in {unit}, {fits} the typical part size {lo:.0f}-{hi:.0f} mm "
              f"(other readings {others}); pass --units to override")
    return unit, reason


def _load_geometry(path: Path):
    """-> (mesh or None, points or None, log lines) in file units."""
    suffix = path.suffix.lower()
    if suffix == ".xyz":
        try:
            data = np.loadtxt(path, ndmin=2, comments="#", delimiter=None, usecols=(0, 1, 2))
        except Exception as err:
            raise IngestError(path, f"unreadable XYZ point cloud ({err})") from None
        return None, data, []
    if suffix == ".pcd":
        return _load_pcd(path)
    ply_counts = _checked(path, check_ply) if suffix == ".ply" else {}
    file_type = "stl" if suffix == ".stl" else suffix[1:]
    try:
        with open(path, "rb") as fh:
            loaded = trimesh.load(fh, file_type=file_type, process=False, force=None)
    except Exception as err:
        raise IngestError(path, f"unreadable {suffix[1:].upper()} file ({type(err).__name__}: {err})") from None
    log = []
    if "vertex" in ply_counts and isinstance(loaded, (trimesh.Trimesh, trimesh.PointCloud)) \
            and len(loaded.vertices) != ply_counts["vertex"]:
        raise IngestError(path, f"the header promises {ply_counts['vertex']} vertices, {len(loaded.vertices)} "
                                "were read")
    if isinstance(loaded, trimesh.Scene):
        meshes = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh) and len(g.faces)]
        clouds = [g for g in loaded.dump() if isinstance(g, trimesh.PointCloud)]
        if meshes:
            if len(meshes) > 1:
                log.append(f"concatenated {len(meshes)} bodies into one part")
            return trimesh.util.concatenate(meshes), None, log
        if clouds:
            return None, np.concatenate([np.asarray(c.vertices) for c in clouds]), log
        raise IngestError(path, "no readable geometry in the file")
    if isinstance(loaded, trimesh.PointCloud):
        if suffix != ".ply":
            raise IngestError(path, "the mesh has no faces (only PLY, PCD and XYZ files are read as point clouds)")
        return None, np.asarray(loaded.vertices, float), log
    if isinstance(loaded, trimesh.Trimesh):
        if len(loaded.faces) == 0:
            if len(loaded.vertices) and suffix == ".ply":
                return None, np.asarray(loaded.vertices, float), ["PLY without faces: read as a scanned point cloud"]
            raise IngestError(path, "the mesh has no faces")
        return loaded, None, log
    raise IngestError(path, f"unsupported content ({type(loaded).__name__})")


def _checked(path: Path, check):
    """check(file bytes), a FormatProblem turned into an IngestError naming the file."""
    try:
        return check(path.read_bytes())
    except FormatProblem as err:
        raise IngestError(path, str(err)) from None


def _load_pcd(path: Path):
    """PCD -> (None, points, log): its header checked against its data; points PCD marks as missing (NaN) dropped."""
    points, promised = _checked(path, read_pcd)
    if points is None:  # binary_compressed: checked, then decompressed by open3d
        from .sample import _open3d

        cloud = _open3d().io.read_point_cloud(str(path), format="pcd", remove_nan_points=False,
                                              remove_infinite_points=False)
        points = np.asarray(cloud.points, float)
        if len(points) != promised:
            raise IngestError(path, f"the PCD header promises {promised} points, {len(points)} were read")
    missing = ~np.isfinite(points).all(axis=1)
    log = []
    if missing.any():
        points = points[~missing]
        log.append(f"dropped {int(missing.sum())} points marked missing (NaN) in the PCD")
    return None, points, log


def _check_cloud(path: Path, points_mm: np.ndarray, config: IngestConfig) -> None:
    """A scan must have enough points spread over a surface: not a handful, not a line."""
    if len(points_mm) < config.min_cloud_points:
        raise IngestError(path, f"a scan of {len(points_mm)} points, fewer than the {config.min_cloud_points} "
                                "needed to plan a part")
    sample = points_mm[:: max(1, len(points_mm) // 20000)]
    spread = np.linalg.svd(sample - sample.mean(axis=0), compute_uv=False)
    if spread[1] <= 1e-3 * spread[0]:
        raise IngestError(path, "the scan's points lie on a line, not on a surface")


def _repair(mesh: trimesh.Trimesh, log: list[str]) -> trimesh.Trimesh:
    """Merge vertices, drop degenerate and duplicate faces, make winding consistent; log what changed."""
    n_v, n_f = len(mesh.vertices), len(mesh.faces)
    mesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    mesh.merge_vertices()
    if len(mesh.vertices) < n_v:
        log.append(f"merged {n_v - len(mesh.vertices)} duplicate vertices")
    keep = mesh.nondegenerate_faces() & mesh.unique_faces()
    if not keep.all():
        mesh.update_faces(keep)
        log.append(f"dropped {int((~keep).sum())} degenerate or duplicate faces")
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        return mesh
    before = mesh.faces.copy()
    trimesh.repair.fix_normals(mesh, multibody=True)
    flipped = int((mesh.faces != before).any(axis=1).sum())
    if flipped:
        log.append(f"re-oriented {flipped} faces so normals are consistent and point outwards")
    bodies = mesh.body_count
    if bodies > 1:
        log.append(f"{bodies} separate bodies kept together as one part")
    if not mesh.is_watertight:
        log.append("mesh is open (not watertight): painted as a surface, coverage counts both visible sides")
    if n_f != len(mesh.faces):
        log.append(f"{n_f} -> {len(mesh.faces)} faces after repair")
    return mesh


def ingest(path, config: IngestConfig = IngestConfig()) -> Part:
    """Read one part file into a Part in millimetres, or raise IngestError with one clear message."""
    path = Path(path)
    if not path.is_file():
        raise IngestError(path, "no such file")
    size = path.stat().st_size
    if size == 0:
        raise IngestError(path, "the file is empty")
    if size > config.max_file_mb * 2**20:
        raise IngestError(path, f"file is {size / 2**20:.0f} MiB, over the {config.max_file_mb:.0f} MiB limit")
    if path.suffix.lower() not in PART_SUFFIXES:
        raise IngestError(path, f"unsupported file type {path.suffix!r} (supported: "
                                f"{', '.join(sorted(PART_SUFFIXES))})")
    with open(path, "rb") as fh:
        head = fh.read(4096)
    mesh, points, log = _load_geometry(path)
    if mesh is not None and len(mesh.faces) > config.max_faces:
        raise IngestError(path, f"{len(mesh.faces)} faces, over the limit of {config.max_faces}")
    coords = np.asarray(mesh.vertices if mesh is not None else points, float)
    if coords.size == 0:
        raise IngestError(path, "the file holds no vertices")
    if mesh is not None and (mesh.faces.min() < 0 or mesh.faces.max() >= len(coords)):
        raise IngestError(path, f"face indices outside the {len(coords)} vertices")
    if not np.isfinite(coords).all():
        raise IngestError(path, f"{int((~np.isfinite(coords)).any(axis=1).sum())} vertices have NaN or infinite "
                                "coordinates")
    extents = np.ptp(coords, axis=0)
    if extents.max() <= 0:
        raise IngestError(path, "zero extent: all vertices coincide")

    if config.units:
        if config.units not in MM_PER_UNIT:
            raise IngestError(path, f"unknown unit {config.units!r} (use one of {', '.join(MM_PER_UNIT)})")
        units, reason = config.units, "given with --units"
    elif (stated := declared_units(path, head)) is not None:
        units, reason = stated, "declared by the file"
    else:
        units, reason = infer_units(float(extents.max()), config.typical_size_mm)
    log.append(f"units: {units} ({reason})")
    scale = MM_PER_UNIT[units]
    if (far := float(np.abs(coords).max()) * scale) > config.max_coordinate_mm:
        raise IngestError(path, f"coordinates reach {far:.3g} mm from the origin, beyond "
                                f"{config.max_coordinate_mm:.3g} mm: not a part in a painting cell")

    if mesh is not None:
        mesh = _repair(trimesh.Trimesh(coords * scale, mesh.faces, process=False), log)
        if len(mesh.faces) == 0:
            raise IngestError(path, "no usable faces after dropping degenerate ones")
        if np.ptp(mesh.vertices, axis=0).max() <= 0:
            raise IngestError(path, "zero extent after repair")
        points_mm = None
    else:
        points_mm = coords * scale
        _check_cloud(path, points_mm, config)
        log.append(f"scanned point cloud with {len(points_mm)} points (no mesh)")
    size_mm = float(np.ptp(mesh.vertices if mesh is not None else points_mm, axis=0).max())
    if size_mm < config.min_extent_mm:
        raise IngestError(path, f"the part is {size_mm:.3g} mm across in {units}, smaller than "
                                f"{config.min_extent_mm:g} mm (pass --units if the unit is wrong)")
    return Part(name=safe_name(path.stem), source=str(path), mesh=mesh, points_mm=points_mm,
                units=units, units_reason=reason, log=tuple(log))
