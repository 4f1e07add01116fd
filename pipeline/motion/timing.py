"""Timing: one rest-to-rest move at a time, on a path of [6 joints, TCP x, y, z, TCP travel u, (track)] (robot-cell
reference section 4). Painting moves with toppra: velocity limits on the joints (and the track) and on u (the TCP
speed cap; the u bound is scaled per gridpoint so that the cap holds exactly there), acceleration limits on the
joints (the track) and on x, y, z (Cartesian acceleration, per axis of the cell frame), gridpoints every grid_mm
and every degree of joint motion, refined where a limit is exceeded between gridpoints. Approach, retract and
air moves with a compiled profile under the same limits (_profile), each limit held on its own; a joint move (air)
has no Cartesian acceleration limit, as on a controller.
"""
from __future__ import annotations

import functools
import logging
import math

import numba
import numpy as np
import toppra as ta
import toppra.algorithm as talgo
import toppra.constraint as tcon

from ..robot.body import fill_steps
from ..robot.cell import CellConfig

logging.getLogger("toppra").setLevel(logging.ERROR)

# toppra holds the limits at its gridpoints only; between them, joint accelerations overshot by 25-40% at raster
# corners and near the wrist singularity (measured on the cuboid bench and a real container mesh). So: GRID_DENSITY
# gridpoints per grid_mm of path, at least one per GRID_JOINT_DEG of joint motion, and intervals where a limit is
# still exceeded between gridpoints are split in 4 and toppra rerun, up to REFINE_ROUNDS times. (Twice as many
# gridpoints everywhere, 2 per grid_mm and one per 0.5 deg, gave 0.0-0.8 % shorter cycles for twice toppra's time.)
GRID_DENSITY = 1
GRID_JOINT_DEG = 1.0
REFINE_ROUNDS = 3
PROFILE_MARGIN = 0.97      # _profile's limits hold at gridpoints; this keeps them between gridpoints too
CURVATURE_SHARES = (0.1, 0.3, 0.5, 0.7, 0.9)   # _profile: shares of an acceleration limit left to the curvature


def hold(cell: CellConfig, q_deg: np.ndarray, track_mm: float = 0.0):
    """t -> (joints_deg, track_mm, tcp_cell_mm, speed_mm_s) of the robot standing still at q_deg."""
    xyz = cell.tcp_poses(q_deg, [track_mm])[0, :3, 3]
    return lambda t: (np.tile(q_deg, (len(t), 1)), np.full(len(t), track_mm), np.tile(xyz, (len(t), 1)),
                      np.zeros(len(t)))


def _subdivide(points: np.ndarray, parts: np.ndarray) -> np.ndarray:
    """Split interval i of the increasing points (n,) into parts[i] (n - 1,) equal pieces."""
    k = np.repeat(np.arange(len(parts)), parts)
    sub = np.arange(len(k)) - np.repeat(np.cumsum(parts) - parts, parts)
    out = np.r_[points[k] + np.diff(points)[k] * sub / parts[k], points[-1]]
    return out if len(out) >= 3 else np.linspace(points[0], points[-1], 3)


class _SpeedBound(tcon.JointVelocityConstraintVarying):
    """Velocity limits given as the bound they put on (ds/dt)^2 at each gridpoint of the solve, x_max (G,): the
    same constraint as toppra's JointVelocityConstraintVarying, without a call per gridpoint."""

    def __init__(self, x_max: np.ndarray, vel: np.ndarray):
        super().__init__(lambda s: np.stack([-vel, vel], 1))
        self._x_max = np.minimum(x_max, 1e16)

    def compute_constraint_params(self, path, gridpoints):
        assert len(gridpoints) == len(self._x_max)
        return None, None, None, None, None, None, np.stack([np.zeros_like(self._x_max), self._x_max], 1)


@functools.lru_cache(maxsize=16)
def _acceleration_bound(acc: tuple) -> tcon.JointAccelerationConstraint:
    """toppra's acceleration constraint for symmetric limits acc, made once (it formats its limits into a text)."""
    acc = np.asarray(acc)
    return tcon.JointAccelerationConstraint(np.stack([-acc, acc], 1))


