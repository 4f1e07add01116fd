"""Geometry of the moves around the painting: Cartesian lines (approach, retract, run-in and run-out) and joint-space
air moves routed clear of the part (the test itself is motion.clearance).

Approach and retract lines run along the spray axis; run-in and run-out lines continue a piece's own line before and
after it (the gun is off there). Lines are solved with the IK nearest the previous posture (robot.ik.nearest) and
stop where the robot cannot go on continuously. Air moves are linear in joint space (and track). A move that would
put the robot (robot.body capsules) into the part, or the nozzle across its surface, is replaced by a lifted route:
back off along the spray axis out of the part's bounding box grown by clearance_mm, go around it through via postures
on that box, or else through the home posture, come in along the next spray axis; or else there is none (None).
"""
from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from ..reach import MAX_STEP_DEG
from ..robot.cell import CellConfig
from ..robot.ik import nearest
from .clearance import Clearance

AIR_JOINT_STEP_DEG = 1.0   # joint step of the joint-space sampling of air moves


def lines(cell: CellConfig, q0: np.ndarray, T0: np.ndarray, T1: np.ndarray) -> list[np.ndarray]:
    """Joints (m_i, 6) of Cartesian TCP lines T0[i] -> T1[i] (k, 4, 4) (robot base frame; the orientation of T0[i]
    kept) from postures q0 (k, 6), sampled every grid_mm at most; each as far as the robot gets continuously within
    its limits (>= 1 sample). Solved in one IK call."""
    step = T1[:, :3, 3] - T0[:, :3, 3]
    n = np.maximum(1, np.ceil(np.linalg.norm(step, axis=1) / cell.motion.grid_mm - 1e-9).astype(int))
    owner = np.repeat(np.arange(len(n)), n + 1)
    frac = np.arange(len(owner)) - np.repeat(np.cumsum(n + 1) - (n + 1), n + 1)
    poses = T0[owner].copy()
    poses[:, :3, 3] += (frac / n[owner])[:, None] * step[owner]
    q, gap = nearest(cell.robot, cell.flange_to_tcp(), poses, q0[owner])
    out = []
    for k, (qk, gk) in enumerate(zip(np.split(q, np.cumsum(n + 1)[:-1]), np.split(gap, np.cumsum(n + 1)[:-1]))):
        qk[0] = q0[k]
        steps = np.abs(np.diff(qk, axis=0)).max(1)
        bad = np.flatnonzero(~np.isfinite(gk[1:]) | (steps > MAX_STEP_DEG)) + 1
        out.append(qk[:bad[0]] if len(bad) else qk)
    return out


def line(cell: CellConfig, q0: np.ndarray, T0: np.ndarray, T1: np.ndarray) -> np.ndarray:
    """One line of `lines`: joints (m, 6) from posture q0 (6,), T0 -> T1 (4, 4)."""
    return lines(cell, q0[None], T0[None], T1[None])[0]


def off_lines(cell: CellConfig, q: np.ndarray, distance_mm: float) -> tuple[list[np.ndarray], np.ndarray]:
    """Joints (m_i, 6) backing off distance_mm along the spray axis from each posture q (k, 6), as far as the robot
    gets, and how far (k,) mm each got."""
    if distance_mm <= 0:
        return [qi[None] for qi in q], np.zeros(len(q))
    T = cell.tcp_poses(q)
    T1 = T.copy()
    T1[:, :3, 3] -= distance_mm * T[:, :3, 2]
    out = lines(cell, q, T, T1)
    got = np.linalg.norm(cell.tcp_poses(np.stack([o[-1] for o in out]))[:, :3, 3] - T[:, :3, 3], axis=1)
    return out, got


