"""Training targets from a PaintNet sample: normalized point cloud, down-sampled poses and lambda-pose segments.

Follows the MaskPlanner reference sections 1.5-1.11 (vertex-centroid centering, per-dataset scale, 6-D pose
down-sampling without interpolation, stride lam-overlap segments), with results cached as .npz outside the dataset.
"""
from __future__ import annotations

import hashlib
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..normalization import Normalization
from ..sample import mesh_cloud
from ..write import write_atomic
from .paintnet import Sample, check_sample_name, load_mesh, read_split, sample_files

# Bump when the cached content changes meaning (algorithm or layout), so old cache files are never reused.
CACHE_FORMAT = 1


def downsample_poses(poses_nu: np.ndarray, spacing_nu: float = 0.05) -> np.ndarray:
    """(n, 6) poses of one path -> (m, 6) subset: keep the first pose, then every pose whose 6-D distance to the last
    kept pose exceeds spacing_nu (reference 1.9, "traj_sampling_v2"; no interpolation, the last pose is not forced)."""
    poses = np.asarray(poses_nu, float)
    if len(poses) == 0:
        return poses.reshape(0, 6)
    kept = [0]
    last, n, window = 0, len(poses), 64
    while True:
        start = last + 1
        found = None
        while start < n:  # exact search for the next pose farther than spacing, a window at a time
            stop = min(n, start + window)
            far = np.flatnonzero(np.linalg.norm(poses[start:stop] - poses[last], axis=1) > spacing_nu)
            if len(far):
                found = start + int(far[0])
                break
            start = stop
        if found is None:
            break
        kept.append(found)
        last = found
    return poses[kept]


def _groups(path_ids: np.ndarray) -> list[np.ndarray]:
    """Index arrays of consecutive runs of equal path id, in order."""
    ids = np.asarray(path_ids)
    if len(ids) == 0:
        return []
    return np.split(np.arange(len(ids)), np.flatnonzero(np.diff(ids)) + 1)


