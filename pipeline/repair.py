"""The `repair` stage: from simulated paint back to the plan. Uncovered faces of the paintable exterior are grouped
into connected patches; each patch gets a few candidate rasters (a single pass where the patch is narrow), one per
tilt from its mean normal among the directions from which the nozzle sees it; all candidates of a round are reached
in one cheap call (coarse motion grid), and per patch the candidate whose reached runs paint most of it is kept
(the least tilted of those about as good); a few rounds at most, until the coverage target holds or no patch has a
direction left to try.

The next round offers a patch still uncovered the next direction of each tilt; the last resort gives every face its
own direction (grazing ones included). Rounds paint their runs as untimed poses (an estimate, logged); the plan plus
the repair paths is then reached, retimed and simulated as one program at one placement (chosen with the first
candidates), so the coverage reported is the program's and every exporter writes the repair paths like any other
path. Where the timed program falls short of the target, a second pass of rounds starts from the paint it lays.
Patches left uncovered are reported with their area and why (no direction left that the robot reaches, or the round
limit).

Plain functions over the stage values; reach and retime only through their public entry points.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, replace
from typing import Callable

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from .motion.route import Clearance
from .paths import Paths
from .raster import RasterConfig, face_set_paths, floor_z
from .raster.passes import even_pitch_mm
from .raster.regions import corner_components, find_regions, nozzle_clear, perpendicular_basis, sprayable_sides
from .reach import Reach, extend_reach, reach
from .retime import Trajectory, retime, verify
from .robot.cell import CellConfig
from .simplify import RdpConfig, simplify
from .simulate import (Coverage, GunConfig, PaintSurface, SimConfig, coverage_figures, paths_thickness,
                       simulate_paths, simulate_trajectory)


REPAIR_TILTS_DEG = (0.0, 25.0, 45.0, 65.0, 80.0)  # per-face directions of the last resort reach grazing faces too


@dataclass(frozen=True)
class RepairConfig:
    """target: absolute coverage of the paintable exterior at which repair stops. rounds: at most this many per pass.
    max_paths: at most this many repair paths per round, for the largest patches first. min_visible: a direction is
    tried for a patch when the nozzle sees at least this fraction of the patch's area from it. passes: through the
    cell, at most this many times the rounds run and the program is reached, timed and simulated; a pass after the
    first starts from the paint the timed program lays, where that falls short of the target (the rounds paint
    untimed poses of what a coarse reach finds: an estimate)."""

    target: float = 0.97
    rounds: int = 5
    max_paths: int = 40
    min_visible: float = 0.5
    passes: int = 2

    def __post_init__(self):
        if not 0 < self.target <= 1:
            raise ValueError(f"RepairConfig.target must be in (0, 1], got {self.target}")
        if self.rounds < 1 or self.max_paths < 1 or self.passes < 1:
            raise ValueError("RepairConfig.rounds, max_paths and passes must be >= 1")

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


Screen = Callable[[list[list[list]]], list[list[list[np.ndarray]]]]  # per patch, candidate, path: poses reached


def reached_runs(pieces: list, reached: list[np.ndarray]) -> list:
    """The runs of at least two consecutive reached poses of each piece: what the robot would paint of it."""
    out = []
    for (p, a), ok in zip(pieces, reached):
        for run in np.split(np.arange(len(p)), np.flatnonzero(np.diff(ok.astype(int))) + 1):
            if ok[run[0]] and len(run) >= 2:
                out.append((p[run], a[run]))
    return out


def _choose(surface: PaintSurface, faces: np.ndarray, candidates: list[list], reached: list[list[np.ndarray]] | None,
            thickness: np.ndarray, target_um: float, sim: SimConfig, slack: float = 0.05) -> tuple[list, np.ndarray]:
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


@dataclass
class Tries:
    """Per face (F,), what repair has tried for the patch holding it: rounds of directions (tries), its per-face
    last resort (resorted), and whether no direction is left (exhausted). Kept across passes."""

    tries: np.ndarray
    resorted: np.ndarray
    exhausted: np.ndarray

    @classmethod
    def none(cls, n_faces: int) -> "Tries":
        return cls(np.zeros(n_faces, int), np.zeros(n_faces, bool), np.zeros(n_faces, bool))


def repair_rounds(surface: PaintSurface, coverage: Coverage, sim: SimConfig, gun: GunConfig,
                  config: RepairConfig = RepairConfig(), raster: RasterConfig = RasterConfig(),
                  screen: Screen | None = None, tried: Tries | None = None):
    """The repair loop, painting candidates as untimed poses: all of them (no robot), or what `screen` (the robot)
    reaches of them.

    Each round a patch has a few candidate rasters (one per tilt, round_directions); with a screen the one painting
    most of the patch is kept (without, the least tilted), largest patch first, and only when it raises the coverage
    (a candidate the robot reaches too little of adds paths for nothing). tried: what
    earlier rounds tried (updated in place). Returns (added: [Paths kept per round], coverage after the rounds,
    rounds log, Tries)."""
    fz = floor_z(surface, sim.floor)
    tried = tried if tried is not None else Tries.none(surface.n_faces)
    tries, resorted, exhausted = tried.tries, tried.resorted, tried.exhausted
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
            candidates = [c[:config.max_paths - n_paths] for c in candidates if c]
            if candidates:
                offers.append((faces, candidates))
                n_paths += max(len(c) for c in candidates)
        if not offers:
            break
        reached = screen([candidates for _, candidates in offers]) if screen is not None else [None] * len(offers)
        runs, laid, after, dropped = [], np.zeros(surface.n_faces), current, 0
        for (faces, candidates), mine in zip(offers, reached):
            chosen, film = _choose(surface, faces, candidates, mine, thickness, current.target_um, sim)
            trial = coverage_figures(surface, thickness + laid + film, sim) if chosen else after
            if trial.absolute_coverage > after.absolute_coverage:  # kept only where it raises the coverage
                runs, laid, after = runs + chosen, laid + film, trial
            else:
                dropped += 1
        kept = Paths.from_list(runs)
        rounds.append({"round": r + 1, "patches": len(offers), "candidates": sum(len(c) for _, c in offers),
                       "patches_dropped": dropped, "paths_kept": kept.n_paths,
                       "coverage": round(after.absolute_coverage, 4)})
        if kept.n_paths:
            thickness, current = thickness + laid, after
            added.append(kept)
    return added, current, rounds, tried


class ThroughCell:
    """Repair candidates screened through the cell, and the program with its repair paths reached, at one placement.

    Screens run on a densification grid `coarse` times the cell's (a cheap look; the final program is reached at
    the cell's own grid) and count a pose as reached when its nearest motion sample is. The first screen tries the
    plan's placement; where the robot reaches there less than `keep_share` of the poses of the patches' best
    candidates, it reaches the plan's paths together with the candidates, placement search included, so that the
    part is placed for the program with its repair paths, not for the plan alone (a plan without its top face stands
    the part too far away for the top); the new placement is taken unless the robot reaches less of the plan there.
    Every later reach keeps the placement; kept from the plan, the final program only reaches the repair paths
    (extend_reach)."""

    def __init__(self, mesh: trimesh.Trimesh, cell: CellConfig, bounds: np.ndarray, rdp: RdpConfig, plan: Paths,
                 reached: Reach, coarse: float = 4.0, keep_share: float = 0.8, may_place: bool = True):
        self.mesh, self.cell, self.bounds, self.rdp, self.coarse, self.keep_share = mesh, cell, bounds, rdp, coarse, \
            keep_share
        self.plan, self.reached = plan, reached
        self.placement, self.placement_share, self.placed_anew = reached.placement, reached.placement_share, False
        self._first = may_place and cell.placement == "auto"  # the first screen may place the part anew
        self._plan_share = float(reached.dense_reachable.mean()) if len(reached.dense_reachable) else 0.0

    def _masks(self, flat: list, with_plan: bool = False):
        todo, first = simplify(Paths.from_list(flat), self.rdp), 0
        if with_plan:
            todo, first = concat_paths(self.plan, todo), self.plan.n_paths
        quick = replace(self.cell, motion=replace(self.cell.motion, grid_mm=self.coarse * self.cell.motion.grid_mm))
        got = reach(todo, quick, self.bounds, self.mesh, placement=None if with_plan else self.placement)
        masks = []
        for i, (p, _) in enumerate(flat):
            at = got.dense_path_ids == first + i
            masks.append(got.dense_reachable[at][cKDTree(got.dense_positions_mm[at]).query(p)[1]])
        return got, masks

    def screen(self, offers: list[list[list]]) -> list[list[list[np.ndarray]]]:
        """Per patch, per candidate, per path: (k,) bool, the path's poses the robot reaches."""
        flat = [p for candidates in offers for c in candidates for p in c]
        _, masks = self._masks(flat)
        if self._first:
            best = [max(_group(candidates, masks, at), key=lambda x: x[0]) for candidates, at in _starts(offers)]
            if sum(n * f for f, n in best) < self.keep_share * sum(n for _, n in best):
                got, placed = self._masks(flat, with_plan=True)
                plan = got.dense_path_ids < self.plan.n_paths
                if got.dense_reachable[plan].mean() >= self._plan_share - 0.02:  # not at the plan's expense
                    masks, self.placement, self.placement_share = placed, got.placement, got.placement_share
                    self.placed_anew = True
            self._first = False
        out = []
        for candidates, at in _starts(offers):
            out.append([])
            for c in candidates:
                out[-1].append(masks[at:at + len(c)])
                at += len(c)
        return out

    def reach_program(self, added: Paths) -> Reach:
        """The plan followed by `added`, reached at the placement kept (its search and share as they were found)."""
        if not self.placed_anew:
            return extend_reach(self.reached, added, self.cell, self.bounds, self.mesh)
        got = reach(concat_paths(self.plan, added), self.cell, self.bounds, self.mesh, placement=self.placement)
        return replace(got, placement=self.placement, placement_share=self.placement_share)