def run_lines(cell: CellConfig, q_end: np.ndarray, q_inner: np.ndarray, distance_mm: float, track_end,
              track_inner) -> list[tuple[np.ndarray, np.ndarray]]:
    """Joints (m_i, 6) and track (m_i,) of the runs continuing the moves q_inner[i] -> q_end[i] (k, 6), track
    track_inner[i] -> track_end[i] (k,), for distance_mm of TCP travel in the cell past q_end[i], same orientation
    (run-ins, reversed, when q_end are pieces' first postures and q_inner their second). Arm and track keep their
    shares of the motion, so the TCP stays on the piece's line and neither has to jump in speed where the piece
    starts; each run ends where the track would leave its range."""
    T, Ti = cell.tcp_poses(q_end), cell.tcp_poses(q_inner)
    d = T[:, :3, 3] - Ti[:, :3, 3]                                  # the arm's share of the step (robot base frame)
    dt = np.asarray(track_end, float) - np.asarray(track_inner, float)          # the track's share
    axis = cell.track.axis if cell.track is not None else np.zeros(3)
    world = np.linalg.norm(d + dt[:, None] * axis, axis=1)              # the TCP's step in the cell
    out = [(qi[None], np.array([t], float)) for qi, t in zip(q_end, track_end)]
    go = np.flatnonzero(world >= 1e-6) if distance_mm > 0 else np.zeros(0, int)
    if len(go):
        steps = distance_mm / world[go]                                 # the run in steps of the piece's last one
        T1 = T[go].copy()
        T1[:, :3, 3] += steps[:, None] * d[go]
        n = np.maximum(1, np.ceil(steps * np.linalg.norm(d[go], axis=1) / cell.motion.grid_mm - 1e-9))  # as lines
        for k, nk, sk, qk in zip(go, n, steps, lines(cell, q_end[go], T[go], T1)):
            tk = out[k][1][0] + dt[k] * sk * np.arange(len(qk)) / nk
            if cell.track is not None:
                inside = (tk >= cell.track.min_mm - 1e-6) & (tk <= cell.track.max_mm + 1e-6)
                keep = len(tk) if inside.all() else max(1, int(np.argmin(inside)))
                qk, tk = qk[:keep], tk[:keep]
            out[k] = (qk, tk)
    return out


def joint_move(cell: CellConfig, qa: np.ndarray, qb: np.ndarray, ta: float = 0.0, tb: float = 0.0):
    """(m, 6) joint-space line qa -> qb and (m,) track positions ta -> tb, sampled every AIR_JOINT_STEP_DEG and about
    every grid_mm of TCP travel."""
    pa, pb = cell.tcp_poses(np.stack([qa, qb]), [ta, tb])[:, :3, 3]
    n = max(2, int(np.ceil(np.abs(qb - qa).max() / AIR_JOINT_STEP_DEG)) + 1,
            int(np.ceil(np.linalg.norm(pb - pa) / cell.motion.grid_mm)) + 1)
    t = np.linspace(0.0, 1.0, n)
    return qa + t[:, None] * (qb - qa), ta + t * (tb - ta)


def _lift(cell: CellConfig, clear: Clearance, q: np.ndarray, presentation: int, track: float) -> np.ndarray:
    """Cartesian line from posture q, orientation kept, until the nozzle leaves the part's grown bounding box: back
    along the spray axis, or else along a box axis (part frame; not down) or halfway between it and the back-off,
    the one that leaves the box soonest first (e.g. out of a window frame's plane from a pass inside an opening).
    The first line the robot runs whole and clear of the part is taken; else none (the route starts at q).
    Returns joints (m, 6)."""
    T = cell.tcp_poses(q)[0]
    nozzle = clear.nozzles(q[None], presentation, track)[0]
    part_rot = clear.to_part(presentation, track)[0, :3, :3]
    back = -(part_rot @ T[:3, 2])
    axes = [np.eye(3)[k] * sign for k in range(3) for sign in (1.0, -1.0) if not (k == 2 and sign < 0)]
    slants = [(back + d) / np.linalg.norm(back + d) for d in axes if np.linalg.norm(back + d) > 1e-6]
    exits = [(clear.exit_distance(nozzle, back), back)] + sorted(
        ((clear.exit_distance(nozzle, d), d) for d in axes + slants), key=lambda e: e[0])
    if exits[0][0] <= 0:
        return q[None]
    for t, d in exits:
        T1 = T.copy()
        T1[:3, 3] += t * (part_rot.T @ d)
        out = line(cell, q, T, T1)
        moved = float(np.linalg.norm(cell.tcp_poses(out[-1])[0, :3, 3] - T[:3, 3]))
        if moved >= t - 1.0 and not clear.move_hits(out, presentation, track):
            return out
    return q[None]

