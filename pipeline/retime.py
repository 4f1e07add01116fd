"""The `retime` stage: reached paths -> a timed robot trajectory with spray on/off, air moves and part re-presentation.

Motion plan: start at the cell's home posture; for each painting stroke an approach along the spray axis, the stroke
with the gun on, a retract back along the spray axis, and an air move (gun off) to the next approach. Paths run grouped
by presentation in ascending order (one turntable index per presentation used); before a presentation change the
robot parks at home and the program waits `index_time_s`. The end is home again.

Geometry: strokes follow the densified joint solutions of `reach` (TCP linear between poses, orientation slerp, every
grid_mm), split where reach found the motion broken; approach and retract lines are Cartesian too, solved with IK and
tracked from the stroke's end postures; air moves are linear in joint space. The gun nozzle (standoff_mm behind the
TCP) must stay out of the part mesh on air moves: a joint move that would cross the surface is replaced by a lifted
route (back off along the spray axis out of the part's bounding box grown by clearance_mm, go around it through
via postures on that box, or else through the home posture, come in along the next spray axis), or else reported.
The final samples are checked again, painting ones included.

Timing: every move is retimed with toppra on a 10-channel path [6 joints, TCP x, y, z, arc length u] (robot-cell
reference section 4): velocity limits on the joints and on u (the TCP speed cap: paint, approach or air speed; the
u bound is scaled per gridpoint so that the cap holds exactly there), acceleration limits on the joints and on
x, y, z (Cartesian acceleration, per base axis), gridpoints every grid_mm / 2 and every degree of joint motion.
Each move starts and ends at rest. Samples are taken at most sample_dt_s apart and at every move's end points.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import toppra as ta
import toppra.algorithm as talgo
import toppra.constraint as tcon
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from .paths import Paths
from .reach import MAX_STEP_DEG, Reach, densify
from .robot.cell import CellConfig
from .robot.opw import inverse

logging.getLogger("toppra").setLevel(logging.ERROR)

AIR_JOINT_STEP_DEG = 1.0   # joint step of the joint-space sampling of air moves
# toppra holds the limits at its gridpoints only; between them, joint accelerations overshot by 25-40% at raster
# corners and near the wrist singularity (measured on the cuboid bench and a real container mesh). So: GRID_DENSITY
# gridpoints per grid_mm of path, at least one per GRID_JOINT_DEG of joint motion, and intervals where a limit is
# still exceeded between gridpoints are split in 4 and toppra rerun, up to REFINE_ROUNDS times.
GRID_DENSITY = 2
GRID_JOINT_DEG = 0.5
REFINE_ROUNDS = 3
SPEED_TOLERANCE = 1.01     # verify(): allowed TCP overshoot of the cap on painting samples
JOINT_TOLERANCE = 1.01     # verify(): allowed joint velocity overshoot
ACCEL_TOLERANCE = 1.05     # verify(): allowed joint acceleration overshoot (finite differences of sampled data)


@dataclass(frozen=True)
class Trajectory:
    """A timed program for one part. All arrays run over the n samples.

    time_s:         (n,) increasing, steps <= the cell's sample_dt_s.
    path_id:        (n,) int path being painted, -1 on approach, retract, air moves and waits.
    positions_mm:   (n, 3) TCP (deposition point) in the part frame of the sample's presentation.
    approach:       (n, 3) unit spray direction in the same frame.
    speed_mm_s:     (n,) TCP speed.
    spray:          (n,) bool, gun on (only on painting samples).
    presentation:   (n,) int presentation of the part.
    presentation_change: (n,) bool, True where the part must be re-presented (turntable index, change of station):
                    the first sample and the first sample of each wait; the program prints the index there.
    joints_deg:     (n, 6) robot joints.
    tcp_pose_base:  (n, 4, 4) TCP pose in the robot base frame (z = spray direction), from the joints.
    problems:       what could not be done as asked (split strokes, shortened approaches, air moves through the part).
    track_mm:       (n,) position of the robot on its linear track (7th axis); zeros in a cell without a track.
    """

    time_s: np.ndarray
    path_id: np.ndarray
    positions_mm: np.ndarray
    approach: np.ndarray
    speed_mm_s: np.ndarray
    spray: np.ndarray
    presentation: np.ndarray
    presentation_change: np.ndarray
    joints_deg: np.ndarray
    tcp_pose_base: np.ndarray
    problems: tuple[str, ...]
    track_mm: np.ndarray = None  # type: ignore[assignment]  # None -> zeros (no track)

    def __post_init__(self):
        if self.track_mm is None:
            object.__setattr__(self, "track_mm", np.zeros(len(self.time_s)))

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1]) if len(self.time_s) else 0.0


@dataclass
class _Move:
    """One rest-to-rest move before timing: joints (m, 6) deg sampled densely along it (one posture for a wait)."""

    kind: str           # "paint", "approach", "retract", "air", "wait"
    joints_deg: np.ndarray
    path_id: int
    presentation: int
    speed_mm_s: float
    wait_s: float = 0.0


# ---- geometry helpers ------------------------------------------------------------------------------------------

def _translate_z(T: np.ndarray, d_mm: float) -> np.ndarray:
    out = T.copy()
    out[:3, 3] = T[:3, 3] + d_mm * T[:3, 2]
    return out


def _track(cands_deg: np.ndarray, q0: np.ndarray, limits: np.ndarray) -> tuple[np.ndarray, int]:
    """Follow IK solutions (m, 8, 6) from q0 (the solution nearest the previous sample, each joint taken in its
    +-360 representation nearest the previous value). Returns (m, 6) joints and the number of samples tracked
    before the first one with no solution within limits or a step above MAX_STEP_DEG (m when all are fine)."""
    out = np.empty((len(cands_deg), 6))
    prev = np.asarray(q0, float)
    for i, c in enumerate(cands_deg):
        d = c - prev
        d -= 360.0 * np.round(d / 360.0)
        q = prev + d
        ok = ~np.isnan(q).any(1) & (q >= limits[:, 0]).all(1) & (q <= limits[:, 1]).all(1)
        if not ok.any():
            return out, i
        step = np.where(ok, np.abs(d).max(1), np.inf)
        best = int(np.argmin(step))
        if step[best] > MAX_STEP_DEG:
            return out, i
        prev = out[i] = q[best]
    return out, len(cands_deg)


def _line(cell: CellConfig, q0: np.ndarray, T0: np.ndarray, T1: np.ndarray) -> np.ndarray:
    """Joints (m, 6) of a Cartesian TCP line T0 -> T1 tracked from q0; as far as the robot gets (>= 1 sample)."""
    pos, rot, _, _ = densify(np.stack([T0[:3, 3], T1[:3, 3]]), np.stack([T0[:3, :3], T1[:3, :3]]), np.zeros(2),
                             cell.motion.grid_mm)
    poses = np.repeat(np.eye(4)[None], len(pos), axis=0)
    poses[:, :3, :3], poses[:, :3, 3] = rot, pos
    cands = np.degrees(inverse(cell.robot, poses @ np.linalg.inv(cell.flange_to_tcp())))
    cands[0] = q0  # start exactly at q0
    joints, n_ok = _track(cands, q0, cell.robot.limits_deg)
    return joints[:max(1, n_ok)]


def _off_line(cell: CellConfig, q: np.ndarray, distance_mm: float, path: int, what: str, problems: list):
    """Joints (m, 6) backing off distance_mm along the spray axis from posture q (as far as the robot gets)."""
    if distance_mm <= 0:
        return q[None]
    T = cell.tcp_poses(q)[0]
    line = _line(cell, q, T, _translate_z(T, -distance_mm))
    got = float(np.linalg.norm(cell.tcp_poses(line[-1])[0, :3, 3] - T[:3, 3]))
    if got < distance_mm - 1.0:
        problems.append(f"path {path}: {what} shortened to {got:.0f} mm of {distance_mm:g} mm (robot limits)")
    return line


def _joint_move(cell: CellConfig, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """(m, 6) joint-space line qa -> qb, sampled every AIR_JOINT_STEP_DEG and about every grid_mm of TCP travel."""
    da = np.linalg.norm(cell.tcp_poses(qa)[0, :3, 3] - cell.tcp_poses(qb)[0, :3, 3])
    n = max(2, int(np.ceil(np.abs(qb - qa).max() / AIR_JOINT_STEP_DEG)) + 1, int(np.ceil(da / cell.motion.grid_mm)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return qa + t * (qb - qa)


class _Clearance:
    """Nozzle-in-part tests against the part mesh (part frame): segment crossings by ray casts, plus inside tests
    when the mesh is watertight. Without a mesh nothing collides."""

    def __init__(self, mesh, cell: CellConfig, part_to_base: np.ndarray):
        self.mesh = mesh
        self.cell = cell
        self.base_to_part = np.linalg.inv(part_to_base)
        lo, hi = mesh.bounds if mesh is not None else (np.zeros(3), np.zeros(3))
        self.lo = lo - cell.motion.clearance_mm                 # the part's bounding box grown by the clearance
        self.hi = hi + cell.motion.clearance_mm
        self.centre = (lo + hi) / 2

    def exit_distance(self, point: np.ndarray, direction: np.ndarray) -> float:
        """How far from `point` along unit `direction` the grown bounding box is left (0 if outside)."""
        if (point <= self.lo).any() or (point >= self.hi).any():
            return 0.0
        with np.errstate(divide="ignore"):
            t = np.where(direction > 0, (self.hi - point) / direction,
                         np.where(direction < 0, (self.lo - point) / direction, np.inf))
        return float(t.min())

    def push_out(self, point: np.ndarray) -> np.ndarray:
        """`point` moved away from the box centre onto the grown bounding box (unchanged if already outside)."""
        rel = point - self.centre
        dist = np.linalg.norm(rel)
        e = rel / dist if dist > 1e-6 else np.array([0.0, 0.0, 1.0])
        surface = self.exit_distance(self.centre, e)
        return point if dist >= surface else self.centre + surface * e

    def nozzles(self, joints_deg: np.ndarray, presentation: int) -> np.ndarray:
        """(m, 6) -> (m, 3) nozzle positions in the part frame."""
        p = self.cell.nozzle_positions(joints_deg)
        T = self.base_to_part[presentation]
        return p @ T[:3, :3].T + T[:3, 3]

    def hits(self, points: np.ndarray) -> np.ndarray:
        """(m, 3) polyline in the part frame -> (m,) bool: point inside, or the segment ending there crosses."""
        bad = np.zeros(len(points), bool)
        if self.mesh is None or len(points) == 0:
            return bad
        if self.mesh.is_watertight:
            bad |= self.mesh.contains(points)
        if len(points) > 1:
            d = np.diff(points, axis=0)
            length = np.linalg.norm(d, axis=1)
            use = length > 1e-9
            if use.any():
                org, dirs = points[:-1][use], d[use] / length[use, None]
                loc, ray, _ = self.mesh.ray.intersects_location(org, dirs, multiple_hits=False)
                if len(ray):
                    crossing = np.linalg.norm(loc - org[ray], axis=1) <= length[use][ray]
                    bad[1:][np.flatnonzero(use)[ray[crossing]]] = True
        return bad

    def move_hits(self, joints_deg: np.ndarray, presentation: int) -> bool:
        return bool(self.hits(self.nozzles(joints_deg, presentation)).any())


def _lift(cell: CellConfig, clear: _Clearance, q: np.ndarray, presentation: int) -> np.ndarray:
    """Cartesian back-off along the spray axis from posture q until the nozzle leaves the part's grown bounding box
    (or the robot cannot go further). Returns the line's joints (m, 6)."""
    T = cell.tcp_poses(q)[0]
    nozzle = clear.nozzles(q[None], presentation)[0]
    back = -(clear.base_to_part[presentation][:3, :3] @ T[:3, 2])
    t = clear.exit_distance(nozzle, back)
    return _line(cell, q, T, _translate_z(T, -t)) if t > 0 else q[None]


