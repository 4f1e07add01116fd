"""Inverse kinematics within the robot's joint limits, shared by reach, placement and motion.

Two questions are asked of the closed-form OPW solver (robot.opw): "every solution of these poses, for every gun
roll, that fits the limits" (`candidates`, the search) and "the solution of these poses nearest a given posture"
(`nearest`, for tracking a Cartesian line, refining a search result or finding a via posture).
"""
from __future__ import annotations

import numpy as np

from .model import RobotModel
from .opw import inverse, inverse_about_axis, rot_z

_CHUNK = 60_000  # IK poses (pose x roll) per call, bounds memory to ~25 MB of solutions
# Reason codes of `candidates`.
REACHABLE, OUT_OF_REACH, WRIST_SINGULAR = 0, 1, 8   # 2 + j: joint j limit


def reason_text(code: int, wrist_singularity_deg: float) -> str:
    if code == OUT_OF_REACH:
        return "out of reach"
    if code == WRIST_SINGULAR:
        return f"wrist singularity (|J5| < {wrist_singularity_deg:g} deg)"
    if 2 <= code < 8:
        return f"joint J{code - 1} limit"
    return ""


def fit_limits(joints_deg: np.ndarray, limits_deg: np.ndarray) -> np.ndarray:
    """Angles in [-180, 180] (..., 6) -> the same angle, or it +- 360, that lies within [min, max] (the one
    nearest 0); NaN where none does."""
    lo, hi = limits_deg[:, 0], limits_deg[:, 1]
    out = np.where((joints_deg >= lo) & (joints_deg <= hi), joints_deg, np.nan)
    for j in np.flatnonzero((lo < -180.0) | (hi > 180.0)):                  # only these can use +-360
        q, o = joints_deg[..., j], out[..., j]                              # o is a view into out
        for turns in (360.0, -360.0):
            cand = q + turns
            fits = np.isnan(o) & (cand >= lo[j]) & (cand <= hi[j])
            o[fits] = cand[fits]
    return out


def candidates(robot: RobotModel, flange_to_tcp: np.ndarray, tcp_base: np.ndarray, rolls_rad: np.ndarray,
               wrist_singularity_deg: float):
    """Every IK solution within limits over poses x rolls x branches, searched in float32.

    tcp_base: (n, 4, 4) TCP poses in the robot base frame. Returns joints (n, S, 6) float32 deg (NaN where
    invalid), valid (n, S) and reason codes (n,) (REACHABLE, OUT_OF_REACH, 2 + j joint limit, WRIST_SINGULAR);
    S = K rolls * 8 branches, state s = roll s // 8, branch s % 8.
    """
    n, K = len(tcp_base), len(rolls_rad)
    lim = robot.limits_deg
    joints = np.full((n, K * 8, 6), np.nan, np.float32)
    reason = np.full(n, OUT_OF_REACH, np.int8)
    # Skip poses no branch can reach: the wrist centre sits a fixed distance from the TCP whatever the roll, and
    # must lie within c2 + |forearm| of the shoulder circle (radius a1 at height c1).
    to_wrist = np.linalg.norm((np.linalg.inv(flange_to_tcp) @ [0.0, 0.0, -robot.c4, 1.0])[:3])
    p = tcp_base[:, :3, 3]
    shoulder_gap = np.hypot(np.hypot(p[:, 0], p[:, 1]) - robot.a1, p[:, 2] - robot.c1)
    maybe = np.flatnonzero(shoulder_gap - to_wrist <= robot.reach_mm + abs(robot.b) + 1.0)
    step = max(1, _CHUNK // K)
    for a0 in range(0, len(maybe), step):
        sel = maybe[a0:a0 + step]
        raw = np.degrees(inverse_about_axis(robot, tcp_base[sel], flange_to_tcp, rolls_rad, np.float32))
        raw = raw.reshape(len(sel), K * 8, 6)
        exists = ~np.isnan(raw).any(-1)
        fitted = fit_limits(raw, lim)
        in_lim = exists & ~np.isnan(fitted).any(-1)
        valid = in_lim & (np.abs(fitted[..., 4]) >= wrist_singularity_deg)
        joints[sel] = np.where(valid[..., None], fitted, np.nan)
        violated = (exists[..., None] & np.isnan(fitted)).sum(1)             # (m, 6) counts per joint
        r = np.where(~exists.any(1), OUT_OF_REACH, np.where(~in_lim.any(1), 2 + violated.argmax(1), WRIST_SINGULAR))
        reason[sel] = np.where(valid.any(1), REACHABLE, r)
    return joints, ~np.isnan(joints[..., 0]), reason


def nearest(robot: RobotModel, flange_to_tcp: np.ndarray, tcp_base: np.ndarray, near_deg: np.ndarray,
            roll_deg: np.ndarray | None = None, within_limits: bool = True):
    """The float64 IK solution of each TCP pose nearest a posture.

    tcp_base: (m, 4, 4) in the robot base frame, turned by roll_deg (m,) about its own z first when given;
    near_deg: (m, 6) or (6,). Each joint is taken in its +-360 representation nearest near_deg; with within_limits
    only solutions inside the joint limits count. Returns joints (m, 6) deg and the largest joint gap to near_deg
    (m,) (inf where no solution qualifies; the joints are then near_deg).
    """
    tcp = np.array(tcp_base, float).reshape(-1, 4, 4)
    near = np.broadcast_to(np.asarray(near_deg, float), (len(tcp), 6))
    if roll_deg is not None:
        tcp[:, :3, :3] = tcp[:, :3, :3] @ rot_z(np.radians(np.asarray(roll_deg, float)))
    sols = np.degrees(inverse(robot, tcp @ np.linalg.inv(flange_to_tcp)))       # (m, 8, 6)
    delta = sols - near[:, None]
    delta -= 360.0 * np.round(delta / 360.0)
    q = near[:, None] + delta
    bad = np.isnan(delta).any(-1)
    if within_limits:
        lim = robot.limits_deg
        bad |= ~((q >= lim[:, 0]) & (q <= lim[:, 1])).all(-1)
    gap = np.where(bad, np.inf, np.abs(delta).max(-1))
    best = np.argmin(gap, axis=1)
    rows = np.arange(len(best))
    g = gap[rows, best]
    return np.where(np.isfinite(g)[:, None], q[rows, best], near), g
