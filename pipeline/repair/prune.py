"""Pruning a repaired program: the paths whose paint the rest of the program already lays (a plan pass that a
later patch's raster paints over, a repair path of an early round covered by a later one, a path the robot paints
nothing of) are dropped, and the program without them is timed and simulated once more (the rest as reached).
Fewer paths, less air time and less paint on paint, for at most a few square centimetres of coverage per path."""
from __future__ import annotations

import numpy as np

from ..motion import Trajectory, retime, verify
from ..motion.clearance import Clearance
from ..paths import Paths
from ..reach import Reach, select_reach
from ..robot.cell import CellConfig
from ..simulate import Coverage, PaintSurface, coverage_floor, path_films, simulate_program

ESTIMATE_BUDGET = 0.002   # coverage (share of the paintable exterior) the paths chosen may take away, estimated


def redundant_paths(surface: PaintSurface, films: dict[int, np.ndarray], n_paths: int, target_um: float,
                    max_loss_mm2: float, keep: int = 0, budget_mm2: float = np.inf) -> list[int]:
    """The paths (of 0..n_paths-1; the first `keep` never) whose film (films: {path: (F,) um}, summing to the
    program's) can go while each one's going leaves at most max_loss_mm2 more of the paintable exterior below
    target_um, and all of them at most budget_mm2: those painting nothing, then the least missed (the least paint
    first among equals), one at a time against what is left."""
    ext, areas = surface.exterior, surface.areas_mm2
    total = sum(films.values()) if films else np.zeros(surface.n_faces)

    def loss_mm2(path: int) -> float:
        rest = total - films[path]
        return float(areas[ext & (total >= target_um) & ~(rest >= target_um)].sum())

    dropped = [p for p in range(keep, n_paths) if p not in films]
    candidates = sorted((p for p in films if p >= keep), key=lambda p: (loss_mm2(p), float(areas @ films[p])))
    lost = 0.0
    for path in candidates:
        loss = loss_mm2(path)
        if loss <= max_loss_mm2 and lost + loss <= budget_mm2:
            total, lost = total - films[path], lost + loss
            dropped.append(path)
    return sorted(dropped)


def prune(surface: PaintSurface, mesh, paths: Paths, reached: Reach, trajectory: Trajectory, coverage: Coverage,
          cell: CellConfig, clear: Clearance | None, max_loss_mm2: float, target: float, keep: int = 0):
    """The program without its redundant paths (redundant_paths, an estimated ESTIMATE_BUDGET of the coverage in
    all), reached at the same placement, retimed and simulated: (paths, reached, trajectory, problems, coverage,
    log), or the program as it was (problems None) where nothing goes or the timed program without them covers less
    than coverage_floor (of the original's and the repair target `target`)."""
    sim = cell.sim_config()
    films, _ = path_films(surface, trajectory.positions_mm, trajectory.approach, trajectory.time_s, trajectory.spray,
                          trajectory.path_id, sim)
    exterior_mm2 = float(surface.areas_mm2[surface.exterior].sum())
    gone = redundant_paths(surface, films, paths.n_paths, coverage.target_um, max_loss_mm2, keep,
                           ESTIMATE_BUDGET * exterior_mm2)
    log = {"max_loss_mm2": round(max_loss_mm2, 1), "paths_dropped": len(gone),
           "painting_nothing": sum(p not in films for p in gone), "kept": False}
    if not gone:
        return paths, reached, trajectory, None, coverage, log
    kept = np.setdiff1d(np.arange(paths.n_paths), gone)
    every = list(paths)
    fewer = Paths.from_list([every[i] for i in kept])
    got = select_reach(reached, kept)
    timed = retime(fewer, got, cell, mesh, Clearance.reuse(clear, mesh, cell, got.part_to_base))
    painted = simulate_program(surface, timed, sim)
    log |= {"coverage_before": round(coverage.absolute_coverage, 4),
            "coverage_after": round(painted.absolute_coverage, 4), "cycle_before_s": round(trajectory.duration_s, 1),
            "cycle_after_s": round(timed.duration_s, 1)}
    if painted.absolute_coverage < coverage_floor(coverage.absolute_coverage, target):
        return paths, reached, trajectory, None, coverage, log
    log["kept"] = True
    problems = tuple(timed.problems) + tuple(verify(timed, cell))
    return fewer, got, timed, problems, painted, log
