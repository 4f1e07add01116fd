"""The `modulate` stage: paint speeds along the strokes that even the film (issue 24; Chen and Xi 2006 vary the gun
speed along the path for the same reason). Where passes overlap, at edges and where repair paths cross the plan, a
stroke at one speed lays too much paint in places and too little in others; slowing the gun lays more, speeding it
up less. So every piece gets speed knots KNOT_MM apart, and the dwell factors at the knots (dwell ~ 1 / speed,
linear between knots) are chosen by bounded least squares on the film of the paintable faces against the paint
specification's target, within the cell's [paint] speed range. The film of the timed program is linear in them:
A (faces x knots) is the film each knot's stretch lays, from the program as timed now.

The speeds are then made feasible along each piece (the TCP changes speed at no more than ACCEL_SHARE of the cell's
Cartesian acceleration, and a piece starts and ends no faster than the paint speed, which its run-in is sized
for), so the TCP holds them where the gun is on; the program is timed again with them (retime's
paint_speeds_mm_s) and simulated: what the report shows is the modulated program's own film.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.optimize import minimize
from scipy.spatial import cKDTree

from .motion import Trajectory
from .reach import Reach
from .robot.cell import CellConfig
from .simulate import PaintSurface
from .simulate.coverage import film_spec
from .simulate.deposition import deposits, timed_steps

KNOT_MM = 40.0        # speed knots along a piece: about a quarter of the gun's footprint
ACCEL_SHARE = 0.8     # speed changes use at most this share of the cell's Cartesian acceleration
SMOOTHING = (0.0, 0.1, 1.0)   # penalties on speed steps between knots tried (a share of the film's own scale)
MAX_ITER = 300        # L-BFGS-B iterations (about 0.5 s for 4000 knots)


@dataclass(frozen=True)
class Speeds:
    """paint_speeds_mm_s (D,): the paint speed at each dense sample of the Reach (the cell's paint speed where no
    piece paints); log: the JSON-able account (knots, speed range used, predicted film in spec, seconds)."""

    paint_speeds_mm_s: np.ndarray
    log: dict


def paint_speeds(surface: PaintSurface, rch: Reach, trajectory: Trajectory, cell: CellConfig) -> Speeds:
    """Speeds that bring the film of the timed program `trajectory` (painted from the pieces of rch) into the
    paint specification's band on the paintable faces of `surface`."""
    start = time.perf_counter()
    sim, paint, m = cell.sim_config(), cell.paint, cell.motion
    knots = _knots(rch)
    pos, app, dwell, travel, interval = timed_steps(trajectory.positions_mm, trajectory.approach, trajectory.time_s,
                                                    trajectory.spray, sim.time_step_s)
    piece, u = knots.locate(rch, trajectory, interval, pos)
    if not (piece >= 0).any():
        return Speeds(np.full(len(rch.dense_positions_mm), m.paint_speed_mm_s),
                      {"knots": 0, "note": "nothing sprayed: the paint speed kept"})
    ext, areas, target = surface.exterior, surface.areas_mm2, sim.film_target_um
    weights = np.sqrt(areas[ext] / areas[ext].mean())
    steps = (sp.diags(weights) @ _step_film(surface, pos, app, dwell, travel, trajectory.presentation[interval],
                                            sim)[ext]).tocsr()                      # (F_ext, S), rows weighted
    hat = knots.hat(piece, u)                                                       # (S, K)
    now_step = trajectory.commanded_mm_s(m.paint_speed_mm_s)[interval]             # (S,) speed of each step now
    spent = hat.T @ dwell
    now = np.where(spent > 0, (hat.T @ (now_step * dwell)) / np.maximum(spent, 1e-12), m.paint_speed_mm_s)
    lo, hi = min(paint.min_speed_mm_s, m.paint_speed_mm_s), max(paint.max_speed_mm_s, m.paint_speed_mm_s)
    a, b = (steps @ hat).tocsr(), weights * target
    scale = float(a.multiply(a).sum()) / knots.count
    accel = ACCEL_SHARE * m.cartesian_accel_mm_s2

    def in_spec(w_step):
        return film_spec((steps @ w_step) / weights, areas[ext], target, sim.film_tolerance).in_spec
    tried = []
    for smooth in SMOOTHING:                       # the film of the feasible speeds decides (the solve ignores it)
        knot_speed = np.clip(now / _solve(a, b, now / hi, now / lo, smooth * scale, knots.neighbours()), lo, hi)
        per_piece = knots.speeds(knot_speed, m.paint_speed_mm_s, accel)
        w_step = np.where(piece >= 0, now_step / knots.at(per_piece, piece, u), 1.0)
        tried.append((in_spec(w_step), smooth, knot_speed, per_piece))
    best, smooth, knot_speed, per_piece = max(tried, key=lambda x: x[0])
    speeds = np.full(len(rch.dense_positions_mm), m.paint_speed_mm_s)
    for pc, v in zip(rch.pieces, per_piece):
        speeds[pc.dense] = v
    used = knot_speed[np.unique(np.asarray(hat.sum(0)).ravel().nonzero()[0])]
    return Speeds(speeds, {
        "knots": int(knots.count), "knot_mm": KNOT_MM, "speed_range_mm_s": [lo, hi], "smoothing": smooth,
        "knot_speed_mm_s": {"min": round(float(used.min()), 1), "median": round(float(np.median(used)), 1),
                            "max": round(float(used.max()), 1)},
        "predicted_in_spec": {"at_paint_speed": round(in_spec(np.ones(len(dwell))), 4),
                              **{f"smoothing_{t[1]:g}": round(t[0], 4) for t in tried},
                              "share_of": "paintable exterior area: the film linear in each step's dwell"},
        "seconds": round(time.perf_counter() - start, 3)})