def _toppra(path, grid: np.ndarray, vel: np.ndarray, acc: np.ndarray, cap_m_s: np.ndarray):
    """One toppra solve on the 10-channel path. Velocity limits per gridpoint: the joints' own, none on x, y, z,
    and on u the bound that makes |d xyz/dt| = |xyz'(s)| ds/dt <= cap exactly at each gridpoint
    (u' ds/dt <= cap u' / |xyz'|); cap_m_s (G,) per gridpoint. Returns toppra's problem data (gridpoints, sd_vec),
    None if infeasible."""
    rate = path(grid, 1)
    tcp_rate = np.linalg.norm(rate[:, 6:9], axis=1)
    vlim = np.tile(vel, (len(grid), 1))
    vlim[:, 9] = np.where(tcp_rate > 1e-9, cap_m_s * np.abs(rate[:, 9]) / np.maximum(tcp_rate, 1e-9), vel[9])
    vlim[:, 9] = np.maximum(vlim[:, 9], 1e-9)
    with np.errstate(divide="ignore", over="ignore"):
        x_max = np.where(np.abs(rate) > 0, (vlim / np.abs(rate)) ** 2, np.inf).min(1)
    algo = talgo.TOPPRA([_SpeedBound(x_max, vel), _acceleration_bound(tuple(acc))],
                        path, gridpoints=grid, solver_wrapper="seidel")
    algo.compute_parameterization(0.0, 0.0)
    data = algo.problem_data
    return data if data.return_code == talgo.ParameterizationReturnCode.Ok else None


def _overshoot(path, data, vel: np.ndarray, acc: np.ndarray, cap_at) -> np.ndarray:
    """(G - 1,) bool: grid intervals where, between the gridpoints (at 1/4, 1/2, 3/4), a velocity, acceleration
    or the TCP cap (cap_at: s -> m/s) is exceeded by more than 1%. toppra holds them at the gridpoints only."""
    g, x, u = data.gridpoints, data.sd_vec ** 2, data.sdd_vec
    frac = np.array([0.25, 0.5, 0.75])
    si = (g[:-1, None] + np.diff(g)[:, None] * frac).ravel()
    xi = (x[:-1, None] + np.diff(x)[:, None] * frac).ravel()
    ui = np.repeat(u, len(frac))
    d1, d2 = path(si, 1), path(si, 2)
    a = np.abs(d1 * ui[:, None] + d2 * xi[:, None]) / acc
    axes = np.r_[0:6, 10:d1.shape[1]]                                         # joints and the track
    v = np.abs(d1[:, axes]) * np.sqrt(xi)[:, None] / vel[axes]
    tcp = np.linalg.norm(d1[:, 6:9], axis=1) * np.sqrt(xi) / cap_at(si)
    worst = np.maximum.reduce([np.delete(a, 9, axis=1).max(1), v.max(1), tcp])
    return (worst > 1.01).reshape(-1, len(frac)).any(1)


class _SplinePath(ta.interpolator.AbstractGeometricPath):
    """The channels (m, k) over s (m,) as a spline toppra can time: cubic (not-a-knot, as toppra's own
    SplineInterpolator), or shape-preserving (PCHIP: between two samples a channel stays between their values, so
    the timed postures do not swing out of the ones the reach and clearance checks passed; a cubic spline overshoots
    where the steps are uneven, e.g. the wrist near its singularity)."""

    def __init__(self, s: np.ndarray, channels: np.ndarray, monotone: bool = False):
        from scipy.interpolate import CubicSpline, PchipInterpolator, make_interp_spline

        if monotone:
            self._f = PchipInterpolator(s, channels, axis=0)
        else:   # the same not-a-knot spline as CubicSpline, built in half the time; CubicSpline for < 4 samples
            self._f = make_interp_spline(s, channels, k=3, axis=0) if len(s) >= 4 else CubicSpline(s, channels, axis=0)
        self._interval = np.array([s[0], s[-1]])
        self._dof = channels.shape[1]

    def __call__(self, path_positions, order: int = 0) -> np.ndarray:
        return self._f(path_positions, order)

    @property
    def dof(self) -> int:
        return self._dof

    @property
    def path_interval(self):
        return self._interval