def _via(cell: CellConfig, clear: _Clearance, qa: np.ndarray, qb: np.ndarray, presentation: int):
    """A posture halfway between qa and qb with the nozzle pushed out onto the part's grown bounding box, or None."""
    Ta, Tb = cell.tcp_poses(qa)[0], cell.tcp_poses(qb)[0]
    na, nb = clear.nozzles(np.stack([qa, qb]), presentation)
    nozzle_part = clear.push_out((na + nb) / 2)
    P = np.linalg.inv(clear.base_to_part[presentation])
    nozzle_base = P[:3, :3] @ nozzle_part + P[:3, 3]
    rel = Rotation.from_matrix(Ta[:3, :3].T @ Tb[:3, :3]).as_rotvec()
    R = Ta[:3, :3] @ Rotation.from_rotvec(rel / 2).as_matrix()
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = nozzle_base + cell.tool.standoff_mm * R[:, 2]
    cands = np.degrees(inverse(cell.robot, (T @ np.linalg.inv(cell.flange_to_tcp()))[None]))[0]
    ref = (qa + qb) / 2
    d = cands - ref
    d -= 360.0 * np.round(d / 360.0)
    q = ref + d
    lim = cell.robot.limits_deg
    ok = ~np.isnan(q).any(1) & (q >= lim[:, 0]).all(1) & (q <= lim[:, 1]).all(1)
    if not ok.any():
        return None
    return q[int(np.argmin(np.where(ok, np.abs(d).max(1), np.inf)))]


