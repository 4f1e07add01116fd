"""The `reach` stage: spray poses in the part frame -> joint solutions of the cell's robot, split into pieces that
each run from one presentation of the part (turntable index or station).

Each path is first densified (every <= grid_mm and 5 deg, each pose kept as one sample), so that what the robot does
between far-apart poses (after RDP) is checked too. With placement "auto" the part's placement is chosen first
(robot.placement). Then for every sample, every presentation, every sampled gun roll about the spray axis and all 8
OPW branches, one vectorised IK search (robot.ik.candidates) gives the candidate joint vectors within limits and away
from the wrist singularity; with a linear track the robot base follows the gun along the rail (TrackConfig.follow).
Per path and presentation a dynamic programme over the (roll, branch) states picks the sequence with the least joint
motion (squared joint steps in seconds at full joint speed, plus a small preference for postures near home). With the
part mesh, the robot body (robot.body: gun, wrist, forearm, upper arm) is checked at the chosen states; states that
hit the part are dropped and the programme rerun. A second programme over the presentations then cuts each path into
pieces: it leaves as few samples unreached as any presentation allows, then uses as few cuts as it can. Pieces
overlap by overlap_mm at each cut so the paint blends. Only samples no presentation reaches are unreachable; each
unreachable pose is listed with the reason (IK, joint limit, wrist singularity, the robot link hitting the part, or,
for a part that stands on a turntable or fixture, a gun below the part's lowest point).

TCP frame: z = spray direction (the Paths approach vector, nozzle -> surface); x is transported along each path
with the least rotation from an initial "up" guess, then turned by the chosen roll.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .paths import Paths
from .robot.body import LINKS, body_hits
from .robot.cell import CellConfig, Placement
from .robot.ik import candidates, nearest, reason_text
from .robot.opw import rot_z
from .robot.placement import choose_placement

# Per-pose cost (s^2, the unit of the joint-motion cost) per unit of posture distance from home (see _posture):
# enough to prefer the usual elbow-up posture over folded ones along a path, while a roll or branch change
# (~0.03 s^2) still needs tens of poses of clearly better posture to pay off.
POSTURE_WEIGHT_S2 = 1e-3
LIMIT_MARGIN_DEG = 20.0
LIMIT_WEIGHT = 10.0    # a joint at its limit counts like 10 half-ranges away from home
ROT_STEP_DEG = 5.0     # orientation step of the densified motion
MAX_STEP_DEG = 30.0    # a larger joint step between neighbouring dense samples is a configuration change
ROLL_RAMP_DEG = 5.0    # a roll change is spread over neighbouring samples at this much per sample
MISS_COST = 1000.0     # presentation programme: an unreached sample costs this many cuts
COLLISION = 9          # reason code: the robot body hits the part (robot.ik codes are 0..8)
COLLISION_ROUNDS = 4   # body check -> drop hitting states -> rerun the programme, at most this often
BELOW = 10             # reason code: the gun would be below the part's lowest point, inside its support


@dataclass(frozen=True)
class Piece:
    """A stretch of one path painted from one presentation: dense sample indices (m,) into the Reach dense arrays
    (consecutive), joints (m, 6) deg, track positions (m,) mm, gun roll (m,) deg."""

    path: int
    presentation: int
    dense: np.ndarray
    joints_deg: np.ndarray
    track_mm: np.ndarray
    roll_deg: np.ndarray


@dataclass(frozen=True)
class Reach:
    """Joint solutions for every pose of a Paths value (same pose order), and for the densified motion between them.

    presentation:  (P,) int presentation each pose is painted from (-1 where unreachable).
    part_to_base:  (n_presentations, 4, 4) part -> cell frame (robot base at track 0) of each presentation (mm).
    placement:     the chosen Placement (placement "auto"), None for a fixed placement.
    placement_share: share of the path samples reached in the placement search (1.0 for a fixed placement).
    joints_deg:    (P, 6) controller joint angles, continuous along each piece; NaN where unreachable.
    track_mm:      (P,) robot position on its linear track (zeros without one).
    reachable:     (P,) bool.
    roll_deg:      (P,) chosen gun roll about the spray axis (relative to the transported reference x axis).
    tcp_rotation:  (P, 3, 3) chosen TCP orientation in the part frame (columns x, y, z; z = approach).
    path_ids:      (P,) as in the Paths value.
    reachable_counts: (n_paths, n_presentations) poses of each path each presentation reaches.
    unreachable:   ((path, index_in_path, reason), ...) for every pose with reachable False.
    broken_moves:  ((path, index_in_path, reason), ...) where a piece ends because the robot would have to change
                   configuration (or unwind a joint) between two reachable samples.
    pieces:        the painting pieces, in path order (a path cut across presentations has several).
    dense_*:       (D, ...) the same motion sampled every <= grid_mm and <= 5 deg (each pose is one of the samples):
                   dense_pose_index (D,) pose at or before the sample, dense_is_pose (D,), dense_path_ids (D,),
                   dense_positions_mm (D, 3) and dense_tcp_rotation (D, 3, 3) in the part frame, dense_joints_deg
                   (D, 6) (NaN where unreachable), dense_reachable (D,), dense_presentation (D,).
    """

    presentation: np.ndarray
    part_to_base: np.ndarray
    placement: Placement | None
    placement_share: float
    joints_deg: np.ndarray
    track_mm: np.ndarray
    reachable: np.ndarray
    roll_deg: np.ndarray
    tcp_rotation: np.ndarray
    path_ids: np.ndarray
    reachable_counts: np.ndarray
    unreachable: tuple[tuple[int, int, str], ...]
    broken_moves: tuple[tuple[int, int, str], ...]
    pieces: tuple[Piece, ...]
    dense_pose_index: np.ndarray
    dense_is_pose: np.ndarray
    dense_path_ids: np.ndarray
    dense_positions_mm: np.ndarray
    dense_tcp_rotation: np.ndarray
    dense_joints_deg: np.ndarray
    dense_reachable: np.ndarray
    dense_presentation: np.ndarray

    def path_slice(self, path: int) -> slice:
        """The poses of one path as a slice into the (P, ...) arrays."""
        idx = np.flatnonzero(self.path_ids == path)
        return slice(int(idx[0]), int(idx[-1]) + 1)

    def dense_slice(self, path: int) -> slice:
        """The dense samples of one path as a slice into the (D, ...) arrays."""
        idx = np.flatnonzero(self.dense_path_ids == path)
        return slice(int(idx[0]), int(idx[-1]) + 1)

    def placement_dict(self, cell: CellConfig) -> dict:
        """The placement for the summary: how it was decided and the pose of the part at presentation 0."""
        T = self.part_to_base[0]
        angles = Rotation.from_matrix(T[:3, :3]).as_euler("xyz", degrees=True)
        d = {"mode": cell.placement, "position_mm": [round(float(v), 1) for v in T[:3, 3]],
             "rotation_deg": [round(float(v), 2) + 0.0 for v in angles]}
        if self.placement is not None:
            d |= {"distance_mm": round(self.placement.distance_mm, 1), "height_mm": round(self.placement.height_mm, 1),
                  "yaw_deg": round(self.placement.yaw_deg, 1), "reachable_share": round(self.placement_share, 4)}
        return d


def densify(positions_mm: np.ndarray, rotations: np.ndarray, groups: np.ndarray, grid_mm: float):
    """Insert samples between consecutive poses of the same group: position linear, rotation slerp, at most grid_mm
    and ROT_STEP_DEG apart. positions (w, 3), rotations (w, 3, 3), groups (w,).

    Returns positions (D, 3), rotations (D, 3, 3), source (D,) index of the pose at or before each sample, and
    is_source (D,) True on the original poses.
    """
    w = len(positions_mm)
    same = np.r_[groups[1:] == groups[:-1], False] if w else np.zeros(0, bool)
    nxt = np.minimum(np.arange(w) + 1, max(w - 1, 0))
    rel = Rotation.from_matrix(np.swapaxes(rotations, 1, 2) @ rotations[nxt]).as_rotvec().reshape(-1, 3) if w else \
        np.zeros((0, 3))
    dist = np.linalg.norm(positions_mm[nxt] - positions_mm, axis=1)
    steps = np.maximum.reduce([np.ones(w, int), np.ceil(dist / grid_mm - 1e-9).astype(int),
                               np.ceil(np.degrees(np.linalg.norm(rel, axis=1)) / ROT_STEP_DEG - 1e-9).astype(int)])
    count = np.where(same, steps, 1)
    src = np.repeat(np.arange(w), count)
    local = np.arange(len(src)) - np.repeat(np.cumsum(count) - count, count)
    t = (local / steps[src])[:, None]
    pos = positions_mm[src] + t * (positions_mm[nxt[src]] - positions_mm[src])
    rot = rotations[src] @ Rotation.from_rotvec(t * rel[src]).as_matrix().reshape(-1, 3, 3)
    return pos, rot, src, local == 0


def reference_frames(paths: Paths) -> np.ndarray:
    """(P, 3, 3) TCP frames in the part frame with z = approach and x carried along each path by the least rotation.

    The first x of a path is the part's +z ("up") made perpendicular to the spray axis (+x when spraying vertically),
    so roll 0 means the same thing on every pose of a path and a constant roll keeps J6 steady.
    """
    z = np.asarray(paths.approach, float)
    z = z / np.linalg.norm(z, axis=1, keepdims=True)
    x = np.empty_like(z)
    starts = np.r_[True, np.diff(paths.path_ids) != 0]
    prev = None
    for i in range(len(z)):
        guess = None if starts[i] else prev
        if guess is not None:
            guess = guess - (guess @ z[i]) * z[i]
            if np.linalg.norm(guess) < 1e-6:
                guess = None
        if guess is None:
            up = np.array([0.0, 0.0, 1.0]) if abs(z[i, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
            guess = up - (up @ z[i]) * z[i]
        prev = guess / np.linalg.norm(guess)
        x[i] = prev
    return np.stack([x, np.cross(z, x), z], axis=2)


def wrapping_joints(cell: CellConfig) -> np.ndarray:
    """(6,) bool: joints whose range exceeds 360 deg, where q and q +- 360 may both be valid."""
    lim = cell.robot.limits_deg
    return (lim[:, 1] - lim[:, 0]) > 360.0


def _features(joints: np.ndarray, weights: np.ndarray, wrap: np.ndarray) -> np.ndarray:
    """(..., 6) deg -> (..., F) with squared feature distance ~ sum_j (w_j dq_j)^2; wrapping joints embedded as
    (cos, sin) so +-360 representations coincide."""
    q = np.radians(np.nan_to_num(joints.astype(np.float64)))
    plain = q[..., ~wrap] * weights[~wrap]
    w = weights[wrap]
    return np.concatenate([plain, np.cos(q[..., wrap]) * w, np.sin(q[..., wrap]) * w], axis=-1)


def _posture(joints: np.ndarray, limits: np.ndarray, home_deg: np.ndarray) -> np.ndarray:
    """(..., 6) deg -> (...,) posture cost: the mean squared distance from the home posture in half-ranges (all
    joints but J5, whose home value says nothing about a good spray posture), plus LIMIT_WEIGHT per joint closer
    than LIMIT_MARGIN_DEG to a limit (quadratic from 0 at the margin to 1 at the limit), which leaves the approach,
    retract and retiming room to move."""
    half = (limits[:, 1] - limits[:, 0]) / 2
    d = np.nan_to_num((joints - home_deg) / half) ** 2
    room = np.nan_to_num(np.minimum(joints - limits[:, 0], limits[:, 1] - joints), nan=LIMIT_MARGIN_DEG)
    near = np.clip(1.0 - room / LIMIT_MARGIN_DEG, 0.0, 1.0) ** 2
    return d[..., [0, 1, 2, 3, 5]].mean(-1) + LIMIT_WEIGHT * near.sum(-1)


def _unwrap_path(joints: np.ndarray, ok: np.ndarray, limits: np.ndarray, wrap: np.ndarray) -> np.ndarray:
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


def reach(paths: Paths, cell: CellConfig, part_bounds_mm: np.ndarray | None = None, mesh=None) -> Reach:
    """Solve every pose of `paths` (part frame) on the cell's robot, and the densified motion between them.

    part_bounds_mm: (2, 3) part bounding box for the placement; default: the bounding box of the poses.
    mesh: the part (trimesh, part frame, mm) for the robot-body check; None skips it.
    """
    n_poses = len(paths.path_ids)
    bounds = (np.asarray(part_bounds_mm, float) if part_bounds_mm is not None else
              np.stack([paths.positions_mm.min(0), paths.positions_mm.max(0)]) if n_poses else np.zeros((2, 3)))
    n_paths = paths.n_paths
    K = cell.reach.roll_samples
    rolls = np.arange(K) * (2 * np.pi / K)
    lim = cell.robot.limits_deg
    wrap = wrapping_joints(cell)
    home = np.asarray(cell.home_deg, float)
    weights = 1.0 / np.radians(np.asarray(cell.robot.velocity_deg_s))     # joint steps counted in seconds

    frames = reference_frames(paths) if n_poses else np.zeros((0, 3, 3))
    d_pos, d_frames, d_src, d_is_pose = densify(np.asarray(paths.positions_mm, float), frames,
                                                np.asarray(paths.path_ids), cell.motion.grid_mm)
    d_path = np.asarray(paths.path_ids)[d_src]
    n_dense = len(d_pos)
    tcp_part = np.zeros((n_dense, 4, 4))
    tcp_part[:, :3, :3], tcp_part[:, :3, 3], tcp_part[:, 3, 3] = d_frames, d_pos, 1.0
    # A part standing on a turntable or fixture: a gun below its lowest point would be inside the support.
    nozzle_z = d_pos[:, 2] - cell.tool.standoff_mm * d_frames[:, 2, 2]
    below = np.zeros(n_dense, bool) if cell.hanging else nozzle_z < bounds[0, 2] - 1.0
    placement, share = (choose_placement(cell, tcp_part[~below], d_path[~below], bounds)
                        if cell.placement == "auto" else (None, 1.0))
    part_to_base = cell.part_to_base(bounds, placement)
    n_pres = len(part_to_base)

    # TCP in the robot base frame per presentation, the track following the gun.
    track = np.zeros((n_pres, n_dense))
    tcp_robot = np.einsum("pij,njk->pnik", part_to_base, tcp_part)
    if cell.track is not None:
        for p in range(n_pres):
            track[p] = cell.track.follow(tcp_robot[p, :, :3, 3], d_path, cell.motion.grid_mm)
        tcp_robot[:, :, :3, 3] -= track[..., None] * cell.track.axis
    cands, valid, reasons = candidates(cell.robot, cell.flange_to_tcp(), tcp_robot.reshape(-1, 4, 4), rolls,
                                       cell.reach.wrist_singularity_deg)
    n_states = cands.shape[1]
    cands = cands.reshape(n_pres, n_dense, n_states, 6)
    valid = valid.reshape(n_pres, n_dense, n_states)
    reasons = reasons.reshape(n_pres, n_dense).copy()
    valid[:, below] = False
    reasons[:, below] = BELOW
    by_path = [np.flatnonzero(d_path == path) for path in range(n_paths)]

    def solve(todo_paths):
        for path in todo_paths:
            idx = by_path[path]
            states[:, idx] = _path_dp(cands[:, idx], valid[:, idx], weights, wrap, lim, home)[0]

    states = np.zeros((n_pres, n_dense), int)
    solve(range(n_paths))
    hit_link = np.full((n_pres, n_dense), -1, np.int8)
    if mesh is not None and n_dense:
        to_part = _base_to_part(cell, part_to_base, track)                      # (Pp, D, 4, 4)
        for _ in range(COLLISION_ROUNDS):    # the rerun may pick states not checked yet: check again
            affected = _drop_colliding_states(cell, mesh, cands, valid, states, to_part, hit_link)
            if not affected.any():
                break
            solve(np.unique(d_path[affected]))
    ok = valid.any(-1)                                                           # (Pp, D)
    reasons[(~ok) & (hit_link >= 0)] = COLLISION

    reachable_counts = np.zeros((n_paths, n_pres), int)
    assigned = np.zeros(n_dense, int)
    pieces: list[Piece] = []
    broken_moves = []
    overlap = max(0, int(round(cell.motion.overlap_mm / 2 / cell.motion.grid_mm)))
    for path in range(n_paths):
        idx = by_path[path]
        reachable_counts[path] = ok[:, idx[d_is_pose[idx]]].sum(1)
        assigned[idx] = _presentation_plan(ok[:, idx])
        pose0 = int(np.flatnonzero(paths.path_ids == path)[0])
        for p, a, b, cut_before, cut_after in _runs(assigned[idx], ok[:, idx]):
            a = _extend(a, -1, overlap if cut_before else 0, ok[p, idx], cands[p, idx], states[p, idx])
            b = _extend(b, +1, overlap if cut_after else 0, ok[p, idx], cands[p, idx], states[p, idx])
            local = np.arange(a, b + 1)
            q = cands[p, idx[local], states[p, idx[local]]].astype(np.float64)
            q = _unwrap_path(q, np.ones(len(q), bool), lim, wrap)
            step = np.abs(np.diff(q, axis=0)).max(1) if len(q) > 1 else np.zeros(0)
            for cut in np.flatnonzero(step > MAX_STEP_DEG):
                j = int(np.argmax(np.abs(q[cut + 1] - q[cut])))
                unwind = wrap[j] and abs(q[cut + 1, j] - q[cut, j]) > 360.0 - MAX_STEP_DEG
                broken_moves.append((path, int(d_src[idx[local[cut]]] - pose0),
                                     f"J{j + 1} reaches its limit and must unwind" if unwind
                                     else "the robot would have to change configuration"))
            for run in np.split(np.arange(len(q)), np.flatnonzero(step > MAX_STEP_DEG) + 1):
                dense = idx[local[run]]
                pieces.append(Piece(path, int(p), dense, q[run], track[p, dense].copy(),
                                    np.degrees(rolls[states[p, dense] // 8])))
    smoothed = [_smooth_piece(cell, pc, tcp_robot[pc.presentation, pc.dense]) for pc in pieces]
    if mesh is not None:     # the search postures were checked against the part; keep them where smoothing hits it
        f2n = cell.flange_to_nozzle()
        smoothed = [pc if not body_hits(cell.robot, f2n, mesh, pc.joints_deg, to_part[pc.presentation, pc.dense]).any()
                    else raw for pc, raw in zip(smoothed, pieces)]
    pieces = smoothed

    # Per-sample results from each sample's own presentation (overlaps at cuts belong to both pieces).
    joints = np.full((n_dense, 6), np.nan)
    roll_deg = np.zeros(n_dense)
    track_dense = np.zeros(n_dense)
    for pc in pieces:
        own = assigned[pc.dense] == pc.presentation
        joints[pc.dense[own]] = pc.joints_deg[own]
        roll_deg[pc.dense[own]] = pc.roll_deg[own]
        track_dense[pc.dense[own]] = pc.track_mm[own]
    ok_dense = ~np.isnan(joints[:, 0])
    unreachable = []
    for path in range(n_paths):
        idx = by_path[path]
        pose0 = int(np.flatnonzero(paths.path_ids == path)[0])
        for i in idx[d_is_pose[idx] & ~ok_dense[idx]]:
            p = assigned[i]
            why = (f"the robot's {LINKS[hit_link[p, i]]} hits the part" if reasons[p, i] == COLLISION
                   else "the gun would be below the part, inside the turntable or fixture it stands on"
                   if reasons[p, i] == BELOW else reason_text(int(reasons[p, i]), cell.reach.wrist_singularity_deg))
            unreachable.append((path, int(d_src[i] - pose0), why))
    d_rot = d_frames @ rot_z(np.radians(roll_deg))
    at = np.flatnonzero(d_is_pose)
    pres_dense = np.where(ok_dense, assigned, -1)
    return Reach(presentation=pres_dense[at], part_to_base=part_to_base, placement=placement,
                 placement_share=float(share), joints_deg=joints[at], track_mm=track_dense[at],
                 reachable=ok_dense[at], roll_deg=roll_deg[at], tcp_rotation=d_rot[at],
                 path_ids=np.asarray(paths.path_ids).copy(), reachable_counts=reachable_counts,
                 unreachable=tuple(unreachable), broken_moves=tuple(broken_moves), pieces=tuple(pieces),
                 dense_pose_index=d_src, dense_is_pose=d_is_pose, dense_path_ids=d_path, dense_positions_mm=d_pos,
                 dense_tcp_rotation=d_rot, dense_joints_deg=joints, dense_reachable=ok_dense,
                 dense_presentation=pres_dense)


def _base_to_part(cell: CellConfig, part_to_base: np.ndarray, track_mm: np.ndarray) -> np.ndarray:
    """(Pp, D, 4, 4) robot base -> part frame per presentation and sample (the base shifted by the track)."""
    inv = np.linalg.inv(part_to_base)
    out = np.broadcast_to(inv[:, None], (*track_mm.shape, 4, 4)).copy()
    if cell.track is not None:
        out[..., :3, 3] += np.einsum("pij,j->pi", inv[:, :3, :3], cell.track.axis)[:, None] * track_mm[..., None]
    return out


def _drop_colliding_states(cell: CellConfig, mesh, cands, valid, states, to_part, hit_link) -> np.ndarray:
    """Check the robot body at the chosen state of every reachable sample; where it hits the part, test every valid
    state of that sample and drop those that hit too (valid is changed in place; hit_link gets the first link hit
    where no state is left). Returns (D,) bool: samples whose states changed under some presentation."""
    n_pres, n_dense = valid.shape[:2]
    affected = np.zeros(n_dense, bool)
    f2n = cell.flange_to_nozzle()
    for p in range(n_pres):
        idx = np.flatnonzero(valid[p].any(-1))
        if len(idx) == 0:
            continue
        q = cands[p, idx, states[p, idx]].astype(np.float64)
        bad = idx[body_hits(cell.robot, f2n, mesh, q, to_part[p, idx]).any(1)]
        if len(bad) == 0:
            continue
        affected[bad] = True
        i, s = np.nonzero(valid[p, bad])
        hits = body_hits(cell.robot, f2n, mesh, cands[p, bad[i], s].astype(np.float64), to_part[p, bad[i]])
        valid[p, bad[i[hits.any(1)]], s[hits.any(1)]] = False
        gone = bad[~valid[p, bad].any(-1)]
        first = {}
        for k in np.flatnonzero(hits.any(1)):
            first.setdefault(int(bad[i[k]]), int(np.argmax(hits[k])))
        for g in gone:
            hit_link[p, g] = first.get(int(g), 0)
    return affected


def _presentation_plan(ok: np.ndarray) -> np.ndarray:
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


def _runs(assigned: np.ndarray, ok: np.ndarray):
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


def _extend(end: int, direction: int, count: int, ok: np.ndarray, cands: np.ndarray, states: np.ndarray) -> int:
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


def _path_dp(cands: np.ndarray, valid: np.ndarray, weights: np.ndarray, wrap: np.ndarray, limits: np.ndarray,
             home: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-cost (roll, branch) state sequence of one path under every presentation at once.

    cands (Pp, m, S, 6) deg, valid (Pp, m, S). Poses with no valid state are passed over (their state repeats the
    previous one). Returns states (Pp, m) into S and the total cost (Pp,), inf where no pose is valid.
    Only states valid somewhere on the path take part, which shrinks the (Pp, S, S) step arrays.
    """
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
        feats = _features(c[:, b0:b1], weights, wrap).astype(np.float32)      # (Pp, B, A, F)
        norms = (feats ** 2).sum(-1)
        unary = POSTURE_WEIGHT_S2 * _posture(c[:, b0:b1], limits, home)
        unary = np.where(v[:, b0:b1], unary, np.inf).astype(np.float32)
        for i in range(b0, b1):
            f = feats[:, i - b0]
            # total[p, state, previous] = cost + |last|^2 + |f|^2 - 2 f.last (the |f|^2 term added after the min)
            total = (cost + last_norm)[:, None, :] - f @ last_t
            arg = total.argmin(2)
            new = np.take_along_axis(total, arg[:, :, None], 2)[:, :, 0] + norms[:, i - b0]
            new = np.where(have_prev[:, None], np.maximum(new, 0.0), 0.0) + unary[:, i - b0]
            any_v = any_valid[:, i]
            cost = np.where(any_v[:, None], new, cost)
            back[i] = np.where(any_v[:, None] & have_prev[:, None], arg, identity)
            last_t = np.where(any_v[:, None, None], 2 * np.swapaxes(f, 1, 2), last_t)
            last_norm = np.where(any_v[:, None], norms[:, i - b0], last_norm)
            have_prev |= any_v
    s = cost.argmin(1)
    rows = np.arange(n_pres)
    for i in range(m - 1, -1, -1):
        states[:, i] = active[s]
        s = back[i, rows, s]
    return states, np.where(any_valid.any(1), cost.min(1), np.inf).astype(float)


def _smooth_piece(cell: CellConfig, piece: Piece, tcp_robot: np.ndarray) -> Piece:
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
    lim, thr = cell.robot.limits_deg, cell.reach.wrist_singularity_deg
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
