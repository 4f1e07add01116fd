"""The `repair` stage: from simulated paint back to the plan. Uncovered faces of the paintable exterior are grouped
into connected patches; each patch gets a spray direction from which the nozzle sees it (straight on first, then
ever more tilted) and a short raster (a single pass where the patch is narrow); the new paths are reached, retimed
and painted; a few rounds at most, until the coverage target holds or no patch has a direction left to try.

A patch keeps a direction that left it uncovered or that the robot could not reach for less than `min_reachable`
of its poses only for that round: the next round tries its next direction, and the last resort gives every face its
own direction (grazing ones included). Patches left uncovered at the end are
reported with their area and why (no direction left that the robot reaches, or the round limit). The plan that comes
out is the input plan plus the repair paths, reached, retimed and simulated as one program, so every exporter
writes them like any other path.

Plain functions over the stage values; reach and retime only through their public entry points.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, replace
from typing import Callable

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from .paths import Paths
from .raster import RasterConfig, face_set_paths, floor_z
from .raster.passes import even_pitch_mm
from .raster.regions import corner_components, find_regions, nozzle_clear, perpendicular_basis, sprayable_sides
from .reach import Reach, reach
from .retime import Trajectory, retime, verify
from .robot.cell import EULER, CellConfig
from .simplify import RdpConfig, simplify
from .simulate import (Coverage, GunConfig, PaintSurface, SimConfig, coverage_figures, paths_thickness,
                       simulate_paths, simulate_trajectory)


REPAIR_TILTS_DEG = (0.0, 25.0, 45.0, 65.0, 80.0)  # per-face directions of the last resort reach grazing faces too


@dataclass(frozen=True)
class RepairConfig:
    """target: absolute coverage of the paintable exterior at which repair stops. rounds: at most this many.
    max_paths: at most this many repair paths per round, for the largest patches first. min_reachable: a repair
    path is kept when the robot reaches at least this fraction of its poses. min_visible: a direction is tried for a
    patch when the nozzle sees at least this fraction of the patch's area from it. A round whose paths do not raise
    the coverage (more paint also raises the relative target) is dropped."""

    target: float = 0.97
    rounds: int = 3
    max_paths: int = 40
    min_reachable: float = 0.5
    min_visible: float = 0.5

    def __post_init__(self):
        if not 0 < self.target <= 1:
            raise ValueError(f"RepairConfig.target must be in (0, 1], got {self.target}")
        if self.rounds < 1 or self.max_paths < 1:
            raise ValueError("RepairConfig.rounds and max_paths must be >= 1")

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Repaired:
    """The plan after repair: paths (simplified, input paths first), their reach, trajectory, problems and
    coverage, and `log`, the JSON-able account (coverage before/after, paths added, rounds, patches left)."""

    paths: Paths
    reached: Reach
    trajectory: Trajectory
    problems: tuple[str, ...]
    coverage: Coverage
    log: dict


def uncovered_patches(surface: PaintSurface, coverage: Coverage) -> list[np.ndarray]:
    """Connected patches of the uncovered exterior faces: arrays of face indices into surface, largest first."""
    faces = np.asarray(coverage.uncovered_faces, int)
    return [faces[g] for g in corner_components(surface, faces, np.zeros(len(faces), int))]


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
                floor_z_mm: float | None, raster: RasterConfig) -> list[tuple[np.ndarray, np.ndarray]]:
    """A short raster (one pass where the patch is narrower than the pitch) over the patch along one direction."""
    normals = np.broadcast_to(-direction, (len(faces), 3))
    approach = np.broadcast_to(direction, (len(faces), 3))
    return face_set_paths(surface, faces, normals, approach, gun, even_pitch_mm(gun, raster.ripple), spacing_mm,
                          floor_z_mm, raster)


def patch_paths_per_face(surface: PaintSurface, faces: np.ndarray, gun: GunConfig, spacing_mm: float,
                         floor_z_mm: float | None, raster: RasterConfig) -> list[tuple[np.ndarray, np.ndarray]]:
    """The last resort for a patch no single direction sees enough of: every face gets its own direction (as the
    raster planner chooses them, tilts up to REPAIR_TILTS_DEG), and the faces whose directions agree are rastered
    together."""
    sides = sprayable_sides(surface, gun.standoff_mm, floor_z_mm, REPAIR_TILTS_DEG, raster.azimuths,
                            raster.behind * gun.standoff_mm, faces)
    pitch = even_pitch_mm(gun, raster.ripple)
    return [piece for g in find_regions(surface, sides) for piece in
            face_set_paths(surface, sides.face[g], sides.normal[g], sides.approach[g], gun, pitch, spacing_mm,
                           floor_z_mm, raster)]


def concat_paths(*parts: Paths) -> Paths:
    """Paths one after the other, ids renumbered."""
    return Paths.from_list([p for part in parts for p in part])


Painter = Callable[[Paths], tuple[Paths, np.ndarray]]  # candidate paths -> (paths kept, thickness (F,) they lay)
Screen = Callable[[list[list]], list[float]]  # candidate path lists -> the share of each the robot reaches


def _pick(candidates: list[list], shares: list[float], slack: float = 0.05) -> int:
    """The candidate to paint: the first (least tilted) whose share is within slack of the best."""
    best = max(shares)
    return next(i for i, s in enumerate(shares) if s >= best - slack and candidates[i])


def repair_rounds(surface: PaintSurface, coverage: Coverage, paint: Painter, sim: SimConfig, gun: GunConfig,
                  config: RepairConfig = RepairConfig(), raster: RasterConfig = RasterConfig(),
                  screen: Screen | None = None):
    """The repair loop over any way of painting candidate paths (through the cell, or as untimed poses).

    Each round a patch has a few candidate rasters (one per tilt, round_directions); `screen` says which the robot
    reaches best (without one, the least tilted is painted). Returns (added: [Paths kept per round], coverage after
    the rounds, rounds log, exhausted (F,) bool: faces whose patch had no direction left)."""
    fz = floor_z(surface, sim.floor)
    tries = np.zeros(surface.n_faces, int)  # rounds already tried for the patch holding each face
    resorted = np.zeros(surface.n_faces, bool)  # the patch had its per-face last resort
    exhausted = np.zeros(surface.n_faces, bool)
    thickness = coverage.thickness_um.copy()
    current = coverage
    added: list[Paths] = []
    rounds = []
    for r in range(config.rounds):
        if current.absolute_coverage >= config.target:
            break
        offers, n_paths = [], 0  # per patch: its candidate path lists
        for faces in uncovered_patches(surface, current):
            if n_paths >= config.max_paths:
                break
            if exhausted[faces].all():
                continue
            k = int(tries[faces].max())
            directions = round_directions(patch_directions(surface, faces, gun, fz, raster, config.min_visible), k)
            if directions:
                candidates = [patch_paths(surface, faces, d, gun, sim.pose_spacing_mm, fz, raster) for d in directions]
            elif not resorted[faces].any():  # no single direction left: one per face, once
                resorted[faces] = True
                candidates = [patch_paths_per_face(surface, faces, gun, sim.pose_spacing_mm, fz, raster)]
            else:
                exhausted[faces] = True
                continue
            tries[faces] = k + 1
            candidates = [c[:config.max_paths - n_paths] for c in candidates]
            if any(candidates):
                offers.append(candidates)
                n_paths += max(len(c) for c in candidates)
        if not offers:
            break
        flat = [c for candidates in offers for c in candidates]
        shares = screen(flat) if screen is not None else [1.0] * len(flat)
        pieces, at = [], 0
        for candidates in offers:
            pieces += candidates[_pick(candidates, shares[at:at + len(candidates)])]
            at += len(candidates)
        kept, laid = paint(Paths.from_list(pieces))
        rounds.append({"round": r + 1, "patches": len(offers), "candidates": len(flat), "paths_tried": len(pieces),
                       "paths_kept": kept.n_paths})
        if kept.n_paths == 0:
            continue
        trial = coverage_figures(surface, thickness + laid, sim)
        rounds[-1]["coverage"] = round(trial.absolute_coverage, 4)
        if trial.absolute_coverage <= current.absolute_coverage:
            # more paint raised the mean (and with it a relative target) more than it filled: not worth its paths
            rounds[-1]["paths_kept"] = 0
            continue
        thickness, current = thickness + laid, trial
        added.append(kept)
    return added, current, rounds, exhausted


def poses_painter(surface: PaintSurface, sim: SimConfig) -> Painter:
    """Paint candidates as untimed poses (no robot): every path kept."""
    return lambda candidates: (candidates, paths_thickness(surface, candidates, sim)[0])


def placed_cell(cell: CellConfig, bounds: np.ndarray, reached: Reach) -> CellConfig:
    """The cell with the part fixed where the plan's reach placed it: repair paths are reached as the program that
    includes them will be (and the placement search is not rerun)."""
    if cell.placement == "fixed":
        return cell
    T = cell.placed_part_pose(bounds, reached.placement)
    angles = Rotation.from_matrix(T[:3, :3]).as_euler(EULER, degrees=True)
    return replace(cell, placement="fixed", part_position_mm=tuple(float(x) for x in T[:3, 3]),
                   part_rotation_deg=tuple(float(x) for x in angles))


def motion_share(got: Reach, path: int) -> float:
    """Share of a path's densified motion (its poses and the samples between them) the robot reaches: after RDP a
    pass keeps few poses, and the gun can hit the part between reachable ones."""
    return float(got.dense_reachable[got.dense_path_ids == path].mean())


def cell_screen(mesh: trimesh.Trimesh, cell: CellConfig, bounds: np.ndarray, rdp: RdpConfig,
                coarse: float = 4.0) -> Screen:
    """Screen candidates through the cell: all of them simplified and reached in one call, on a densification grid
    `coarse` times the cell's (a cheap look; the candidates painted are reached at the cell's own grid)."""
    quick = replace(cell, motion=replace(cell.motion, grid_mm=coarse * cell.motion.grid_mm))

    def screen(candidates: list[list]) -> list[float]:
        flat = [p for c in candidates for p in c]
        if not flat:
            return [0.0] * len(candidates)
        got = reach(simplify(Paths.from_list(flat), rdp), quick, bounds, mesh)
        shares, at = [], 0
        for c in candidates:
            shares.append(float(np.mean([motion_share(got, i) for i in range(at, at + len(c))])) if c else 0.0)
            at += len(c)
        return shares
    return screen


def cell_painter(surface: PaintSurface, mesh: trimesh.Trimesh, cell: CellConfig, bounds: np.ndarray,
                 sim: SimConfig, rdp: RdpConfig, min_reachable: float) -> Painter:
    """Paint candidates through the cell: simplified, reached (paths the robot reaches for less than min_reachable of
    their motion dropped), retimed and simulated."""
    def paint(candidates: Paths) -> tuple[Paths, np.ndarray]:
        simple = simplify(candidates, rdp)
        got = reach(simple, cell, bounds, mesh)
        share = [motion_share(got, i) for i in range(simple.n_paths)]
        kept = Paths.from_list([p for p, f in zip(simple, share) if f >= min_reachable])
        if kept.n_paths == 0:
            return kept, np.zeros(surface.n_faces)
        if kept.n_paths < simple.n_paths:
            got = reach(kept, cell, bounds, mesh)
        timed = retime(kept, got, cell, mesh)
        return kept, simulate_trajectory(surface, timed.positions_mm, timed.approach, timed.time_s, timed.spray,
                                         sim).thickness_um
    return paint


def repair_poses(surface: PaintSurface, paths: Paths, sim: SimConfig, gun: GunConfig,
                 config: RepairConfig = RepairConfig(), raster: RasterConfig = RasterConfig()) -> tuple[Paths, dict]:
    """Repair of untimed poses alone (no robot, as `ocmg simulate` paints them): (paths plus repair paths, log)."""
    before = simulate_paths(surface, paths, sim)
    added, after, rounds, exhausted = repair_rounds(surface, before, poses_painter(surface, sim), sim, gun, config,
                                                    raster)
    # untimed poses add up exactly: the rounds' coverage is the combined plan's
    return concat_paths(paths, *added), _log(surface, before, after, added, rounds, exhausted, config)


def repair(surface: PaintSurface, mesh: trimesh.Trimesh, paths: Paths, reached: Reach, trajectory: Trajectory,
           problems: tuple[str, ...], coverage: Coverage, cell: CellConfig, bounds: np.ndarray, sim: SimConfig,
           rdp: RdpConfig, gun: GunConfig, config: RepairConfig = RepairConfig(),
           raster: RasterConfig = RasterConfig()) -> Repaired:
    """Repair rounds on top of a plan that was reached, timed and simulated: its (simplified) paths, their reach,
    trajectory, problems and coverage on `surface` (simulated with sim and `gun`), for the cell with the part's
    bounds (2, 3). Repair paths are simplified with rdp like any plan. The plan plus the repair paths is reached,
    retimed and simulated once more as one program; without repair paths the plan comes back as it was."""
    placed = placed_cell(cell, bounds, reached)
    painter = cell_painter(surface, mesh, placed, bounds, sim, rdp, config.min_reachable)
    start = time.perf_counter()
    added, _, rounds, exhausted = repair_rounds(surface, coverage, painter, sim, gun, config, raster,
                                                cell_screen(mesh, placed, bounds, rdp))
    seconds = {"rounds": round(time.perf_counter() - start, 2)}
    if added:
        paths = concat_paths(paths, *added)
        # the plan's placement kept (its search and reachable share reported as they were)
        reached = replace(reach(paths, placed, bounds, mesh), placement=reached.placement,
                          placement_share=reached.placement_share)
        trajectory = retime(paths, reached, cell, mesh)
        problems = tuple(trajectory.problems) + tuple(verify(trajectory, cell))
        final = simulate_trajectory(surface, trajectory.positions_mm, trajectory.approach, trajectory.time_s,
                                    trajectory.spray, sim, groups=trajectory.presentation)
        seconds["final_program"] = round(time.perf_counter() - start - seconds["rounds"], 2)
    else:
        final = coverage
    log = _log(surface, coverage, final, added, rounds, exhausted, config)
    log["seconds"] = seconds
    return Repaired(paths, reached, trajectory, tuple(problems), final, log)


def _log(surface, before: Coverage, after: Coverage, added: list[Paths], rounds: list, exhausted: np.ndarray,
         config: RepairConfig) -> dict:
    return {"target": config.target, "coverage_before": round(before.absolute_coverage, 4),
            "coverage_after": round(after.absolute_coverage, 4), "paths_added": int(sum(p.n_paths for p in added)),
            "rounds": rounds, "patches_left": _left(surface, after, exhausted, config)}


def _left(surface: PaintSurface, coverage: Coverage, exhausted: np.ndarray, config: RepairConfig,
          listed: int = 20) -> dict:
    """The uncovered patches after repair: their count and total area, and the largest with area, centre and why."""
    patches = uncovered_patches(surface, coverage)
    rows = []
    for faces in patches[:listed]:
        why = "no direction reaches it (not visible at the stand-off, or the robot cannot reach it)" \
            if exhausted[faces].any() else f"still uncovered after {config.rounds} round(s)"
        rows.append({"area_mm2": round(float(surface.areas_mm2[faces].sum()), 1),
                     "centre_mm": [round(float(x), 1) for x in surface.centroids_mm[faces].mean(axis=0)],
                     "reason": why})
    return {"count": len(patches), "area_mm2": round(float(sum(surface.areas_mm2[f].sum() for f in patches)), 1),
            "largest": rows}