def _around(cell, clear, qa, qb, presentation, depth=3) -> list[np.ndarray] | None:
    """Joint moves qa -> qb through via postures on the grown bounding box until clear; None if none is found."""
    direct = _joint_move(cell, qa, qb)
    if not clear.move_hits(direct, presentation):
        return [direct]
    if depth == 0:
        return None
    qm = _via(cell, clear, qa, qb, presentation)
    if qm is None:
        return None
    first = _around(cell, clear, qa, qm, presentation, depth - 1)
    second = _around(cell, clear, qm, qb, presentation, depth - 1) if first is not None else None
    return None if second is None else first + second


def _via_home(cell, clear, qa, qb, home, presentation) -> list[np.ndarray] | None:
    """qa -> home -> qb, each half around the part as in _around (home is where the robot parks, clear of it)."""
    first = _around(cell, clear, qa, home, presentation)
    second = _around(cell, clear, home, qb, presentation) if first is not None else None
    return None if second is None else first + second


def _air(cell: CellConfig, clear: _Clearance, qa: np.ndarray, qb: np.ndarray, presentation: int,
         problems: list, what: str) -> list[np.ndarray]:
    """Air move qa -> qb that keeps the nozzle out of the part (see module docstring), as a list of legs (m_i, 6);
    the robot stops between legs, so each leg is timed on its own and no corner is cut."""
    direct = _joint_move(cell, qa, qb)
    if not clear.move_hits(direct, presentation):
        return [direct]
    up_a = _lift(cell, clear, qa, presentation)
    up_b = _lift(cell, clear, qb, presentation)[::-1]
    home = np.asarray(cell.home_deg, float)
    for middle in (lambda: _around(cell, clear, up_a[-1], up_b[0], presentation),
                   lambda: _via_home(cell, clear, up_a[-1], up_b[0], home, presentation)):
        legs = middle()
        if legs is not None:
            legs = [leg for leg in [up_a, *legs, up_b] if len(leg) > 1]
            if not any(clear.move_hits(leg, presentation) for leg in legs):
                return legs
    problems.append(f"{what}: no air route clear of the part was found; the nozzle crosses the part surface")
    return [direct]


