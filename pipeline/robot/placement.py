"""Automatic part placement: where the part stands so that the robot reaches as much of its painted length as it can.

A coordinate search over the distance of the part from the robot base axis (its nearest point within the cell's
distance_range_mm), the height of its lowest point above the floor (within height_range_mm) and its turn about the
vertical. Each candidate is scored by the share of (a subsample of) the densified path samples that some
presentation reaches, with the cell's track following the gun (over every sample, so that its smoothing window spans
the same length of path as in reach), using the vectorised IK search (robot.ik.candidates) on all candidates at once.
Given the part's mesh, the chosen placement is then scored again counting only postures whose robot body clears the
part (robot.body); where the body costs it reach (an open container whose insides the forearm must enter), the
search is rerun with the body checked, on a smaller subsample.
"""
from __future__ import annotations

import numpy as np
import trimesh

from .cell import CellConfig, Placement
from .body import body_hits
from .ik import candidates

SAMPLES = 240          # path samples scored per candidate placement
SEARCH_ROLLS = 4       # gun rolls tried in the search (reach itself uses reach.roll_samples)
DISTANCE_STEPS = 7
HEIGHT_STEPS = 4
YAW_STEP_DEG = 15.0
BODY_SAMPLES = 120     # path samples scored with the robot body checked
BODY_LOSS = 0.02       # share the body may cost the placement chosen by IK alone before the search is rerun
SHORTLIST_LOSS = 0.05  # the rerun tries the grid placements that IK alone scored this close to the best
NEAR_FIRST = 4         # grid placements nearest the default scored first


def _solutions(cell: CellConfig, tcp_part: np.ndarray, groups: np.ndarray, bounds_mm: np.ndarray,
               placements: list[Placement], rolls: int, pick: np.ndarray):
    """IK of the samples tcp_part[pick] under every presentation of every placement: (owner (m,) placement index
    per presentation row, cands (m, k, S, 6), valid (m, k, S), base -> part (m, k, 4, 4))."""
    rolls_rad = np.arange(rolls) * (2 * np.pi / rolls)
    poses, owner, to_part = [], [], []
    for k, pl in enumerate(placements):
        for T in cell.part_to_base(bounds_mm, pl):
            tcp = T @ tcp_part[pick]
            t = np.zeros(len(pick))
            if cell.track is not None:
                t = cell.track.follow(tcp_part[:, :3, 3] @ T[:3, :3].T + T[:3, 3], groups, cell.motion.grid_mm)[pick]
                tcp[:, :3, 3] -= t[:, None] * cell.track.axis
            poses.append(tcp)
            owner.append(k)
            to_part.append(cell.base_to_part(T, t))
    cands, valid, _ = candidates(cell.robot, cell.flange_to_tcp(), np.concatenate(poses), rolls_rad,
                                 cell.reach.wrist_singularity_deg)
    m, k = len(owner), len(pick)
    return np.asarray(owner), cands.reshape(m, k, *cands.shape[1:]), valid.reshape(m, k, -1), np.stack(to_part)


def reachable_share(cell: CellConfig, tcp_part: np.ndarray, groups: np.ndarray, bounds_mm: np.ndarray,
                    placements: list[Placement], rolls: int = SEARCH_ROLLS, pick: np.ndarray | None = None,
                    mesh=None) -> np.ndarray:
    """(k,) share of the TCP poses tcp_part[pick] reached under some presentation, for each placement. tcp_part:
    (n, 4, 4) consecutive path samples (part frame, about motion.grid_mm apart, path ids `groups` (n,)), all of which
    the track follows; pick: indices of the samples scored (default: all); mesh: the part, to count only postures
    whose robot body clears it (robot.body)."""
    pick = np.arange(len(tcp_part)) if pick is None else np.asarray(pick)
    owner, cands, valid, to_part = _solutions(cell, tcp_part, groups, bounds_mm, placements, rolls, pick)
    if mesh is not None:
        row, sample, state = np.nonzero(valid)
        hits = body_hits(cell.robot, cell.flange_to_nozzle(), mesh,
                         cands[row, sample, state].astype(np.float64), to_part[row, sample])
        valid[row[hits.any(1)], sample[hits.any(1)], state[hits.any(1)]] = False
    ok = valid.any(-1)
    return np.array([ok[owner == k].any(0).mean() for k in range(len(placements))])


def placement_at(cell: CellConfig, bounds_mm: np.ndarray, gap_mm: float, height_mm: float,
                 yaw_deg: float) -> Placement:
    """The centre distance that leaves gap_mm between the robot base axis and the part's nearest point, over every
    turntable angle and tilt (the part's corners turned by yaw + angle, then leant about its lowest point)."""
    pres = cell.presentation
    lo, hi = np.asarray(bounds_mm, float)
    corners = trimesh.bounds.corners(np.stack([lo, hi]))
    corners -= [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]]
    angles = pres.angles_deg if pres.kind == "turntable" else (0.0,)
    tilts = np.radians(pres.tilts_deg if pres.kind == "turntable" else (0.0,))[:, None, None]
    a = np.radians(yaw_deg + np.asarray(angles, float))[:, None]
    toward = np.cos(a) * corners[:, 0] - np.sin(a) * corners[:, 1]   # (angles, corners) along base x
    leant = np.cos(tilts) * toward + np.sin(tilts) * corners[:, 2]   # (tilts, angles, corners)
    return Placement(float(gap_mm - leant.min()), float(height_mm), float(yaw_deg))