def _rise(cell: CellConfig, clear: Clearance, q: np.ndarray, presentation: int, track: float) -> np.ndarray:
    """Cartesian line straight up (cell z) from posture q until the nozzle is above the part's grown bounding box,
    orientation kept (or as far as the robot gets). Returns the line's joints (m, 6)."""
    T = cell.tcp_poses(q)[0]
    to_base = np.linalg.inv(clear.to_part(presentation, track)[0])
    corners = trimesh.bounds.corners(np.stack([clear.lo, clear.hi]))
    top = float((corners @ to_base[:3, :3].T + to_base[:3, 3])[:, 2].max())
    nozzle_z = float(cell.nozzle_positions(q)[0, 2])
    if nozzle_z >= top:
        return q[None]
    T1 = T.copy()
    T1[2, 3] += top - nozzle_z
    return line(cell, q, T, T1)


def _via(cell: CellConfig, clear: Clearance, qa: np.ndarray, qb: np.ndarray, presentation: int, track: float):
    """A posture halfway between qa and qb with the nozzle pushed out onto the part's grown bounding box, or None."""
    Ta, Tb = cell.tcp_poses(qa)[0], cell.tcp_poses(qb)[0]
    na, nb = clear.nozzles(np.stack([qa, qb]), presentation, track)
    nozzle_part = clear.push_out((na + nb) / 2)
    P = np.linalg.inv(clear.to_part(presentation, track)[0])
    nozzle_base = P[:3, :3] @ nozzle_part + P[:3, 3]
    rel = Rotation.from_matrix(Ta[:3, :3].T @ Tb[:3, :3]).as_rotvec()
    R = Ta[:3, :3] @ Rotation.from_rotvec(rel / 2).as_matrix()
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = nozzle_base + cell.tool.standoff_mm * R[:, 2]
    q, gap = nearest(cell.robot, cell.flange_to_tcp(), T[None], (qa + qb) / 2)
    return q[0] if np.isfinite(gap[0]) else None


def _around(cell, clear, qa, qb, presentation, track, depth=3) -> list[np.ndarray] | None:
    """Joint moves qa -> qb through via postures on the grown bounding box until clear; None if none is found."""
    straight = joint_move(cell, qa, qb)[0]
    if not clear.move_hits(straight, presentation, track):
        return [straight]
    if depth == 0:
        return None
    qm = _via(cell, clear, qa, qb, presentation, track)
    if qm is None:
        return None
    first = _around(cell, clear, qa, qm, presentation, track, depth - 1)
    second = _around(cell, clear, qm, qb, presentation, track, depth - 1) if first is not None else None
    return None if second is None else first + second


def _route_key(qa: np.ndarray, qb: np.ndarray, presentation: int, ta: float, tb: float) -> tuple:
    """What an air move's route depends on (Clearance.routes)."""
    return qa.tobytes(), qb.tobytes(), int(presentation), float(ta), float(tb)


def check_direct(cell: CellConfig, clear: Clearance, ends: list[tuple]) -> None:
    """The direct joint moves of the air() calls to come (ends: (qa, qb, presentation, ta, tb) each) checked in one
    body check and one ray query; air() then finds each answer among clear's checked moves (Clearance.moves_hit)."""
    ends = [e for e in ends if _route_key(*e) not in clear.routes]
    legs = [joint_move(cell, qa, qb, ta, tb) for qa, qb, _, ta, tb in ends]
    clear.moves_hit([q for q, _ in legs], [e[2] for e in ends], [t for _, t in legs])


def direct(cell: CellConfig, clear: Clearance, qa: np.ndarray, qb: np.ndarray, presentation: int, ta: float,
           tb: float) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """The direct joint move qa -> qb as air()'s one leg, or None where it is not clear of the part."""
    leg = joint_move(cell, qa, qb, ta, tb)
    return None if clear.move_hits(leg[0], presentation, leg[1]) else [leg]


def air(cell: CellConfig, clear: Clearance, qa: np.ndarray, qb: np.ndarray, presentation: int, ta: float,
        tb: float) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """Air move (qa, track ta) -> (qb, track tb) that keeps the robot out of the part (see module docstring), as a
    list of legs (joints (m_i, 6), track (m_i,)); the robot stops between legs, so each leg is timed on its own and
    no corner is cut. A track move is made first, in the lifted posture when the lift is needed. None when no route
    clear of the part is found. A route found before is reused while none of its steps has been marked since (marks
    only add hits, so no route found before stays none)."""
    key = _route_key(qa, qb, presentation, ta, tb)
    if key in clear.routes:
        legs = clear.routes[key]
        if legs is None or not any(clear.way_hits(q, presentation, t, known_only=True).any() for q, t in legs):
            return legs
    clear.routes[key] = legs = _route(cell, clear, qa, qb, presentation, ta, tb)
    return legs