# ---- timing ------------------------------------------------------------------------------------------------------

def _hold(cell: CellConfig, q_deg: np.ndarray):
    """t -> (joints_deg, tcp_base_mm, speed_mm_s) of the robot standing still at q_deg."""
    xyz = cell.tcp_poses(q_deg)[0, :3, 3]
    return lambda t: (np.tile(q_deg, (len(t), 1)), np.tile(xyz, (len(t), 1)), np.zeros(len(t)))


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
    v = np.abs(d1[:, :6]) * np.sqrt(xi)[:, None] / vel[:6]
    tcp = np.linalg.norm(d1[:, 6:9], axis=1) * np.sqrt(xi) / cap_m_s
    worst = np.maximum.reduce([a[:, :9].max(1), v.max(1), tcp])
    return (worst > 1.01).reshape(-1, len(frac)).any(1)


def _time_move(cell: CellConfig, joints_deg: np.ndarray, speed_mm_s: float):
    """toppra on one rest-to-rest move. Returns a function t -> (joints_deg, tcp_base_mm, speed_mm_s) and the
    duration (s). The path parameter s grows smoothly with the TCP travel (m) and the joint travel (0.05 m per
    radian), so that every sample advances it and it has no kinks (a kink would be a corner for the spline).
    Gridpoints: GRID_DENSITY per grid_mm, more where joints turn fast (at least one per GRID_JOINT_DEG), and more
    again where a limit is exceeded between gridpoints (see _overshoot)."""
    xyz = cell.tcp_poses(joints_deg)[:, :3, 3] / 1000.0                       # m
    q = np.radians(joints_deg)
    ds = np.hypot(np.linalg.norm(np.diff(xyz, axis=0), axis=1), 0.05 * np.linalg.norm(np.diff(q, axis=0), axis=1))
    keep = np.r_[True, ds > 1e-7]
    q, xyz = q[keep], xyz[keep]
    if len(q) < 2:
        return _hold(cell, joints_deg[0]), 0.0
    s = np.r_[0.0, np.cumsum(ds[keep[1:]])]
    # Arc length u of the TCP spline, integrated on 8 sub-steps per interval.
    fine = np.r_[(s[:-1, None] + np.diff(s)[:, None] * np.arange(8) / 8).ravel(), s[-1]]
    du = np.linalg.norm(np.diff(CubicSpline(s, xyz)(fine), axis=0), axis=1)
    u = np.r_[0.0, np.cumsum(du)][::8]
    path = ta.SplineInterpolator(s, np.concatenate([q, xyz, u[:, None]], axis=1))
    big = 1e3
    vel = np.concatenate([np.radians(np.asarray(cell.robot.velocity_deg_s)), [big] * 4])
    acc = np.concatenate([np.radians(np.asarray(cell.robot.acceleration_deg_s2)),
                          [cell.motion.cartesian_accel_mm_s2 / 1000.0] * 3, [big]])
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

    def sample(t):
        t = np.clip(t, 0.0, traj.duration)
        pos, vel_ = traj(t), traj(t, 1)
        return np.degrees(pos[:, :6]), pos[:, 6:9] * 1000.0, np.linalg.norm(vel_[:, 6:9], axis=1) * 1000.0

    return sample, float(traj.duration)