def drop_short_paths(poses_nu: np.ndarray, path_ids: np.ndarray, lam: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Remove paths with fewer than lam poses and renumber the rest 0..m-1 in order of appearance.

    poses_nu (P, 6), path_ids (P,) grouped -> (P', 6), (P',). make_segments numbers its segments the same way, so pose
    ids and segment ids always agree (the official code keeps the old ids on the poses: reference 1.11's TODO).
    """
    keep = [g for g in _groups(path_ids) if len(g) >= lam]
    if not keep:
        return np.zeros((0, 6)), np.zeros(0, dtype=int)
    ids = np.concatenate([np.full(len(g), i, dtype=int) for i, g in enumerate(keep)])
    return np.asarray(poses_nu, float)[np.concatenate(keep)], ids


def make_segments(poses_nu: np.ndarray, path_ids: np.ndarray, lam: int = 4,
                  overlap: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Cut each path into segments of lam consecutive poses, consecutive segments sharing `overlap` poses.

    poses_nu (P, 6), path_ids (P,) grouped in time order -> segments (S, lam, 6), segment_path_ids (S,).
    A path of L >= lam poses gives segments starting at 0, stride, 2*stride, ... (stride = lam - overlap) while they
    fit; its trailing poses belong to no segment. Paths with L < lam give none and are skipped in the numbering:
    segment_path_ids are 0..m-1 over the kept paths, in order (the numbering of drop_short_paths).
    """
    if not 0 <= overlap < lam:
        raise ValueError(f"overlap must be in [0, lam), got overlap={overlap}, lam={lam}")
    stride = lam - overlap
    poses = np.asarray(poses_nu, float)
    segs, seg_ids = [], []
    kept = 0
    for g in _groups(path_ids):
        if len(g) < lam:
            continue
        starts = np.arange(0, len(g) - lam + 1, stride)
        segs.append(poses[g[0] + starts[:, None] + np.arange(lam)[None, :]])
        seg_ids.append(np.full(len(starts), kept, dtype=int))
        kept += 1
    if not segs:
        return np.zeros((0, lam, 6)), np.zeros(0, dtype=int)
    return np.concatenate(segs), np.concatenate(seg_ids)


def dataset_scale_mm(category_dirs: list[Path]) -> float:
    """Mean over the train-split meshes of all given categories of the max vertex distance from the vertex centroid
    (reference 1.7; the test split never enters)."""
    radii = []
    for cat in category_dirs:
        for name in read_split(Path(cat), "train"):
            v = np.asarray(load_mesh(sample_files(Path(cat), name)[0]).vertices, float)
            radii.append(np.linalg.norm(v - v.mean(axis=0), axis=1).max())
    if not radii:
        raise ValueError(f"no train samples in {[str(c) for c in category_dirs]}: cannot compute the dataset scale")
    return float(np.mean(radii))


@dataclass(frozen=True)
class PreprocessedSample:
    """Network-ready sample in normalized units (n.u.).

    points_nu:        (n_points, 3) float32 surface points.
    poses_nu:         (P, 6) down-sampled GT poses [xyz, 0.25 * approach] of the paths with >= lam poses.
    pose_path_ids:    (P,) path id of each pose, 0..n_paths-1.
    segments:         (S, lam, 6) GT segments.
    segment_path_ids: (S,) path id of each segment, same numbering as pose_path_ids.
    normalization:    maps n.u. back to the sample's millimetres.
    """

    name: str
    points_nu: np.ndarray
    poses_nu: np.ndarray
    pose_path_ids: np.ndarray
    segments: np.ndarray
    segment_path_ids: np.ndarray
    normalization: Normalization

    @property
    def n_paths(self) -> int:
        return int(self.pose_path_ids.max()) + 1 if len(self.pose_path_ids) else 0


def _content_key(sample: Sample, params: dict) -> str:
    """Hash of everything the preprocessed content depends on: the mesh and paths arrays and every parameter."""
    h = hashlib.blake2b(digest_size=16)
    h.update(json.dumps(params, sort_keys=True).encode())
    for arr in (sample.mesh.vertices, sample.mesh.faces, sample.paths.positions_mm, sample.paths.approach,
                sample.paths.path_ids):
        a = np.ascontiguousarray(arr)
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def cache_file(sample: Sample, scale_mm: float, cache_dir: Path, n_points: int = 5120, seed: int = 0,
               spacing_nu: float = 0.05, lam: int = 4, overlap: int = 1) -> Path:
    """Where preprocess_sample caches this sample with these parameters."""
    params = {"format": CACHE_FORMAT, "scale_mm": float(scale_mm), "n_points": int(n_points), "seed": int(seed),
              "spacing_nu": float(spacing_nu), "lam": int(lam), "overlap": int(overlap)}
    return Path(cache_dir) / f"{check_sample_name(sample.name)}-{_content_key(sample, params)}.npz"


def _compute(sample: Sample, scale_mm: float, n_points: int, seed: int, spacing_nu: float, lam: int,
             overlap: int) -> PreprocessedSample:
    cloud = mesh_cloud(sample.mesh, scale_mm, n_points, seed)  # the same cloud prediction samples
    norm, points_nu = cloud.normalization, cloud.points_nu
    per_path = [downsample_poses(norm.poses_to_nu(p, a), spacing_nu) for p, a in sample.paths]
    poses = np.concatenate(per_path) if per_path else np.zeros((0, 6))
    ids = np.concatenate([np.full(len(p), i, dtype=int) for i, p in enumerate(per_path)]) if per_path \
        else np.zeros(0, dtype=int)
    poses, ids = drop_short_paths(poses, ids, lam)
    segments, seg_ids = make_segments(poses, ids, lam, overlap)
    return PreprocessedSample(sample.name, points_nu, poses, ids, segments, seg_ids, norm)


def preprocess_sample(sample: Sample, scale_mm: float, n_points: int = 5120, seed: int = 0, spacing_nu: float = 0.05,
                      lam: int = 4, overlap: int = 1, cache_dir: Path | None = None) -> PreprocessedSample:
    """Sample (mm) -> PreprocessedSample (n.u.), centred on the mesh vertex mean and divided by scale_mm.

    With cache_dir, the result is stored as `<name>-<hash>.npz` there (the hash covers the mesh and paths content and
    every parameter, seed included) and re-read on later calls; keep cache_dir outside the dataset tree.
    """
    args = (scale_mm, n_points, seed, spacing_nu, lam, overlap)
    if cache_dir is None:
        return _compute(sample, *args)
    file = cache_file(sample, scale_mm, cache_dir, n_points, seed, spacing_nu, lam, overlap)
    if file.is_file():
        try:
            with np.load(file, allow_pickle=False) as z:
                return PreprocessedSample(
                    sample.name, z["points_nu"], z["poses_nu"], z["pose_path_ids"], z["segments"],
                    z["segment_path_ids"], Normalization(tuple(z["centroid_mm"].tolist()), float(z["scale_mm"])))
        except (OSError, ValueError, KeyError):
            pass  # a corrupt or foreign file: recompute and overwrite it
    result = _compute(sample, *args)
    buffer = io.BytesIO()
    np.savez(buffer, points_nu=result.points_nu, poses_nu=result.poses_nu, pose_path_ids=result.pose_path_ids,
             segments=result.segments, segment_path_ids=result.segment_path_ids,
             centroid_mm=np.asarray(result.normalization.centroid_mm), scale_mm=np.float64(scale_mm))
    write_atomic(file, buffer.getvalue())
    return result