def _route(cell: CellConfig, clear: Clearance, qa: np.ndarray, qb: np.ndarray, presentation: int, ta: float,
           tb: float) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """air() without the reuse."""
    straight = direct(cell, clear, qa, qb, presentation, ta, tb)
    if straight is not None:
        return straight
    up_a = _lift(cell, clear, qa, presentation, ta)
    up_b = _lift(cell, clear, qb, presentation, tb)[::-1]
    home = np.asarray(cell.home_deg, float)
    legs_a = [(up_a, np.full(len(up_a), ta))]
    if tb != ta:                                            # slide along the track lifted, then work at tb
        legs_a.append(joint_move(cell, up_a[-1], up_a[-1], ta, tb))
    rise_a = _rise(cell, clear, up_a[-1], presentation, tb)
    rise_b = _rise(cell, clear, up_b[0], presentation, tb)[::-1]
    for before, middle, after in (
            ([], lambda: _around(cell, clear, up_a[-1], up_b[0], presentation, tb), []),
            ([], lambda: _via_home(cell, clear, up_a[-1], up_b[0], home, presentation, tb), []),
            ([rise_a], lambda: _around(cell, clear, rise_a[-1], rise_b[0], presentation, tb), [rise_b]),
            ([rise_a], lambda: _via_home(cell, clear, rise_a[-1], rise_b[0], home, presentation, tb), [rise_b]),
            ([], lambda: _staged(cell, clear, up_a[-1], up_b[0], presentation, tb), []),
            ([], lambda: _join(_staged(cell, clear, up_a[-1], home, presentation, tb),
                               lambda: _staged(cell, clear, home, up_b[0], presentation, tb)), [])):
        legs = middle()
        if legs is not None:
            legs = legs_a + [(leg, np.full(len(leg), tb)) for leg in before + legs + after] + \
                [(up_b, np.full(len(up_b), tb))]
            legs = [leg for leg in legs if len(leg[0]) > 1]
            if not clear.moves_hit([q for q, _ in legs], [presentation] * len(legs), [t for _, t in legs]).any():
                return legs
    if tb != ta:             # the lifted gun would sweep along the part: park at home for the ride along the track
        there = _around(cell, clear, up_a[-1], home, presentation, ta)
        back = _around(cell, clear, home, up_b[0], presentation, tb) if there is not None else None
        if back is not None:
            legs = ([(up_a, np.full(len(up_a), ta))] + [(leg, np.full(len(leg), ta)) for leg in there]
                    + [joint_move(cell, home, home, ta, tb)] + [(leg, np.full(len(leg), tb)) for leg in back]
                    + [(up_b, np.full(len(up_b), tb))])
            legs = [leg for leg in legs if len(leg[0]) > 1]
            if not clear.moves_hit([q for q, _ in legs], [presentation] * len(legs), [t for _, t in legs]).any():
                return legs
    return None


# Joint groups moved one after the other by _staged: the base (J1), the arm (J2, J3), the wrist (J4-J6).
_GROUPS = (np.r_[0], np.r_[1, 2], np.r_[3, 4, 5])


def _staged(cell, clear, qa, qb, presentation, track) -> list[np.ndarray] | None:
    """qa -> qb in two or three joint moves, the joint groups (_GROUPS) turned one after another in each order
    (e.g. the wrist first, then the arm, then the base), until one is clear of the part; None if none is."""
    from itertools import permutations

    for order in permutations(range(len(_GROUPS))):
        legs, q = [], qa
        for g in order:
            nxt = q.copy()
            nxt[_GROUPS[g]] = qb[_GROUPS[g]]
            if np.abs(nxt - q).max() > 1e-9:
                legs.append(joint_move(cell, q, nxt)[0])
            q = nxt
        if legs and not any(clear.move_hits(leg, presentation, track) for leg in legs):
            return legs
    return None


def _join(first, second):
    """Two route halves (second computed only when the first exists), or None."""
    if first is None:
        return None
    rest = second()
    return None if rest is None else first + rest


def _via_home(cell, clear, qa, qb, home, presentation, track) -> list[np.ndarray] | None:
    """qa -> home -> qb, each half around the part as in _around (home is where the robot parks, clear of it)."""
    first = _around(cell, clear, qa, home, presentation, track)
    second = _around(cell, clear, home, qb, presentation, track) if first is not None else None
    return None if second is None else first + second
