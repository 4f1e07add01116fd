"""Candidate repair rasters: the uncovered patches, the directions from which the nozzle sees each, a short raster per
direction (or per face as the last resort), and the choice among candidates by the paint their reached runs lay."""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..paths import Paths
from ..raster import RasterConfig, face_set_paths
from ..simulate.gun import even_pitch_mm
from ..raster.regions import BINS, corner_components, find_regions, nozzle_clear, perpendicular_basis, sprayable_sides
from ..simulate import Coverage, GunConfig, PaintSurface, SimConfig, paths_thickness

REPAIR_TILTS_DEG = (0.0, 25.0, 45.0, 65.0, 80.0)  # per-face directions of the last resort reach grazing faces too


def uncovered_patches(surface: PaintSurface, coverage: Coverage) -> list[np.ndarray]:
    """Connected patches of the uncovered exterior faces: arrays of face indices into surface, largest first."""
    faces = np.asarray(coverage.uncovered_faces, int)
    return [faces[g] for g in corner_components(surface, faces, np.zeros(len(faces), int))]


def facing_patches(surface: PaintSurface, faces: np.ndarray) -> list[np.ndarray]:
    """A patch split into its connected parts that look the same way (normals in one of the 26 direction bins),
    largest first: a compartment left bare, which no one direction sees, is five (floor, ceiling, sides, back)."""
    bins = np.argmax(surface.normals[faces] @ BINS.T, axis=1)
    return [faces[g] for g in corner_components(surface, faces, bins)]


def patch_directions(surface: PaintSurface, faces: np.ndarray, gun: GunConfig, floor_z_mm: float | None,
                     raster: RasterConfig, min_visible: float) -> list[tuple[float, np.ndarray]]:
    """(tilt deg, unit spray direction (3,)) from which the nozzle, at its stand-off, sees at least min_visible of the
    patch's area, best first: least tilt from the patch's mean normal, then most area seen. Both sides of a
    two-sided surface are tried."""
    area = surface.areas_mm2[faces]
    centre = surface.centroids_mm[faces]
    mean = (surface.normals[faces] * area[:, None]).sum(axis=0)
    base = mean / np.linalg.norm(mean) if np.linalg.norm(mean) > 1e-9 else surface.normals[faces[0]]
    tilts_deg, azimuths = raster.tilts_deg, raster.azimuths
    options = []
    for sign in ([1.0, -1.0] if surface.two_sided else [1.0]):
        n = sign * base
        e1, e2 = (x[0] for x in perpendicular_basis(n[None]))
        for t in tilts_deg:
            for k in range(1 if t == 0 else azimuths):
                phi = 2 * math.pi * k / azimuths
                lean = math.cos(phi) * e1 + math.sin(phi) * e2
                d = -(math.cos(math.radians(t)) * n + math.sin(math.radians(t)) * lean)
                seen = nozzle_clear(surface, centre, np.broadcast_to(d, centre.shape), gun.standoff_mm, floor_z_mm,
                                    raster.behind * gun.standoff_mm)
                facing = (surface.normals[faces] @ -d) * sign > 0.1
                share = float(area[seen & facing].sum() / area.sum())
                if share >= min_visible:
                    options.append((t, -share, len(options), d))
    return [(t, d) for t, _, _, d in sorted(options, key=lambda o: o[:3])]


def round_directions(options: list[tuple[float, np.ndarray]], k: int) -> list[np.ndarray]:
    """The directions a patch tries in its k-th round (k = 0, 1, ...): the k-th best of each tilt, least tilt first,
    so that a patch whose nearly square directions the robot cannot use (a compartment's floor, where the gun must
    lean out of the opening) has a steeper one on offer in the same round."""
    by_tilt: dict[float, list[np.ndarray]] = {}
    for t, d in options:
        by_tilt.setdefault(t, []).append(d)
    return [ds[k] for _, ds in sorted(by_tilt.items()) if len(ds) > k]


def patch_paths(surface: PaintSurface, faces: np.ndarray, direction: np.ndarray, gun: GunConfig, spacing_mm: float,
                floor_z_mm: float | None, raster: RasterConfig,
                overtravel_mm: float = 0.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """A short raster (one pass where the patch is narrower than the pitch) over the patch along one direction
    (overtravel_mm: see face_set_paths)."""
    normals = np.broadcast_to(-direction, (len(faces), 3))
    approach = np.broadcast_to(direction, (len(faces), 3))
    return face_set_paths(surface, faces, normals, approach, gun, even_pitch_mm(gun, raster.ripple), spacing_mm,
                          floor_z_mm, raster, overtravel_mm)


def patch_paths_per_face(surface: PaintSurface, faces: np.ndarray, gun: GunConfig, spacing_mm: float,
                         floor_z_mm: float | None, raster: RasterConfig,
                         overtravel_mm: float = 0.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """The last resort for a patch no single direction sees enough of: every face gets its own direction (as the
    raster planner chooses them, tilts up to REPAIR_TILTS_DEG), and the faces whose directions agree are rastered
    together."""
    sides = sprayable_sides(surface, gun.standoff_mm, floor_z_mm, REPAIR_TILTS_DEG, raster.azimuths,
                            raster.behind * gun.standoff_mm, faces)
    pitch = even_pitch_mm(gun, raster.ripple)
    return [piece for g in find_regions(surface, sides) for piece in
            face_set_paths(surface, sides.face[g], sides.normal[g], sides.approach[g], gun, pitch, spacing_mm,
                           floor_z_mm, raster, overtravel_mm)]


def concat_paths(*parts: Paths) -> Paths:
    """Paths one after the other, ids renumbered."""
    return Paths.from_list([p for part in parts for p in part])


Screen = Callable[[list[list[list]]], list[list[list[np.ndarray]]]]  # per patch, candidate, path: poses reached


def reached_runs(pieces: list, reached: list[np.ndarray]) -> list:
    """The runs of at least two consecutive reached poses of each piece: what the robot would paint of it."""
    out = []
    for (p, a), ok in zip(pieces, reached):
        for run in np.split(np.arange(len(p)), np.flatnonzero(np.diff(ok.astype(int))) + 1):
            if ok[run[0]] and len(run) >= 2:
                out.append((p[run], a[run]))
    return out


def choose_candidate(surface: PaintSurface, faces: np.ndarray, candidates: list[list],
                     reached: list[list[np.ndarray]] | None, thickness: np.ndarray, target_um: float,
                     sim: SimConfig, slack: float = 0.05) -> tuple[list, np.ndarray]:
    """The candidate to paint and the film it lays (F,): of its reached runs, painted as untimed poses. Without
    reach figures the first (least tilted) candidate; else the one that brings the most of the patch's area to the
    target, the least tilted within slack of the patch's area of the best."""
    area = surface.areas_mm2[faces]
    best = None
    for i, c in enumerate(candidates if reached is not None else candidates[:1]):
        runs = reached_runs(c, reached[i]) if reached is not None else c
        laid = paths_thickness(surface, Paths.from_list(runs), sim)[0] if runs else np.zeros(surface.n_faces)
        score = float(area[thickness[faces] + laid[faces] >= target_um].sum())
        if best is None or score > best[0] + slack * area.sum():
            best = (score, runs, laid)
    return best[1], best[2]