# ---- planning ----------------------------------------------------------------------------------------------------

def _stroke_runs(rch: Reach, path: int, problems: list) -> list[np.ndarray]:
    """Joints (m, 6) of each continuous painted stroke of one path: the runs of reachable dense samples of the
    reach result between reachable poses, split where the robot would have to change configuration (reach lists
    those moves). Nothing is painted between a reachable pose and an unreachable one."""
    sl = rch.dense_slice(path)
    ok = rch.dense_reachable[sl]
    q = rch.dense_joints_deg[sl]
    pose = rch.dense_pose_index[sl]
    pose_ok = rch.reachable[np.minimum(pose[:-1] + 1, len(rch.reachable) - 1)] & rch.reachable[pose[:-1]]
    with np.errstate(invalid="ignore"):
        link = ok[:-1] & ok[1:] & pose_ok & (np.abs(np.diff(q, axis=0)).max(1) <= MAX_STEP_DEG)
    bounds = np.flatnonzero(~link) + 1
    runs = []
    for run in np.split(np.arange(len(ok)), bounds):
        if len(run) >= 2:
            runs.append(q[run])
        elif len(run) == 1 and ok[run[0]] and rch.dense_is_pose[sl][run[0]]:
            problems.append(f"path {path}: pose {int(pose[run[0]] - rch.path_slice(path).start)} is reachable on its "
                            f"own, with no reachable neighbour to paint towards; not painted")
    return runs


