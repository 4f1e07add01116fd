"""The repair rounds: patches offered candidates round after round, painted as untimed poses (all of them, or what a
screen such as the robot reaches), kept where they raise the coverage; and the log of what is left."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..paths import Paths
from ..raster import RasterConfig, floor_z
from ..simulate import Coverage, PaintSurface, SimConfig, coverage_figures, simulate_paths
from .candidates import (Screen, choose_candidate, concat_paths, facing_patches, patch_directions, patch_paths,
                         patch_paths_per_face, round_directions, uncovered_patches)
from .config import RepairConfig


PART_SHARE = 0.001   # on a small part, patches down to this share of its paintable area are repaired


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


def repair_rounds(surface: PaintSurface, coverage: Coverage, sim: SimConfig, config: RepairConfig = RepairConfig(),
                  raster: RasterConfig = RasterConfig(), screen: Screen | None = None, tried: Tries | None = None,
                  overtravel_mm: float = 0.0, budget: int | None = None):
    """The repair loop, painting candidates as untimed poses with sim's gun: all of them (no robot), or what
    `screen` (the robot) reaches of them.

    Each round a patch has a few candidate rasters (one per tilt, round_directions); with a screen the one painting
    most of the patch is kept (without, the least tilted), largest patch first, and only when it raises the coverage
    (a candidate the robot reaches too little of adds paths for nothing). overtravel_mm: see face_set_paths. tried: what
    earlier rounds tried (updated in place). budget: at most this many paths kept in all (None: no limit); patches
    below config.min_patch_share of the footprint are not offered, and a candidate is kept only where each of its
    paths adds that much covered area. Returns (added: [Paths kept per round], coverage after the rounds, rounds
    log, Tries)."""
    fz, gun = floor_z(surface, sim.floor), sim.gun
    tried = tried if tried is not None else Tries.none(surface.n_faces)
    tries, resorted, exhausted = tried.tries, tried.resorted, tried.exhausted
    thickness = coverage.thickness_um.copy()
    current = coverage
    added: list[Paths] = []
    rounds = []
    smallest = smallest_patch_mm2(config, gun, surface)
    exterior_mm2 = float(surface.areas_mm2[surface.exterior].sum())
    left = budget if budget is not None else 10 ** 9
    for r in range(config.rounds):
        if current.absolute_coverage >= config.target or left <= 0:
            break
        offers, n_paths = [], 0  # per patch: its candidate path lists
        queue = uncovered_patches(surface, current)
        while queue:
            faces = queue.pop(0)
            if n_paths >= min(config.max_paths, left):
                break
            if exhausted[faces].all():
                continue
            k = int(tries[faces].max())
            directions = round_directions(patch_directions(surface, faces, gun, fz, raster, config.min_visible), k)
            if not directions and len(split := facing_patches(surface, faces)) > 1:
                queue[:0] = split      # no direction sees the whole patch: its facings one by one
                continue
            if surface.areas_mm2[faces].sum() < smallest:   # left to the neighbouring passes' fan, if any sees it
                exhausted[faces] |= not directions and k == 0
                continue
            if directions:
                candidates = [patch_paths(surface, faces, d, gun, sim.pose_spacing_mm, fz, raster, overtravel_mm)
                              for d in directions]
            elif not resorted[faces].any():  # no single direction left: one per face, once
                resorted[faces] = True
                candidates = [patch_paths_per_face(surface, faces, gun, sim.pose_spacing_mm, fz, raster, overtravel_mm)]
            else:
                exhausted[faces] = True
                continue
            tries[faces] = k + 1
            candidates = [c[:min(config.max_paths, left) - n_paths] for c in candidates if c]
            if candidates:
                offers.append((faces, candidates))
                n_paths += max(len(c) for c in candidates)
        if not offers:
            break
        reached = screen([candidates for _, candidates in offers]) if screen is not None else [None] * len(offers)
        runs, laid, after, dropped = [], np.zeros(surface.n_faces), current, 0
        for (faces, candidates), mine in zip(offers, reached):
            chosen, film = choose_candidate(surface, faces, candidates, mine, thickness, current.target_um, sim)
            trial = coverage_figures(surface, thickness + laid + film, sim) if chosen else after
            gain_mm2 = (trial.absolute_coverage - after.absolute_coverage) * exterior_mm2
            if len(runs) + len(chosen) > left:   # the budget is spent: no patch's runs are cut short
                dropped += 1
            elif gain_mm2 > 0 and gain_mm2 >= smallest * len(chosen):   # each path paints a patch's worth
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
            left -= kept.n_paths
    return added, current, rounds, tried


def repair_poses(surface: PaintSurface, paths: Paths, sim: SimConfig, config: RepairConfig = RepairConfig(),
                 raster: RasterConfig = RasterConfig()) -> tuple[Paths, dict]:
    """Repair of untimed poses alone (no robot, as `ocmg simulate` paints them), with sim's gun: (paths plus
    repair paths, log)."""
    before = simulate_paths(surface, paths, sim)
    added, after, rounds, tried = repair_rounds(surface, before, sim, config, raster)
    # untimed poses add up exactly: the rounds' coverage is the combined plan's
    return concat_paths(paths, *added), repair_log(surface, before, after, added, rounds, tried.exhausted, config,
                                                   sim.gun)


def repair_log(surface, before: Coverage, after: Coverage, added: list[Paths], rounds: list, exhausted: np.ndarray,
               config: RepairConfig, gun, budget: int | None = None) -> dict:
    """The repair's account: coverage before and after, paths added (and the budget), rounds, patches left."""
    n_added = int(sum(p.n_paths for p in added))
    return {"target": config.target, "coverage_before": round(before.absolute_coverage, 4),
            "coverage_after": round(after.absolute_coverage, 4), "paths_added": n_added, "path_budget": budget,
            "rounds": rounds,
            "patches_left": _left(surface, after, exhausted, config, smallest_patch_mm2(config, gun, surface),
                                  budget is not None and n_added >= budget)}


def smallest_patch_mm2(config: RepairConfig, gun, surface: PaintSurface) -> float:
    """The smallest patch repair offers paths (mm^2): config.min_patch_share of the gun's footprint, or on a part
    whose paintable area is small against the footprint, PART_SHARE of that area."""
    part = PART_SHARE * float(surface.areas_mm2[surface.exterior].sum())
    return min(config.min_patch_share * math.pi * gun.radii_mm[0] * gun.radii_mm[1], part)


def _left(surface: PaintSurface, coverage: Coverage, exhausted: np.ndarray, config: RepairConfig, smallest_mm2: float,
          spent: bool, listed: int = 20) -> dict:
    """The uncovered patches after repair: their count and total area, and the largest with area, centre and why."""
    patches = uncovered_patches(surface, coverage)
    rows = []
    for faces in patches[:listed]:
        area = surface.areas_mm2[faces].sum()
        why = ("no direction reaches it (not visible at the stand-off, or the robot cannot reach it)"
               if exhausted[faces].any() else
               f"smaller than {smallest_mm2:.0f} mm^2 (min_patch_share of the footprint, or {100 * PART_SHARE:g} % of "
               "the part): left to the neighbouring passes" if area < smallest_mm2 else
               "the path budget is spent" if spent else f"still uncovered after {config.rounds} round(s)")
        rows.append({"area_mm2": round(float(surface.areas_mm2[faces].sum()), 1),
                     "centre_mm": [round(float(x), 1) for x in surface.centroids_mm[faces].mean(axis=0)],
                     "reason": why})
    return {"count": len(patches), "area_mm2": round(float(sum(surface.areas_mm2[f].sum() for f in patches)), 1),
            "largest": rows}