def choose_placement(cell: CellConfig, tcp_part: np.ndarray, groups: np.ndarray,
                     bounds_mm: np.ndarray, mesh=None) -> tuple[Placement, float]:
    """The placement with the largest reachable share (see module docstring) and that share. tcp_part: (n, 4, 4)
    TCP poses (part frame) along the paths, groups (n,) their path ids; mesh: the part, to weigh the robot body."""
    if len(tcp_part) == 0:
        return cell.default_placement(bounds_mm), 1.0
    pick = np.unique(np.linspace(0, len(tcp_part) - 1, min(SAMPLES, len(tcp_part))).astype(int))
    groups = np.asarray(groups)
    default = cell.default_placement(bounds_mm)
    pres = cell.presentation
    fixed_axis = pres.kind == "turntable" and pres.axis_xy_mm is not None
    h_lo, h_hi = cell.heights_mm(bounds_mm)
    heights = list(np.unique(np.linspace(h_lo, h_hi, HEIGHT_STEPS)))
    period = 360.0 / len(pres.angles_deg) if pres.kind == "turntable" else 360.0
    yaws = list(np.arange(0.0, period - 1e-9, YAW_STEP_DEG))
    g_lo, g_hi = cell.distance_range_mm
    gaps = [0.0] if fixed_axis else list(np.unique(np.linspace(g_lo, g_hi, DISTANCE_STEPS)))

    def at(gap: float, height: float, yaw: float) -> Placement:
        return Placement(default.distance_mm, height, yaw) if fixed_axis else placement_at(cell, bounds_mm, gap,
                                                                                           height, yaw)

    def off_default(c: tuple[float, float, float]) -> float:
        pl = at(*c)
        return abs(pl.distance_mm - default.distance_mm) + abs(pl.height_mm - default.height_mm) + abs(pl.yaw_deg)

    def shares(cands: list[tuple[float, float, float]], body=None) -> np.ndarray:
        return reachable_share(cell, tcp_part, groups, bounds_mm, [at(*c) for c in cands],
                               pick=pick if body is None else body, mesh=None if body is None else mesh)

    def chosen(cands: list[tuple[float, float, float]], share: np.ndarray):
        """Among the best, the one nearest the default placement (the arm's comfortable middle)."""
        tied = np.flatnonzero(share >= share.max() - 1e-9)
        k = min(tied, key=lambda i: off_default(cands[i]))
        return cands[k], float(share[k])

    def best(cands: list[tuple[float, float, float]], body=None):
        return chosen(cands, shares(cands, body))

    def refine(g, h, y, score, body=None):
        """The best of the half-steps around (g, h, y), if better."""
        fine = [(float(np.clip(g + a, g_lo, g_hi)), float(np.clip(h + b, h_lo, h_hi)), y)
                for a in ((-dg, 0.0, dg) if len(gaps) > 1 else (0.0,)) for b in (-dh, 0.0, dh)]
        (g2, h2, y2), s2 = best(fine, body)
        return ((g2, h2, y2), s2) if s2 > score else ((g, h, y), score)

    dh = (h_hi - h_lo) / max(HEIGHT_STEPS - 1, 1) / 2
    dg = (g_hi - g_lo) / (DISTANCE_STEPS - 1) / 2
    # The grid nearest the default first: where one of those reaches every sample, it is the placement the whole
    # grid would give (ties go to the nearest), and the rest of the grid is scored only if the body check needs it.
    grid = sorted(((g, h, 0.0) for g in gaps for h in heights), key=off_default)
    grid_share = shares(grid[:NEAR_FIRST])
    if grid_share.max() < 1.0 - 1e-9 and len(grid) > NEAR_FIRST:
        grid_share = np.r_[grid_share, shares(grid[NEAR_FIRST:])]
    (g, h, y), score = chosen(grid[:len(grid_share)], grid_share)
    if len(yaws) > 1 and score < 1.0:          # (nothing beats a placement that reaches every sample)
        (g2, h2, y2), s2 = best([(g, h, yaw) for yaw in yaws])
        if s2 > score:
            (g, h, y), score = (g2, h2, y2), s2
    if score < 1.0:
        (g, h, y), score = refine(g, h, y, score)
    if mesh is None:
        return at(g, h, y), score
    # The robot body: where it costs the chosen placement reach, search again counting only clear postures, over
    # the grid placements the arm reaches nearly as well.
    body = pick[::max(1, len(pick) // BODY_SAMPLES)]
    clear = reachable_share(cell, tcp_part, groups, bounds_mm, [at(g, h, y)], pick=body, mesh=mesh)[0]
    if clear >= score - BODY_LOSS:
        return at(g, h, y), float(clear)
    if len(grid_share) < len(grid):
        grid_share = np.r_[grid_share, shares(grid[len(grid_share):])]
    shortlist = [(c[0], c[1], y) for c, s in zip(grid, grid_share) if s >= score - SHORTLIST_LOSS]
    (g2, h2, y2), s2 = best(shortlist + [(g, h, y)], body)
    (g, h, y), score = refine(g2, h2, y2, s2, body) if s2 > clear else ((g, h, y), clear)
    return at(g, h, y), float(score)