def _starts(offers: list[list[list]]):
    """(candidates, index of its first path in the flat list) per patch."""
    at = 0
    for candidates in offers:
        yield candidates, at
        at += sum(len(c) for c in candidates)


def _group(candidates: list[list], masks: list[np.ndarray], at: int) -> list[tuple[float, int]]:
    """(share of poses reached, poses) per candidate whose paths start at masks[at]."""
    out = []
    for c in candidates:
        ok = np.concatenate(masks[at:at + len(c)])
        out.append((float(ok.mean()), len(ok)))
        at += len(c)
    return out


def repair_poses(surface: PaintSurface, paths: Paths, sim: SimConfig, gun: GunConfig,
                 config: RepairConfig = RepairConfig(), raster: RasterConfig = RasterConfig()) -> tuple[Paths, dict]:
    """Repair of untimed poses alone (no robot, as `ocmg simulate` paints them): (paths plus repair paths, log)."""
    before = simulate_paths(surface, paths, sim)
    added, after, rounds, tried = repair_rounds(surface, before, sim, gun, config, raster)
    # untimed poses add up exactly: the rounds' coverage is the combined plan's
    return concat_paths(paths, *added), _log(surface, before, after, added, rounds, tried.exhausted, config)


def repair(surface: PaintSurface, mesh: trimesh.Trimesh, paths: Paths, reached: Reach, trajectory: Trajectory,
           problems: tuple[str, ...], coverage: Coverage, cell: CellConfig, bounds: np.ndarray, sim: SimConfig,
           rdp: RdpConfig, gun: GunConfig, config: RepairConfig = RepairConfig(),
           raster: RasterConfig = RasterConfig(), clear: Clearance | None = None) -> Repaired:
    """Repair rounds on top of a plan that was reached, timed and simulated: its (simplified) paths, their reach,
    trajectory, problems and coverage on `surface` (simulated with sim and `gun`), for the cell with the part's
    bounds (2, 3). Repair paths are simplified with rdp like any plan. The plan plus the repair paths is reached,
    retimed and simulated once more as one program; where that still falls short of the target, the next pass's
    rounds start from its paint (up to config.passes). A program that paints less than the one before it (the log's
    discarded_coverage) is dropped; where the part had been placed anew for it, the next pass tries again with the
    part where it stood. Without repair paths the plan comes back as it was. clear: the first program's
    Clearance (retime), whose routes and timed moves serve the repaired programs at its placement."""
    robot = ThroughCell(mesh, cell, bounds, rdp, paths, reached)
    before, tried, all_added, all_rounds, discarded = coverage, Tries.none(surface.n_faces), [], [], None
    seconds = {"rounds": 0.0, "final_program": 0.0}
    first_clear = clear
    for n in range(config.passes):
        start = time.perf_counter()
        tried_before = replace(tried, tries=tried.tries.copy(), resorted=tried.resorted.copy(),
                               exhausted=tried.exhausted.copy())
        added, estimate, rounds, tried = repair_rounds(surface, coverage, sim, gun, config, raster, robot.screen,
                                                       tried)
        added = [simplify(a, rdp) for a in added]
        all_rounds += [dict(r, round=len(all_rounds) + i + 1, **({"pass": n + 1} if n else {}))
                       for i, r in enumerate(rounds)]
        seconds["rounds"] += time.perf_counter() - start
        if not added:
            break
        start = time.perf_counter()
        longer = concat_paths(paths, *added)
        got = robot.reach_program(concat_paths(*added))
        clear = Clearance.reuse(clear, mesh, cell, got.part_to_base)  # placed anew: kept for the next pass
        timed = retime(longer, got, cell, mesh, clear)
        painted = simulate_trajectory(surface, timed.positions_mm, timed.approach, timed.time_s, timed.spray, sim,
                                      groups=timed.presentation)
        seconds["final_program"] += time.perf_counter() - start
        if painted.absolute_coverage <= coverage.absolute_coverage:
            # the program with these repair paths paints less (placed anew, or runs the robot cannot keep)
            discarded = round(painted.absolute_coverage, 4)
            if robot.placed_anew:   # the next pass tries again with the part where it stood
                robot, tried, clear = ThroughCell(mesh, cell, bounds, rdp, paths, reached, may_place=False), \
                    tried_before, first_clear
                continue
            break
        paths, reached, trajectory, coverage = longer, got, timed, painted
        problems = tuple(timed.problems) + tuple(verify(timed, cell))
        all_added += added
        if coverage.absolute_coverage >= config.target:
            break
        robot = ThroughCell(mesh, cell, bounds, rdp, paths, reached, may_place=False)  # on from the real paint
    log = _log(surface, before, coverage, all_added, all_rounds, tried.exhausted, config)
    if discarded is not None:
        log["discarded_coverage"] = discarded  # a repaired program's, lower than the one before it: that one kept
    if all_rounds:
        log["coverage_estimated"] = round(estimate.absolute_coverage, 4)  # by the last rounds, before their program
    log["seconds"] = {k: round(v, 2) for k, v in seconds.items()}
    return Repaired(paths, reached, trajectory, tuple(problems), coverage, log)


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
