"""Automatic part placement: where the part stands so that the robot reaches as much of its painted length as it can.

A coordinate search over the distance of the part's centre from the robot base axis, the height of its lowest point
above the floor (within the cell's height_range_mm) and its turn about the vertical. Each candidate is scored by the
share of (a subsample of) the densified path samples that some presentation reaches, with the cell's track
following the gun, using the vectorised IK search (robot.ik.candidates) on all candidates at once.
"""
from __future__ import annotations

import numpy as np

from .cell import CellConfig, Placement
from .ik import candidates

SAMPLES = 400          # path samples scored per candidate placement
SEARCH_ROLLS = 6       # gun rolls tried in the search (reach itself uses reach.roll_samples)
BASE_CLEARANCE_MM = 350.0   # the part's footprint keeps this far from the robot base axis
DISTANCE_STEP_MM = 100.0
DISTANCE_STEPS = 10
HEIGHT_STEPS = 5
YAW_STEP_DEG = 15.0


def reachable_share(cell: CellConfig, tcp_part: np.ndarray, groups: np.ndarray, bounds_mm: np.ndarray,
                    placements: list[Placement], rolls: int = SEARCH_ROLLS) -> np.ndarray:
    """(k,) share of the TCP poses tcp_part (n, 4, 4) (part frame, path ids `groups` (n,)) reached under some
    presentation, for each placement."""
    rolls_rad = np.arange(rolls) * (2 * np.pi / rolls)
    poses, owner = [], []
    for k, pl in enumerate(placements):
        for T in cell.part_to_base(bounds_mm, pl):
            tcp = T @ tcp_part
            if cell.track is not None:
                t = cell.track.follow(tcp[:, :3, 3], groups, cell.motion.grid_mm)
                tcp = tcp.copy()
                tcp[:, :3, 3] -= t[:, None] * cell.track.axis
            poses.append(tcp)
            owner.append(k)
    _, valid, _ = candidates(cell.robot, cell.flange_to_tcp(), np.concatenate(poses), rolls_rad,
                             cell.reach.wrist_singularity_deg)
    ok = valid.any(1).reshape(len(owner), len(tcp_part))
    share = np.zeros(len(placements))
    for k in range(len(placements)):
        share[k] = ok[np.asarray(owner) == k].any(0).mean()
    return share


def choose_placement(cell: CellConfig, tcp_part: np.ndarray, groups: np.ndarray,
                     bounds_mm: np.ndarray) -> tuple[Placement, float]:
    """The placement with the largest reachable share (see module docstring) and that share. tcp_part: (n, 4, 4)
    TCP poses (part frame) along the paths, groups (n,) their path ids."""
    if len(tcp_part) == 0:
        return cell.default_placement(bounds_mm), 1.0
    pick = np.unique(np.linspace(0, len(tcp_part) - 1, min(SAMPLES, len(tcp_part))).astype(int))
    tcp, grp = tcp_part[pick], np.asarray(groups)[pick]
    lo, hi = np.asarray(bounds_mm, float)
    ext = hi - lo
    default = cell.default_placement(bounds_mm)
    pres = cell.presentation
    if pres.kind == "turntable" and pres.axis_xy_mm is not None:
        distances = [default.distance_mm]
    else:
        d0 = 0.5 * float(np.hypot(ext[0], ext[1])) + BASE_CLEARANCE_MM
        distances = list(d0 + DISTANCE_STEP_MM * np.arange(DISTANCE_STEPS))
    h_lo, h_hi = cell.height_range_mm
    heights = list(np.unique(np.linspace(h_lo, h_hi, HEIGHT_STEPS)))
    period = 360.0 / len(pres.angles_deg) if pres.kind == "turntable" else 360.0
    yaws = list(np.arange(0.0, period - 1e-9, YAW_STEP_DEG))

    def best(cands: list[Placement]):
        share = reachable_share(cell, tcp, grp, bounds_mm, cands)
        k = int(np.argmax(share))
        return cands[k], float(share[k])

    pl, score = best([default] + [Placement(d, h, 0.0) for d in distances for h in heights])
    if len(yaws) > 1:
        turned, s = best([Placement(pl.distance_mm, pl.height_mm, y) for y in yaws])
        if s > score:
            pl, score = turned, s
    dh = (h_hi - h_lo) / max(HEIGHT_STEPS - 1, 1) / 2
    fine = [Placement(pl.distance_mm + a, float(np.clip(pl.height_mm + b, h_lo, h_hi)), pl.yaw_deg)
            for a in ((-DISTANCE_STEP_MM / 2, 0.0, DISTANCE_STEP_MM / 2) if len(distances) > 1 else (0.0,))
            for b in (-dh, 0.0, dh)]
    cand, s = best(fine)
    if s > score:
        pl, score = cand, s
    return pl, score