@functools.lru_cache(maxsize=16)
def _limits(cell: CellConfig, linear: bool) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration limits per channel of a _TimingPath (rad, m; read-only): the joints' own, the
    Cartesian acceleration on x, y, z (on a linear move; none on a joint move), none (a large value) on the
    others, the track's."""
    big = 1e3
    track = cell.track is not None
    vel = np.concatenate([np.radians(np.asarray(cell.robot.velocity_deg_s)), [big] * 4,
                          [cell.track.velocity_mm_s / 1000.0] if track else []])
    acc = np.concatenate([np.radians(np.asarray(cell.robot.acceleration_deg_s2)),
                          [cell.motion.cartesian_accel_mm_s2 / 1000.0 if linear else big] * 3, [big],
                          [cell.track.acceleration_mm_s2 / 1000.0] if track else []])
    vel.flags.writeable = acc.flags.writeable = False
    return vel, acc


class _TimingPath:
    """One move as a path for timing: the spline (cubic, or monotone) of [6 joints, TCP x, y, z, TCP travel u,
    (track)] over the path parameter s, its limits per channel and the TCP cap: one speed, or one per given
    sample (m,) (a painting move whose speed is modulated), linear in s between them."""

    def __init__(self, cell: CellConfig, joints_deg: np.ndarray, track_mm: np.ndarray,
                 speed_mm_s: float | np.ndarray, monotone: bool = False, linear: bool = True):
        self.with_track = cell.track is not None
        self.fixed_track = float(track_mm[0])
        joints_deg, track_mm, given = fill_steps(joints_deg, track_mm)    # through the postures the checks passed
        xyz = cell.tcp_poses(joints_deg, track_mm)[:, :3, 3] / 1000.0                   # m, cell frame
        q = np.radians(joints_deg)
        ds = np.hypot(np.linalg.norm(np.diff(xyz, axis=0), axis=1), 0.05 * np.linalg.norm(np.diff(q, axis=0), axis=1))
        if self.with_track:
            ds = np.hypot(ds, np.diff(track_mm) / 1000.0)
        keep = np.r_[True, ds > 1e-7]
        self.still = keep.sum() < 2
        if self.still:
            return
        q, xyz, tr = q[keep], xyz[keep], np.asarray(track_mm, float)[keep] / 1000.0
        s = np.r_[0.0, np.cumsum(ds[keep[1:]])]
        # TCP travel u along the samples (chords: they are at most grid_mm apart); the u channel's spline passes
        # through it, and the cap on u' / |xyz'| holds whatever u is.
        u = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(xyz, axis=0), axis=1))]
        channels = [q, xyz, u[:, None]] + ([tr[:, None]] if self.with_track else [])
        self.s = s
        self.path = _SplinePath(s, np.concatenate(channels, axis=1), monotone)
        self.vel, self.acc = _limits(cell, linear)
        self.s_given = s[np.cumsum(keep) - 1][given]
        caps = np.broadcast_to(np.asarray(speed_mm_s, float) / 1000.0, (len(given),))
        self.cap = float(caps.max())
        self._cap_s = (self.s_given, caps)
        # (TCP travel, not s: s also counts joint travel, which would add a gridpoint to nearly every 10 mm step)
        per_knot = np.maximum(np.ceil(np.diff(u) * 1000.0 * GRID_DENSITY / cell.motion.grid_mm - 1e-6),
                              np.ceil(np.degrees(np.abs(np.diff(q, axis=0)).max(1)) / GRID_JOINT_DEG)).astype(int)
        self.grid = _subdivide(s, np.maximum(per_knot, 1))

    def cap_at(self, s: np.ndarray) -> np.ndarray:
        """The TCP cap (m/s) at path parameters s."""
        return np.interp(s, *self._cap_s)

    def sampler(self, channels_of_t, duration: float):
        """t -> (joints_deg, track_mm, tcp_cell_mm, speed_mm_s), given t -> the channels and their rates."""
        def sample(t):
            t = np.clip(t, 0.0, duration)
            pos, rate = channels_of_t(t)
            track = pos[:, 10] * 1000.0 if self.with_track else np.full(len(t), self.fixed_track)
            return np.degrees(pos[:, :6]), track, pos[:, 6:9] * 1000.0, np.linalg.norm(rate[:, 6:9], axis=1) * 1000.0
        return sample


