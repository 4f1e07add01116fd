"""Cutting paths into pieces: which presentation paints each sample, the overlap at cuts, joints made continuous
along a piece, and roll changes spread over neighbouring samples."""
from __future__ import annotations

import numpy as np

from ..robot.cell import CellConfig
from ..robot.ik import nearest
from .result import Piece
from .states import wrapping_joints

MAX_STEP_DEG = 30.0    # a larger joint step between neighbouring dense samples is a configuration change
ROLL_RAMP_DEG = 5.0    # a roll change is spread over neighbouring samples at this much per sample
MISS_COST = 1000.0     # presentation programme: an unreached sample costs this many cuts


def presentation_plan(ok: np.ndarray) -> np.ndarray:
    """(Pp, m) reachable flags of one path's samples -> (m,) presentation per sample: the fewest unreached samples,
    then the fewest cuts (changes of presentation), then the presentation reaching most of the path. Samples with the
    same flags form blocks, so the programme runs over blocks, not samples."""
    n_pres, m = ok.shape
    if m == 0:
        return np.zeros(0, int)
    change = np.r_[0, np.flatnonzero((ok[:, 1:] != ok[:, :-1]).any(0)) + 1, m]
    lengths = np.diff(change)
    block_ok = ok[:, change[:-1]]                                              # (Pp, B)
    prefer = np.argsort(np.argsort(-ok.sum(1))) * 1e-6                         # rank of each presentation
    unary = np.where(block_ok, 0.0, MISS_COST) * lengths + prefer[:, None] * lengths
    cost = unary[:, 0].copy()
    back = np.zeros(block_ok.shape, int)
    for k in range(1, len(lengths)):
        best = int(np.argmin(cost))
        stay_or_cut = np.where(cost <= cost[best] + 1.0, np.arange(n_pres), best)
        back[:, k] = stay_or_cut
        cost = np.minimum(cost, cost[best] + 1.0) + unary[:, k]
    out = np.empty(len(lengths), int)
    out[-1] = int(np.argmin(cost))
    for k in range(len(lengths) - 1, 0, -1):
        out[k - 1] = back[out[k], k]
    return np.repeat(out, lengths)


def runs(assigned: np.ndarray, ok: np.ndarray):
    """Runs of consecutive samples with one presentation that reaches them: yields (presentation, first, last,
    cut_before, cut_after); a cut is a neighbouring sample painted from another presentation."""
    m = len(assigned)
    paint = ok[assigned, np.arange(m)]
    key = np.where(paint, assigned, -1)
    bounds = np.r_[0, np.flatnonzero(np.diff(key)) + 1, m]
    for a, b in zip(bounds[:-1], bounds[1:] - 1):
        if key[a] < 0:
            continue
        yield (int(key[a]), int(a), int(b), a > 0 and key[a - 1] >= 0, b < m - 1 and key[b + 1] >= 0)


def extend(end: int, direction: int, count: int, ok: np.ndarray, cands: np.ndarray, states: np.ndarray) -> int:
    """Move a piece's end `count` samples further along the path while the presentation still reaches them with a
    continuous posture (the overlap at a cut)."""
    for _ in range(count):
        nxt = end + direction
        if not 0 <= nxt < len(ok) or not ok[nxt]:
            break
        d = cands[nxt, states[nxt]].astype(np.float64) - cands[end, states[end]]
        if np.abs(d - 360.0 * np.round(d / 360.0)).max() > MAX_STEP_DEG:
            break
        end = nxt
    return end


def unwrap_path(joints: np.ndarray, ok: np.ndarray, limits: np.ndarray, wrap: np.ndarray) -> np.ndarray:
    """Make each wrapping joint continuous along runs of consecutive reachable samples (taking q or q +- 360).

    Each stretch starts in the representation that keeps it within limits longest; where the joint would pass its
    limit it restarts in a representation within limits, leaving a 360-degree jump: the robot must unwind there,
    which later shows up as a configuration change (broken move)."""
    out = joints.copy()
    idx = np.flatnonzero(ok)
    for run in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1) if len(idx) else []:
        for j in np.flatnonzero(wrap):
            q = out[run, j]
            start = 0
            while start < len(q):
                steps = np.diff(q[start:])
                seq = q[start] + np.r_[0.0, np.cumsum(steps - 360.0 * np.round(steps / 360.0))]
                best, best_len = None, -1
                for turns in (0.0, -360.0, 360.0, -720.0, 720.0):
                    cand = seq + turns
                    bad = np.flatnonzero((cand < limits[j, 0]) | (cand > limits[j, 1]))
                    length = bad[0] if len(bad) else len(cand)
                    if length > best_len:
                        best, best_len = cand, length
                q[start:start + best_len] = best[:best_len]
                start += max(best_len, 1)
            out[run, j] = q
    return out


def smooth_piece(cell: CellConfig, piece: Piece, tcp_robot: np.ndarray) -> Piece:
    """Recompute a piece's solutions in float64 (the search runs in float32), keeping their 360-degree turns, then
    spread each roll change the search made (a whole roll step, e.g. 30 deg, between two 10 mm samples) over
    neighbouring samples, ROLL_RAMP_DEG per sample, with IK redone there; where the ramp would leave the joint
    limits or come near the wrist singularity, the change stays a step. tcp_robot: (m, 4, 4) TCP at roll 0 in the
    robot base frame."""
    f2t = cell.flange_to_tcp()
    joints, r_deg = piece.joints_deg.copy(), piece.roll_deg.copy()
    exact, gap = nearest(cell.robot, f2t, tcp_robot, joints, r_deg)
    close = gap < 1.0                                     # else (at the very edge of reach) keep the search value
    joints[close] = exact[close]
    thr = cell.reach.wrist_singularity_deg
    r = np.degrees(np.unwrap(np.radians(r_deg)))
    out_q, out_r = joints.copy(), r_deg.copy()
    if len(r) >= 3 and np.ptp(r) > 0:
        width = max(3, int(np.ceil(360.0 / cell.reach.roll_samples / ROLL_RAMP_DEG)) + 1)
        padded = np.pad(r, width // 2, mode="edge")
        smooth = np.convolve(padded, np.ones(width) / width, mode="valid")[:len(r)]
        moved = np.flatnonzero(np.abs(smooth - r) > 1e-9)
        for ramp in np.split(moved, np.flatnonzero(np.diff(moved) > 1) + 1):
            if len(ramp) == 0:
                continue
            # joints to start from: the straight blend between the postures either side of the ramp
            a, b = max(ramp[0] - 1, 0), min(ramp[-1] + 1, len(r) - 1)
            t = ((ramp - a) / max(b - a, 1))[:, None]
            d = joints[b] - joints[a]
            guess = joints[a] + t * (d - 360.0 * np.round(d / 360.0) * wrapping_joints(cell))
            q, g = nearest(cell.robot, f2t, tcp_robot[ramp], guess, smooth[ramp])
            seq = np.concatenate([joints[a][None], q, joints[b][None]])
            if (np.isfinite(g).all() and (np.abs(q[:, 4]) >= thr).all()
                    and np.abs(np.diff(seq, axis=0)).max() <= MAX_STEP_DEG):
                out_q[ramp] = q
                out_r[ramp] = smooth[ramp] % 360.0
    return Piece(piece.path, piece.presentation, piece.dense, out_q, piece.track_mm, out_r)