def feasible(speed_mm_s: np.ndarray, travel_mm: np.ndarray, end_mm_s: float, accel_mm_s2: float) -> np.ndarray:
    """The fastest speeds (n,) at or below speed_mm_s along a piece's samples at travel_mm (n,, increasing) that
    change by at most accel_mm_s2 (v dv/du <= a) and start and end at or below end_mm_s."""
    v2 = np.asarray(speed_mm_s, float) ** 2
    v2[0], v2[-1] = min(v2[0], end_mm_s ** 2), min(v2[-1], end_mm_s ** 2)
    step = 2 * accel_mm_s2 * np.diff(travel_mm)
    for i in range(1, len(v2)):
        v2[i] = min(v2[i], v2[i - 1] + step[i - 1])
    for i in range(len(v2) - 2, -1, -1):
        v2[i] = min(v2[i], v2[i + 1] + step[i])
    return np.sqrt(v2)


def _solve(a: sp.csr_matrix, b: np.ndarray, low: np.ndarray, high: np.ndarray, smooth: float,
           pairs: np.ndarray) -> np.ndarray:
    """min |a x - b|^2 + smooth |x_i - x_j|^2 over the knot pairs (n, 2) that are neighbours, low <= x <= high
    (L-BFGS-B from x = 1 clipped into the bounds)."""
    at = a.T.tocsr()
    n = a.shape[1]
    diff = sp.csr_matrix((np.r_[np.ones(len(pairs)), -np.ones(len(pairs))],
                          (np.r_[np.arange(len(pairs)), np.arange(len(pairs))], np.r_[pairs[:, 1], pairs[:, 0]])),
                         shape=(len(pairs), n))

    def cost(x):
        r, d = a @ x - b, diff @ x
        return 0.5 * float(r @ r + smooth * d @ d), at @ r + smooth * (diff.T @ d)
    x0 = np.clip(np.ones(n), low, high)
    res = minimize(cost, x0, jac=True, method="L-BFGS-B", bounds=list(zip(low, high)), options={"maxiter": MAX_ITER})
    return np.clip(res.x, low, high)