def time_move(cell: CellConfig, joints_deg: np.ndarray, track_mm: np.ndarray, speed_mm_s: float | np.ndarray,
              optimal: bool = True, monotone: bool = False, linear: bool = True):
    """Time one rest-to-rest move (joints (m, 6) deg, track positions (m,) mm) under a TCP speed cap (one, or one
    per sample (m,): toppra holds it at each gridpoint, linear between the samples). Returns a function
    t -> (joints_deg, track_mm, tcp_cell_mm, speed_mm_s), the duration (s) and t_at (m,), the time (s) at which each
    given sample is passed (where a stretch of the move starts and ends). The path parameter s grows smoothly
    with the TCP travel (m) and the joint travel (0.05 m per radian), so that every sample advances it and it has no
    kinks (a kink would be a corner for the spline).

    optimal: toppra's time-optimal profile (painting moves: the TCP holds the cap wherever the joints allow), on
    gridpoints GRID_DENSITY per grid_mm, more where joints turn fast (at least one per GRID_JOINT_DEG), and more
    again where a limit is exceeded between gridpoints. Otherwise _profile on the same gridpoints (approach,
    retract, air moves: a little slower than optimal where acceleration binds, at a fraction of a toppra solve).
    monotone: through a shape-preserving spline (_SplinePath), for a move whose cubic spline swings the robot
    into the part between its samples; a little slower where the joints turn unevenly. linear: a Cartesian move
    (painting, approach, retract, a lift off the part), whose TCP acceleration the cell's cartesian_accel_mm_s2
    holds; else a joint move, at the joints' own accelerations as a controller runs one (MoveJ, PTP, J)."""
    mv = _TimingPath(cell, joints_deg, track_mm, speed_mm_s, monotone, linear)
    if mv.still:
        return hold(cell, joints_deg[0], float(track_mm[0])), 0.0, np.zeros(len(joints_deg))
    if not optimal:
        return _profile(mv)
    grid = mv.grid
    for attempt in range(REFINE_ROUNDS + 1):
        data = _toppra(mv.path, grid, mv.vel, mv.acc, mv.cap_at(grid))
        if data is None:
            raise RuntimeError(f"toppra found no feasible timing for a {mv.s[-1] * 1000:.0f} mm move")
        over = _overshoot(mv.path, data, mv.vel, mv.acc, mv.cap_at)
        if not over.any() or attempt == REFINE_ROUNDS:
            break
        grid = _subdivide(grid, np.where(over, 4, 1))
    return _const_accel(mv, data.gridpoints, data.sd_vec)


def _const_accel(mv: _TimingPath, grid: np.ndarray, sd: np.ndarray):
    """The timed move of a speed profile: path speeds sd (G,) at the gridpoints (G,), constant path acceleration
    between them (as toppra's ParametrizeConstAccel). Returns (sampler, duration, t_at) as time_move."""
    sd = np.maximum(sd, 0.0)
    x, step = sd ** 2, np.diff(grid)
    sdd = (x[1:] - x[:-1]) / (2 * step)
    t_grid = np.r_[0.0, np.cumsum(2 * step / np.maximum(sd[:-1] + sd[1:], 1e-12))]
    duration = float(t_grid[-1])
    # the time each given sample is passed: s - g = sd tau + sdd tau^2 / 2 solved for tau >= 0 within its interval
    k = np.clip(np.searchsorted(grid, mv.s_given, side="right") - 1, 0, len(step) - 1)
    ahead = np.maximum(mv.s_given - grid[k], 0.0)
    root = np.sqrt(np.maximum(sd[k] ** 2 + 2 * sdd[k] * ahead, 0.0))
    t_at = t_grid[k] + np.where(ahead > 0, 2 * ahead / np.maximum(sd[k] + root, 1e-12), 0.0)

    def channels(t):
        i = np.clip(np.searchsorted(t_grid, t, side="right") - 1, 0, len(step) - 1)
        tau = t - t_grid[i]
        s = np.clip(grid[i] + sd[i] * tau + 0.5 * sdd[i] * tau ** 2, grid[0], grid[-1])
        rate = np.maximum(sd[i] + sdd[i] * tau, 0.0)
        return mv.path(s), mv.path(s, 1) * rate[:, None]

    return mv.sampler(channels, duration), duration, np.minimum(t_at, duration)


