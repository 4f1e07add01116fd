"""The state programme of one path: per dense sample the (gun roll, IK branch) state with the least joint motion
along the path (squared joint steps in seconds at full joint speed) plus a small preference for postures near home,
under every presentation at once."""
from __future__ import annotations

import numpy as np

from ..robot.cell import CellConfig

# Per-pose cost (s^2, the unit of the joint-motion cost) per unit of posture distance from home (see posture):
# enough to prefer the usual elbow-up posture over folded ones along a path, while a roll or branch change
# (~0.03 s^2) still needs tens of poses of clearly better posture to pay off.
POSTURE_WEIGHT_S2 = 1e-3
LIMIT_MARGIN_DEG = 20.0
LIMIT_WEIGHT = 10.0    # a joint at its limit counts like 10 half-ranges away from home


def wrapping_joints(cell: CellConfig) -> np.ndarray:
    """(6,) bool: joints whose range exceeds 360 deg, where q and q +- 360 may both be valid."""
    lim = cell.robot.limits_deg
    return (lim[:, 1] - lim[:, 0]) > 360.0


def features(joints: np.ndarray, weights: np.ndarray, wrap: np.ndarray) -> np.ndarray:
    """(..., 6) deg -> (..., F) with squared feature distance ~ sum_j (w_j dq_j)^2; wrapping joints embedded as
    (cos, sin) so +-360 representations coincide."""
    q = np.radians(np.nan_to_num(joints.astype(np.float64)))
    plain = q[..., ~wrap] * weights[~wrap]
    w = weights[wrap]
    return np.concatenate([plain, np.cos(q[..., wrap]) * w, np.sin(q[..., wrap]) * w], axis=-1)


def posture(joints: np.ndarray, limits: np.ndarray, home_deg: np.ndarray) -> np.ndarray:
    """(..., 6) deg -> (...,) posture cost: the mean squared distance from the home posture in half-ranges (all
    joints but J5, whose home value says nothing about a good spray posture), plus LIMIT_WEIGHT per joint closer
    than LIMIT_MARGIN_DEG to a limit (quadratic from 0 at the margin to 1 at the limit), which leaves the approach,
    retract and retiming room to move."""
    half = (limits[:, 1] - limits[:, 0]) / 2
    d = np.nan_to_num((joints - home_deg) / half) ** 2
    room = np.nan_to_num(np.minimum(joints - limits[:, 0], limits[:, 1] - joints), nan=LIMIT_MARGIN_DEG)
    near = np.clip(1.0 - room / LIMIT_MARGIN_DEG, 0.0, 1.0) ** 2
    return d[..., [0, 1, 2, 3, 5]].mean(-1) + LIMIT_WEIGHT * near.sum(-1)


def path_states(cands: np.ndarray, valid: np.ndarray, weights: np.ndarray, wrap: np.ndarray, limits: np.ndarray,
                home: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-cost (roll, branch) state sequence of one path under every presentation at once.

    cands (Pp, m, S, 6) deg, valid (Pp, m, S). Poses with no valid state are passed over (their state repeats the
    previous one). Returns states (Pp, m) into S and the total cost (Pp,), inf where no pose is valid.
    Only presentations and states valid somewhere on the path take part, which shrinks the (Pp, S, S) step arrays.
    """
    live = valid.any((1, 2))
    if 0 < live.sum() < len(live):
        states = np.zeros(valid.shape[:2], int)
        cost = np.full(len(live), np.inf)
        states[live], cost[live] = path_states(cands[live], valid[live], weights, wrap, limits, home)
        return states, cost
    n_pres, m = valid.shape[:2]
    active = np.flatnonzero(valid.any((0, 1)))
    states = np.zeros((n_pres, m), int)
    if len(active) == 0:
        return states, np.full(n_pres, np.inf)
    c, v = cands[:, :, active], valid[:, :, active]
    A = len(active)
    any_valid = v.any(-1)                                                      # (Pp, m)
    back = np.zeros((m, n_pres, A), np.int32)
    identity = np.broadcast_to(np.arange(A), (n_pres, A))
    cost = np.full((n_pres, A), np.inf, np.float32)
    last_t = np.zeros((n_pres, 2 * wrap.sum() + (~wrap).sum(), A), np.float32)   # 2 x features, transposed
    last_norm = np.zeros((n_pres, A), np.float32)
    have_prev = np.zeros(n_pres, bool)
    block = 256
    for b0 in range(0, m, block):
        b1 = min(m, b0 + block)
        feats = features(c[:, b0:b1], weights, wrap).astype(np.float32)      # (Pp, B, A, F)
        twice_t = 2 * np.swapaxes(feats, 2, 3)                                # (Pp, B, F, A)
        norms = (feats ** 2).sum(-1)
        unary = POSTURE_WEIGHT_S2 * posture(c[:, b0:b1], limits, home)
        unary = np.where(v[:, b0:b1], unary, np.inf).astype(np.float32)
        for i in range(b0, b1):
            f = feats[:, i - b0]
            # total[p, state, previous] = cost + |last|^2 + |f|^2 - 2 f.last (|f|^2 added after the min)
            total = (cost + last_norm)[:, None, :] - f @ last_t
            arg = total.argmin(2)
            new = total.min(2) + norms[:, i - b0]
            new = np.where(have_prev[:, None], np.maximum(new, 0.0), 0.0) + unary[:, i - b0]
            any_v = any_valid[:, i]
            cost = np.where(any_v[:, None], new, cost)
            back[i] = np.where(any_v[:, None] & have_prev[:, None], arg, identity)
            last_t = np.where(any_v[:, None, None], twice_t[:, i - b0], last_t)
            last_norm = np.where(any_v[:, None], norms[:, i - b0], last_norm)
            have_prev |= any_v
    s = cost.argmin(1)
    rows = np.arange(n_pres)
    for i in range(m - 1, -1, -1):
        states[:, i] = active[s]
        s = back[i, rows, s]
    return states, np.where(any_valid.any(1), cost.min(1), np.inf).astype(float)


def windows(marked: np.ndarray, m: int, margin: int):
    """Windows [a, b) of a path of m samples around the marked sample indices (sorted), each grown by margin and
    by one more sample at each end (where the path goes on), which the caller keeps fixed; overlapping ones merged."""
    if len(marked) == 0:
        return []
    lo, hi = np.maximum(marked - margin - 1, 0), np.minimum(marked + margin + 2, m)
    out = [[int(lo[0]), int(hi[0])]]
    for a, b in zip(lo[1:], hi[1:]):
        if a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], int(b))
        else:
            out.append([int(a), int(b)])
    return out