@dataclass(frozen=True)
class _Knots:
    """Speed knots of every piece: per piece (index of its first knot, knot count, knot travel (k,) mm, travel of
    its samples (m,) mm). Pieces of a path cut across presentations share the samples where they overlap."""

    per_piece: tuple[tuple[int, int, np.ndarray, np.ndarray], ...]
    count: int

    def locate(self, rch: Reach, trajectory: Trajectory, interval: np.ndarray, pos: np.ndarray):
        """Each painting step's piece (S,) (-1: none) and travel along it (S,) mm, from its trajectory interval and
        position (S, 3): the nearest sample of a piece of the step's path and presentation."""
        piece, travel = np.full(len(interval), -1), np.zeros(len(interval))
        owner = np.full(len(rch.dense_positions_mm), -1)
        for k, pc in enumerate(rch.pieces):
            if self.per_piece[k][1]:
                owner[pc.dense] = k
        dense = np.flatnonzero(owner >= 0)
        key = rch.dense_path_ids[dense] * 4096 + rch.dense_presentation[dense]
        step_key = trajectory.path_id[interval] * 4096 + trajectory.presentation[interval]
        for g in np.unique(step_key):
            mine, steps = dense[key == g], np.flatnonzero(step_key == g)
            if len(mine):
                near = mine[cKDTree(rch.dense_positions_mm[mine]).query(pos[steps])[1]]
                piece[steps] = owner[near]
                travel[steps] = [self.per_piece[k][3][i - rch.pieces[k].dense[0]] for k, i in zip(owner[near], near)]
        return piece, travel

    def hat(self, piece: np.ndarray, travel: np.ndarray) -> sp.csr_matrix:
        """(S, K) each step's weights on the two knots around it (linear in its travel; none without a piece)."""
        rows, cols, vals = [], [], []
        for k in np.unique(piece[piece >= 0]):
            first, count, u_knots, _ = self.per_piece[k]
            sel = np.flatnonzero(piece == k)
            j = np.clip(np.searchsorted(u_knots, travel[sel], side="right") - 1, 0, count - 2)
            f = np.clip((travel[sel] - u_knots[j]) / np.maximum(np.diff(u_knots)[j], 1e-9), 0.0, 1.0)
            rows += [sel, sel]
            cols += [first + j, first + j + 1]
            vals += [1 - f, f]
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(len(piece), self.count))

    def neighbours(self) -> np.ndarray:
        """(n, 2) pairs of consecutive knots of one piece."""
        return np.array([(first + i, first + i + 1) for first, count, _, _ in self.per_piece
                         for i in range(count - 1)], int).reshape(-1, 2)

    def speeds(self, knot_speed: np.ndarray, end_mm_s: float, accel_mm_s2: float) -> list[np.ndarray]:
        """Per piece, the speeds (m,) at its samples: the dwell (1 / speed) linear between its knots, made
        feasible (feasible())."""
        out = []
        for first, count, u_knots, u in self.per_piece:
            if not count:
                out.append(np.full(len(u), end_mm_s))
                continue
            dwell = np.interp(u, u_knots, 1.0 / knot_speed[first:first + count])
            out.append(feasible(1.0 / dwell, u, end_mm_s, accel_mm_s2))
        return out

    def at(self, per_piece: list[np.ndarray], piece: np.ndarray, travel: np.ndarray) -> np.ndarray:
        """(S,) the speed at each step (piece >= 0), linear in travel between its piece's samples."""
        out = np.ones(len(piece))
        for k in np.unique(piece[piece >= 0]):
            sel = piece == k
            out[sel] = np.interp(travel[sel], self.per_piece[k][3], per_piece[k])
        return out


def _knots(rch: Reach) -> _Knots:
    """Knots KNOT_MM apart (evenly, both ends included) along every piece that paints (>= 2 samples)."""
    per_piece, count = [], 0
    for pc in rch.pieces:
        u = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(rch.dense_positions_mm[pc.dense], axis=0), axis=1))]
        if len(pc.dense) < 2:
            per_piece.append((count, 0, np.zeros(0), u))
            continue
        n = max(2, int(np.ceil(u[-1] / KNOT_MM)) + 1)
        per_piece.append((count, n, np.linspace(0.0, u[-1], n), u))
        count += n
    return _Knots(tuple(per_piece), count)


def _step_film(surface: PaintSurface, pos, app, dwell, travel, group, sim) -> sp.csr_matrix:
    """(F, S) film (um) each painting step lays on each face (steps as timed_steps, in groups of one
    presentation)."""
    rows, cols, vals = [], [], []
    for g in np.unique(group):
        sel = np.flatnonzero(group == g)
        for pose, face, film, _ in deposits(surface, pos[sel], app[sel], dwell[sel], sim.gun, travel[sel],
                                            sim.chunk_poses):
            rows.append(face)
            cols.append(sel[pose])
            vals.append(film)
    if not rows:
        return sp.csr_matrix((surface.n_faces, len(dwell)))
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(surface.n_faces, len(dwell)))