def _profile(mv: _TimingPath):
    """A rest-to-rest profile under limits that each hold on their own (no LP): at every gridpoint the speed keeps
    every velocity within its limit and the TCP within its cap while using at most a share of each acceleration
    limit on the path's curvature, and the acceleration along the path uses the rest; the fastest speed profile
    under both follows from one forward and one backward pass, constant acceleration between gridpoints as in
    toppra's ParametrizeConstAccel. The fastest over CURVATURE_SHARES is kept."""
    g = mv.grid
    d1 = mv.path(g, 1)
    n = d1.shape[1]
    sd = _profile_speeds(np.diff(g), np.abs(d1), np.abs(mv.path(g, 2)), np.linalg.norm(d1[:, 6:9], axis=1), mv.vel,
                         mv.acc, mv.cap, np.delete(np.arange(n), [6, 7, 8, 9]), np.delete(np.arange(n), 9),
                         np.asarray(CURVATURE_SHARES), PROFILE_MARGIN)
    return _const_accel(mv, g, sd)


@numba.njit(cache=True, nogil=True)
def _profile_speeds(step, d1, d2, tcp, vel, acc, cap, axes, acc_axes, shares, margin):
    """_profile's speeds sd (G,) at the gridpoints, given the steps between them (G - 1,), the path's first and
    second derivatives |d1|, |d2| (G, k), the TCP's rate (G,), the limits per channel, the TCP cap, the channels
    with a velocity limit (axes) and with an acceleration limit (acc_axes); margin keeps each limit between
    gridpoints too."""
    G = len(tcp)
    sd_vel = np.empty(G)
    for i in range(G):
        v = cap / tcp[i] if tcp[i] > 0 else np.inf
        for j in axes:
            if d1[i, j] > 0:
                v = min(v, vel[j] / d1[i, j])
        sd_vel[i] = v
    x, a, fwd, bwd, sd = np.empty(G), np.empty(G), np.empty(G), np.empty(G), np.empty(G)
    best, best_t = np.zeros(G), np.inf
    for share in shares:
        for i in range(G):
            curv = np.inf                                  # the speed that uses `share` of a limit on curvature
            for j in acc_axes:
                if d2[i, j] > 0:
                    curv = min(curv, math.sqrt(share * acc[j] / d2[i, j]))
            x[i] = (margin * min(sd_vel[i], curv)) ** 2    # bound on (ds/dt)^2
            along = np.inf                                 # the path acceleration the rest of each limit allows
            for j in acc_axes:
                if d1[i, j] > 0:
                    along = min(along, (acc[j] - d2[i, j] * x[i]) / d1[i, j])
            a[i] = margin * along
        x[0] = x[G - 1] = 0.0
        fwd[0] = x[0]
        for i in range(1, G):
            fwd[i] = min(x[i], fwd[i - 1] + 2 * min(a[i - 1], a[i]) * step[i - 1])
        bwd[G - 1] = x[G - 1]
        for i in range(G - 2, -1, -1):
            bwd[i] = min(x[i], bwd[i + 1] + 2 * min(a[i], a[i + 1]) * step[i])
        for i in range(G):
            sd[i] = math.sqrt(max(min(fwd[i], bwd[i]), 0.0))
        t = 0.0
        for i in range(G - 1):
            t += 2 * step[i] / max(sd[i] + sd[i + 1], 1e-12)
        if t < best_t:
            best_t = t
            best[:] = sd
    return best
