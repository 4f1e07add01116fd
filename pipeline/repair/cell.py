"""Repair through the cell: candidates screened by a coarse reach at one placement, and the plan plus its repair paths
reached, retimed and simulated as one program, pass after pass."""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from ..motion import Trajectory, retime, verify
from ..motion.clearance import Clearance
from ..paths import Paths
from ..raster import RasterConfig
from ..reach import Reach, extend_reach, reach
from ..robot.cell import CellConfig
from ..simplify import RdpConfig, simplify
from ..simulate import Coverage, PaintSurface, simulate_program
from .candidates import concat_paths
from .config import RepairConfig, Repaired
from .prune import prune
from .rounds import Tries, repair_log, repair_rounds, smallest_patch_mm2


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


def repair(surface: PaintSurface, mesh: trimesh.Trimesh, paths: Paths, reached: Reach, trajectory: Trajectory,
           problems: tuple[str, ...], coverage: Coverage, cell: CellConfig, bounds: np.ndarray, rdp: RdpConfig,
           config: RepairConfig = RepairConfig(), raster: RasterConfig = RasterConfig(),
           clear: Clearance | None = None, keep_plan: bool = False) -> Repaired:
    """Repair rounds on top of a plan that was reached, timed and simulated: its (simplified) paths, their reach,
    trajectory, problems and coverage on `surface` (simulated as the cell's `sim_config` paints), for the cell with
    the part's bounds (2, 3). Repair paths are simplified with rdp like any plan. The plan plus the repair paths is
    reached, retimed and simulated once more as one program; where that still falls short of the target, the next pass's
    rounds start from its paint (up to config.passes). A program that paints less than the one before it (the log's
    discarded_coverage) is dropped; where the part had been placed anew for it, the next pass tries again with the
    part where it stood. Without repair paths the plan comes back as it was. clear: the first program's
    Clearance (retime), whose routes and timed moves serve the repaired programs at its placement. With
    config.prune, the paths whose paint the rest lays go at the end (ocmg.repair.prune; never the plan's own with
    keep_plan, e.g. a painter's taught paths)."""
    sim = cell.sim_config()
    budget = config.budget(paths.n_paths)
    robot = ThroughCell(mesh, cell, bounds, rdp, paths, reached)
    before, tried, all_added, all_rounds, discarded = coverage, Tries.none(surface.n_faces), [], [], None
    seconds = {"rounds": 0.0, "final_program": 0.0}
    n_plan = paths.n_paths
    first_clear = clear
    for n in range(config.passes):
        start = time.perf_counter()
        tried_before = replace(tried, tries=tried.tries.copy(), resorted=tried.resorted.copy(),
                               exhausted=tried.exhausted.copy())
        added, estimate, rounds, tried = repair_rounds(surface, coverage, sim, config, raster, robot.screen, tried,
                                                       cell.motion.braking_mm,
                                                       None if budget is None else
                                                       budget - sum(a.n_paths for a in all_added))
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
        painted = simulate_program(surface, timed, sim)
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
    pruned = None
    if config.prune:
        start = time.perf_counter()
        paths, reached, trajectory, kept_problems, coverage, pruned = prune(
            surface, mesh, paths, reached, trajectory, coverage, cell, clear,
            smallest_patch_mm2(config, sim.gun, surface), config.target, n_plan if keep_plan else 0)
        problems = problems if kept_problems is None else kept_problems
        seconds["prune"] = time.perf_counter() - start
    log = repair_log(surface, before, coverage, all_added, all_rounds, tried.exhausted, config, sim.gun, budget)
    log["pruned"] = pruned
    if discarded is not None:
        log["discarded_coverage"] = discarded  # a repaired program's, lower than the one before it: that one kept
    if all_rounds:
        log["coverage_estimated"] = round(estimate.absolute_coverage, 4)  # by the last rounds, before their program
    log["seconds"] = {k: round(v, 2) for k, v in seconds.items()}
    return Repaired(paths, reached, trajectory, tuple(problems), coverage, log)
