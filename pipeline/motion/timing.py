"""Timing with toppra: one rest-to-rest move at a time, on a path of [6 joints, (track), TCP x, y, z, arc length u]
(robot-cell reference section 4): velocity limits on the joints (and the track) and on u (the TCP speed cap: paint,
approach or air speed; the u bound is scaled per gridpoint so that the cap holds exactly there), acceleration limits
on the joints (the track) and on x, y, z (Cartesian acceleration, per axis of the cell frame), gridpoints every
grid_mm / 2 and every half degree of joint motion, refined where a limit is exceeded between gridpoints.
"""
from __future__ import annotations

import logging

import numpy as np
import toppra as ta
import toppra.algorithm as talgo
import toppra.constraint as tcon
from scipy.interpolate import CubicSpline

from ..robot.cell import CellConfig

logging.getLogger("toppra").setLevel(logging.ERROR)

# toppra holds the limits at its gridpoints only; between them, joint accelerations overshot by 25-40% at raster
# corners and near the wrist singularity (measured on the cuboid bench and a real container mesh). So: GRID_DENSITY
# gridpoints per grid_mm of path, at least one per GRID_JOINT_DEG of joint motion, and intervals where a limit is
# still exceeded between gridpoints are split in 4 and toppra rerun, up to REFINE_ROUNDS times.
GRID_DENSITY = 2
GRID_JOINT_DEG = 0.5
REFINE_ROUNDS = 3


def hold(cell: CellConfig, q_deg: np.ndarray, track_mm: float = 0.0):
    """t -> (joints_deg, track_mm, tcp_cell_mm, speed_mm_s, u_m) of the robot standing still at q_deg."""
    xyz = cell.tcp_poses(q_deg, [track_mm])[0, :3, 3]
    return lambda t: (np.tile(q_deg, (len(t), 1)), np.full(len(t), track_mm), np.tile(xyz, (len(t), 1)),
                      np.zeros(len(t)), np.zeros(len(t)))


def _subdivide(points: np.ndarray, parts: np.ndarray) -> np.ndarray:
    """Split interval i of the increasing points (n,) into parts[i] (n - 1,) equal pieces."""
    k = np.repeat(np.arange(len(parts)), parts)
    sub = np.arange(len(k)) - np.repeat(np.cumsum(parts) - parts, parts)
    out = np.r_[points[k] + np.diff(points)[k] * sub / parts[k], points[-1]]
    return out if len(out) >= 3 else np.linspace(points[0], points[-1], 3)


def _toppra(path, grid: np.ndarray, vel: np.ndarray, acc: np.ndarray, cap_m_s: float):
    """One toppra solve on the 10-channel path. Velocity limits per gridpoint: the joints' own, none on x, y, z,
    and on u the bound that makes |d xyz/dt| = |xyz'(s)| ds/dt <= cap exactly at each gridpoint
    (u' ds/dt <= cap u' / |xyz'|). Returns the algorithm object and the trajectory (None if infeasible)."""
    rate = path(grid, 1)
    tcp_rate = np.linalg.norm(rate[:, 6:9], axis=1)
    vlim = np.tile(vel, (len(grid), 1))
    vlim[:, 9] = np.where(tcp_rate > 1e-9, cap_m_s * np.abs(rate[:, 9]) / np.maximum(tcp_rate, 1e-9), vel[9])
    vlim[:, 9] = np.maximum(vlim[:, 9], 1e-9)
    table = np.stack([-vlim, vlim], axis=2)                                   # (G, 10, 2)

    def vlim_at(si):
        return table[min(int(np.searchsorted(grid, si)), len(grid) - 1)]

    algo = talgo.TOPPRA([tcon.JointVelocityConstraintVarying(vlim_at),
                         tcon.JointAccelerationConstraint(np.stack([-acc, acc], 1))],
                        path, gridpoints=grid, solver_wrapper="seidel", parametrizer="ParametrizeConstAccel")
    return algo, algo.compute_trajectory(0.0, 0.0)


def _overshoot(path, data, vel: np.ndarray, acc: np.ndarray, cap_m_s: float) -> np.ndarray:
    """(G - 1,) bool: grid intervals where, between the gridpoints (at 1/4, 1/2, 3/4), a velocity, acceleration
    or the TCP cap is exceeded by more than 1%. toppra holds them at the gridpoints only."""
    g, x, u = data.gridpoints, data.sd_vec ** 2, data.sdd_vec
    frac = np.array([0.25, 0.5, 0.75])
    si = (g[:-1, None] + np.diff(g)[:, None] * frac).ravel()
    xi = (x[:-1, None] + np.diff(x)[:, None] * frac).ravel()
    ui = np.repeat(u, len(frac))
    d1, d2 = path(si, 1), path(si, 2)
    a = np.abs(d1 * ui[:, None] + d2 * xi[:, None]) / acc
    axes = np.r_[0:6, 10:d1.shape[1]]                                         # joints and the track
    v = np.abs(d1[:, axes]) * np.sqrt(xi)[:, None] / vel[axes]
    tcp = np.linalg.norm(d1[:, 6:9], axis=1) * np.sqrt(xi) / cap_m_s
    worst = np.maximum.reduce([np.delete(a, 9, axis=1).max(1), v.max(1), tcp])
    return (worst > 1.01).reshape(-1, len(frac)).any(1)