def retime(paths: Paths, rch: Reach, cell: CellConfig, mesh=None) -> Trajectory:
    """Time the whole job. mesh: the part (trimesh, part frame, mm) for the air-move clearance check; None skips it."""
    if not np.array_equal(np.asarray(paths.path_ids), rch.path_ids):
        raise ValueError("retime: the Reach value was computed for different paths")
    problems: list[str] = []
    clear = _Clearance(mesh, cell, rch.part_to_base)
    home = np.asarray(cell.home_deg, float)
    m = cell.motion
    order = sorted(range(paths.n_paths), key=lambda i: (int(rch.presentation[i]), i))
    moves: list[_Move] = []
    q, pres, at_home = home, (int(rch.presentation[order[0]]) if order else 0), True
    first_pres = pres
    for path in order:
        p = int(rch.presentation[path])
        runs = _stroke_runs(rch, path, problems)
        problems += [f"path {path}: stroke split after pose {i}: {why}"
                     for owner, i, why in rch.broken_moves if owner == path]
        if not runs:
            problems.append(f"path {path}: nothing reachable to paint; skipped")
        for k, stroke in enumerate(runs):
            what = f"air move to path {path}" + (f" (stroke {k + 1})" if len(runs) > 1 else "")
            approach = _off_line(cell, stroke[0], m.approach_mm, path, "approach", problems)[::-1]
            if p != pres:
                if not at_home:
                    moves += [_Move("air", leg, -1, pres, m.air_speed_mm_s) for leg in
                              _air(cell, clear, q, home, pres, problems, f"air move home before presentation {p}")]
                moves.append(_Move("wait", home[None], -1, p, 0.0, cell.presentation.index_time_s))
                q, pres, at_home = home, p, True
            moves += [_Move("air", leg, -1, p, m.air_speed_mm_s)
                      for leg in _air(cell, clear, q, approach[0], p, problems, what)]
            if len(approach) > 1:
                moves.append(_Move("approach", approach, -1, p, m.approach_speed_mm_s))
            moves.append(_Move("paint", stroke, path, p, m.paint_speed_mm_s))
            retract = _off_line(cell, stroke[-1], m.retract_mm, path, "retract", problems)
            if len(retract) > 1:
                moves.append(_Move("retract", retract, -1, p, m.approach_speed_mm_s))
            q, at_home = retract[-1], False
    if not at_home:
        moves += [_Move("air", leg, -1, pres, m.air_speed_mm_s)
                  for leg in _air(cell, clear, q, home, pres, problems, "air move home at the end")]
    if not moves:
        moves.append(_Move("wait", home[None], -1, first_pres, 0.0, 0.0))
    return _sample(cell, rch, moves, clear, problems)


def _sample(cell: CellConfig, rch: Reach, moves: list[_Move], clear: _Clearance, problems: list) -> Trajectory:
    """Time every move, sample it, and join the samples into a Trajectory."""
    dt = cell.motion.sample_dt_s
    chunks = []
    t0 = 0.0
    pending_change = True                        # the first sample states the presentation
    for mv in moves:
        if mv.kind == "wait":
            fn, duration = _hold(cell, mv.joints_deg[0]), mv.wait_s
            pending_change = True
        else:
            fn, duration = _time_move(cell, mv.joints_deg, mv.speed_mm_s)
        if duration <= 0.0 and chunks:
            continue                             # nothing moves; a pending presentation flag goes to the next sample
        n = max(1, int(np.ceil(duration / dt)))
        ts = np.linspace(0.0, duration, n + 1) if duration > 0 else np.zeros(1)
        q, xyz, speed = fn(ts)
        chunks.append(dict(t=t0 + ts, q=q, xyz=xyz, speed=speed, paint=mv.kind == "paint", path=mv.path_id,
                           pres=mv.presentation, change=np.zeros(len(ts), bool), flag=pending_change))
        pending_change = False
        t0 += duration
    # Join: the shared end point of two moves is kept once, with the painting move's flags where one paints.
    keep = []
    for i, c in enumerate(chunks):
        sel = np.ones(len(c["t"]), bool)
        if i > 0:
            if c["paint"] and not chunks[i - 1]["paint"]:
                keep[-1]["sel"][-1] = False
            else:
                sel[0] = False
        if c["flag"]:
            c["change"][np.argmax(sel)] = True
        keep.append(dict(c, sel=sel))
    cat = {k: np.concatenate([c[k][c["sel"]] for c in keep]) for k in ("t", "q", "xyz", "speed", "change")}
    n_of = [int(c["sel"].sum()) for c in keep]
    path_id = np.concatenate([np.full(n, c["path"]) for n, c in zip(n_of, keep)])
    spray = np.concatenate([np.full(n, c["paint"]) for n, c in zip(n_of, keep)])
    pres = np.concatenate([np.full(n, c["pres"]) for n, c in zip(n_of, keep)])
    change = cat["change"]
    tcp = cell.tcp_poses(cat["q"])
    base_to_part = np.linalg.inv(rch.part_to_base)[pres]
    positions = np.einsum("nij,nj->ni", base_to_part[:, :3, :3], cat["xyz"]) + base_to_part[:, :3, 3]
    approach = np.einsum("nij,nj->ni", base_to_part[:, :3, :3], tcp[:, :3, 2])
    # Final clearance check on the samples actually produced.
    nozzle = cell.nozzle_positions(cat["q"])
    nozzle = np.einsum("nij,nj->ni", base_to_part[:, :3, :3], nozzle) + base_to_part[:, :3, 3]
    for p in np.unique(pres):
        for painting in (False, True):
            sel = (pres == p) & (spray == painting)
            idx = np.flatnonzero(sel)
            if len(idx) == 0:
                continue
            runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
            bad = sum(int(clear.hits(nozzle[r]).sum()) for r in runs)
            if bad:
                what = "painting" if painting else "air, approach or retract"
                problems.append(f"presentation {p}: the nozzle is inside or crosses the part at {bad} {what} samples")
    return Trajectory(time_s=cat["t"], path_id=path_id.astype(int), positions_mm=positions, approach=approach,
                      speed_mm_s=cat["speed"], spray=spray.astype(bool), presentation=pres.astype(int),
                      presentation_change=change, joints_deg=cat["q"], tcp_pose_base=tcp,
                      problems=tuple(dict.fromkeys(problems)))


