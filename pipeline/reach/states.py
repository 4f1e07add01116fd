"""The state programme of one path: per dense sample the (gun roll, IK branch) state with the least joint motion
along the path (squared joint steps in seconds at full joint speed) plus a small preference for postures near home,
under every presentation at once."""
from __future__ import annotations

import math

import numba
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


@numba.njit(cache=True, nogil=True)
def features(q, weights, wrap, out):
    """Joints q (6,) deg -> out (F,): squared feature distances ~ sum_j (w_j dq_j)^2 (joint steps in seconds at full
    speed); wrapping joints embedded as (cos, sin), so +-360 representations coincide."""
    k = 0
    for j in range(6):
        r = math.radians(q[j])
        if wrap[j]:
            out[k], out[k + 1] = math.cos(r) * weights[j], math.sin(r) * weights[j]
            k += 2
        else:
            out[k] = r * weights[j]
            k += 1


@numba.njit(cache=True, nogil=True)
def posture(q, limits, home):
    """Joints q (6,) deg -> posture cost: the mean squared distance from the home posture in half-ranges (all
    joints but J5, whose home value says nothing about a good spray posture), plus LIMIT_WEIGHT per joint closer
    than LIMIT_MARGIN_DEG to a limit (quadratic from 0 at the margin to 1 at the limit), which leaves the approach,
    retract and retiming room to move."""
    away = near = 0.0
    for j in range(6):
        if j != 4:
            away += ((q[j] - home[j]) / ((limits[j, 1] - limits[j, 0]) / 2)) ** 2
        room = min(q[j] - limits[j, 0], limits[j, 1] - q[j])
        near += min(max(1.0 - room / LIMIT_MARGIN_DEG, 0.0), 1.0) ** 2
    return away / 5 + LIMIT_WEIGHT * near


@numba.njit(cache=True, nogil=True)
def path_states(cands, valid, weights, wrap, limits, home):
    """Least-cost (roll, branch) state sequence of one path under every presentation at once: per pose the state
    minimising the squared feature steps between consecutive poses plus POSTURE_WEIGHT_S2 x posture.

    cands (Pp, m, S, 6) deg, valid (Pp, m, S); wrap (6,) bool (wrapping_joints). Poses with no valid state are
    passed over (they take the state of the next pose that has one). Returns states (Pp, m) into S and the total
    cost (Pp,), inf where no pose is valid. The programme steps from the valid states of one pose to those of the
    next (about one state in six is valid).
    """
    n_pres, m, n_states = valid.shape
    n_feat = 6 + int(wrap.sum())
    states = np.zeros((n_pres, m), np.int64)
    total = np.full(n_pres, np.inf)
    back = np.empty((m, n_states), np.int64)
    now_f, prev_f = np.empty((n_states, n_feat)), np.empty((n_states, n_feat))
    q = np.empty(6)
    for p in range(n_pres):
        cost = np.full(n_states, np.inf)
        new = np.empty(n_states)
        now = np.empty(n_states, np.int64)      # the states valid at this pose
        prev = np.empty(n_states, np.int64)     # the states valid at the last pose that had one
        n_prev = 0
        for i in range(m):
            n_now = 0
            for s in range(n_states):
                back[i, s] = s
                if valid[p, i, s]:
                    now[n_now] = s
                    n_now += 1
            if n_now == 0:
                continue
            new[:] = np.inf
            for a in now[:n_now]:
                q[:] = cands[p, i, a]
                features(q, weights, wrap, now_f[a])
                best, arg = 0.0, a
                if n_prev:
                    best = np.inf
                    if cost[a] < np.inf:     # the same state at the last pose: usually the best, a tight first bound
                        best = cost[a]
                        for f in range(n_feat):
                            e = now_f[a, f] - prev_f[a, f]
                            best += e * e
                    for k in range(n_prev):
                        b = prev[k]
                        d = cost[b]
                        if d >= best or b == a:
                            continue
                        for f in range(n_feat):
                            e = now_f[a, f] - prev_f[b, f]
                            d += e * e
                        if d < best:
                            best, arg = d, b
                new[a] = best + POSTURE_WEIGHT_S2 * posture(q, limits, home)
                back[i, a] = arg
            cost[:] = new
            prev[:n_now] = now[:n_now]
            n_prev = n_now
            now_f, prev_f = prev_f, now_f
        s = int(np.argmin(cost))
        if n_prev:
            total[p] = cost[s]
        for i in range(m - 1, -1, -1):
            states[p, i] = s
            s = back[i, s]
    return states, total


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