def time_move(cell: CellConfig, joints_deg: np.ndarray, track_mm: np.ndarray, speed_mm_s: float):
    """toppra on one rest-to-rest move (joints (m, 6) deg, track positions (m,) mm). Returns a function
    t -> (joints_deg, track_mm, tcp_cell_mm, speed_mm_s, u_m), the duration (s) and u_m (m,), the TCP arc length (m)
    at each given sample (to find where a stretch of the move starts and ends). The path parameter s grows smoothly
    with the TCP travel (m) and the joint travel (0.05 m per radian), so that every sample advances it and it has no
    kinks (a kink would be a corner for the spline). Gridpoints: GRID_DENSITY per grid_mm, more where joints turn
    fast (at least one per GRID_JOINT_DEG), and more again where a limit is exceeded between gridpoints."""
    with_track = cell.track is not None
    xyz = cell.tcp_poses(joints_deg, track_mm)[:, :3, 3] / 1000.0                   # m, cell frame
    q = np.radians(joints_deg)
    ds = np.hypot(np.linalg.norm(np.diff(xyz, axis=0), axis=1), 0.05 * np.linalg.norm(np.diff(q, axis=0), axis=1))
    if with_track:
        ds = np.hypot(ds, np.diff(track_mm) / 1000.0)
    keep = np.r_[True, ds > 1e-7]
    if keep.sum() < 2:
        return hold(cell, joints_deg[0], float(track_mm[0])), 0.0, np.zeros(len(joints_deg))
    q, xyz, tr = q[keep], xyz[keep], np.asarray(track_mm, float)[keep] / 1000.0
    s = np.r_[0.0, np.cumsum(ds[keep[1:]])]
    # Arc length u of the TCP spline, integrated on 8 sub-steps per interval.
    fine = np.r_[(s[:-1, None] + np.diff(s)[:, None] * np.arange(8) / 8).ravel(), s[-1]]
    du = np.linalg.norm(np.diff(CubicSpline(s, xyz)(fine), axis=0), axis=1)
    u = np.r_[0.0, np.cumsum(du)][::8]
    channels = [q, xyz, u[:, None]] + ([tr[:, None]] if with_track else [])
    path = ta.SplineInterpolator(s, np.concatenate(channels, axis=1))
    big = 1e3
    vel = np.concatenate([np.radians(np.asarray(cell.robot.velocity_deg_s)), [big] * 4,
                          [cell.track.velocity_mm_s / 1000.0] if with_track else []])
    acc = np.concatenate([np.radians(np.asarray(cell.robot.acceleration_deg_s2)),
                          [cell.motion.cartesian_accel_mm_s2 / 1000.0] * 3, [big],
                          [cell.track.acceleration_mm_s2 / 1000.0] if with_track else []])
    cap = speed_mm_s / 1000.0
    per_knot = np.maximum(np.ceil(np.diff(s) * 1000.0 * GRID_DENSITY / cell.motion.grid_mm),
                          np.ceil(np.degrees(np.abs(np.diff(q, axis=0)).max(1)) / GRID_JOINT_DEG)).astype(int)
    grid = _subdivide(s, np.maximum(per_knot, 1))
    for attempt in range(REFINE_ROUNDS + 1):
        algo, traj = _toppra(path, grid, vel, acc, cap)
        if traj is None:
            raise RuntimeError(f"toppra found no feasible timing for a {s[-1] * 1000:.0f} mm move")
        over = _overshoot(path, algo.problem_data, vel, acc, cap)
        if not over.any() or attempt == REFINE_ROUNDS:
            break
        grid = _subdivide(grid, np.where(over, 4, 1))
    u_given = u[np.cumsum(keep) - 1]
    fixed_track = float(track_mm[0])

    def sample(t):
        t = np.clip(t, 0.0, traj.duration)
        pos, vel_ = traj(t), traj(t, 1)
        track = pos[:, 10] * 1000.0 if with_track else np.full(len(t), fixed_track)
        return (np.degrees(pos[:, :6]), track, pos[:, 6:9] * 1000.0, np.linalg.norm(vel_[:, 6:9], axis=1) * 1000.0,
                pos[:, 9])

    return sample, float(traj.duration), u_given