# ---- after-the-fact checks -----------------------------------------------------------------------------------------

def verify(traj: Trajectory, cell: CellConfig) -> list[str]:
    """Check a trajectory against the cell: painting TCP speed within 1% of the cap (reported speed and finite
    differences), joints within limits, joint velocities (1%) and accelerations (5%, finite differences),
    time steps, and spray only on painting samples. Returns one line per problem; empty when all hold."""
    out = []
    t, q = traj.time_s, traj.joints_deg
    cap = cell.motion.paint_speed_mm_s
    dt = np.diff(t)
    if len(dt) and (dt <= 0).any():
        out.append(f"time does not increase at {int((dt <= 0).sum())} samples")
    if len(dt) and dt.max() > cell.motion.sample_dt_s * (1 + 1e-9):
        out.append(f"a time step of {dt.max():.4f} s exceeds sample_dt_s {cell.motion.sample_dt_s}")
    if (traj.spray & (traj.path_id < 0)).any():
        out.append("the gun is on outside a painting path")
    paint = traj.spray
    if paint.any() and traj.speed_mm_s[paint].max() > SPEED_TOLERANCE * cap:
        out.append(f"TCP speed {traj.speed_mm_s[paint].max():.1f} mm/s exceeds the paint speed {cap:g} mm/s by "
                   f"more than {100 * (SPEED_TOLERANCE - 1):.0f}%")
    same = paint[1:] & paint[:-1] & (traj.path_id[1:] == traj.path_id[:-1])
    if same.any():
        fd = np.linalg.norm(np.diff(traj.positions_mm, axis=0), axis=1)[same] / dt[same]
        if fd.max() > SPEED_TOLERANCE * cap:
            out.append(f"TCP moves {fd.max():.1f} mm/s between painting samples, above the paint speed {cap:g}")
    lim = cell.robot.limits_deg
    for j in range(6):
        lo, hi = q[:, j].min(), q[:, j].max()
        if lo < lim[j, 0] - 1e-6 or hi > lim[j, 1] + 1e-6:
            out.append(f"J{j + 1} spans {lo:.2f}..{hi:.2f} deg, outside its limits {lim[j, 0]:g}..{lim[j, 1]:g}")
    if len(t) > 1:
        vel = np.diff(q, axis=0) / dt[:, None]
        vmax = np.asarray(cell.robot.velocity_deg_s)
        over = np.abs(vel).max(0) / vmax
        for j in np.flatnonzero(over > JOINT_TOLERANCE):
            out.append(f"J{j + 1} velocity reaches {over[j] * vmax[j]:.1f} deg/s, limit {vmax[j]:g}")
    if len(t) > 2:
        mid = (dt[1:] + dt[:-1]) / 2
        accel = np.diff(vel, axis=0) / mid[:, None]
        amax = np.asarray(cell.robot.acceleration_deg_s2)
        over = np.abs(accel).max(0) / amax
        for j in np.flatnonzero(over > ACCEL_TOLERANCE):
            out.append(f"J{j + 1} acceleration reaches {over[j] * amax[j]:.0f} deg/s^2, limit {amax[j]:g}")
    return out
