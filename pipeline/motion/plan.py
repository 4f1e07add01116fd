"""retime(): the reach result's pieces -> one timed program, and the samples joined into a Trajectory.

Motion plan: start at the cell's home posture; pieces run grouped by presentation in ascending order (one turntable
index per presentation used), within a presentation the piece whose start or end the robot reaches soonest first,
run from that end; before a presentation change the robot parks at home and the program waits index_time_s. Each
piece is an air move to its approach, the approach along the spray axis, the run-in (the piece's own line, gun
off), the piece with the gun on, the run-out and the retract. The run-in, the piece and the run-out are one timed
move, so the gun is switched on and off at painting speed. The end is home again.

No move the plan makes goes through the part: the robot always knows a clear way home (routed, or else back the way
it came with the gun off); a piece it cannot reach clear of the part from the last one is reached from its other
end, or else from home (either end), and a piece it cannot reach even from home is left unpainted and reported.
The robot body is checked against the part at every sample produced; where a sample touches it although the
postures around it passed, the step is marked and the program planned again around it (a piece cut there, a line
shortened, an air move routed); what still hits after REPLANS plans is listed like an unreachable pose (path,
index, link).
"""
from __future__ import annotations

import numpy as np

from ..paths import Paths
from ..reach import Piece, Reach
from ..robot.body import LINKS
from ..robot.cell import CellConfig
from .clearance import Clearance
from .moves import Move, fixed_orientation, merge_lines
from .piece_lines import PieceLines, air_ends, piece_lines
from .route import air, check_direct, direct
from .spray import (PAINT_SPEED_SHARE, open_ends, sample_times, speed_notes, spray_windows, straight_runs,
                    travel_mm, unsprayed_ends_mm)
from .timing import hold, time_move
from .trajectory import Trajectory


REPLANS = 2      # plans made again around body touches that only the timed samples found
HOLD_ROUNDS = 3  # timings of a painting move with the speeds its joints hold on straight stretches (_held_speeds)


def _order(rch: Reach, cell: CellConfig) -> list:
    """Pieces grouped by presentation (ascending), within each group the one whose start or end the robot reaches
    soonest first (the slowest joint's travel, track included), run from that end (the spray paints the same either
    way): pieces in one arm configuration run together, and the robot does not swing its base between
    neighbouring strokes."""
    painted = [pc for pc in rch.pieces if len(pc.dense) >= 2]
    if not painted:
        return []
    speed = np.r_[cell.robot.velocity_deg_s, cell.track.velocity_mm_s if cell.track is not None else 1.0]
    ends = np.array([[np.r_[pc.joints_deg[k], pc.track_mm[k]] for k in (0, -1)] for pc in painted]) / speed
    here = np.r_[cell.home_deg, 0.0] / speed
    out = []
    for p in sorted({pc.presentation for pc in painted}):
        todo = [i for i, pc in enumerate(painted) if pc.presentation == p]
        while todo:
            cost = np.abs(ends[todo] - here).max(2)                     # (todo, 2): from its start, from its end
            i, end = np.unravel_index(int(np.argmin(cost)), cost.shape)
            k = todo.pop(int(i))
            out.append(_reversed(painted[k]) if end else painted[k])
            here = ends[k, 1 - end]
    return out


def _reversed(pc: Piece) -> Piece:
    """A piece run from its end to its start."""
    return Piece(pc.path, pc.presentation, pc.dense[::-1], pc.joints_deg[::-1], pc.track_mm[::-1], pc.roll_deg[::-1])


def _way_in(cell: CellConfig, clear: Clearance, pc: Piece, ln: PieceLines, here, home: np.ndarray, track: float):
    """The air move into a piece: from here ((posture, track), or None at home or across a presentation change),
    else from home; the piece as ordered first, then run from its other end (its approach may lie in the open
    where the other one is boxed in). An end no route from home reaches is boxed in (a compartment's corner): from
    here only the direct move is tried into it, not the whole search for a route, which fails there too (and cost
    most of a deep cabinet's planning). Returns (route or None, whether via home, the piece, its lines)."""
    ends = ((pc, ln), (_reversed(pc), ln.reversed()))

    def from_home(piece, lines):         # found once per end: routes are kept in clear.routes
        return air(cell, clear, home, lines.approach[0], piece.presentation, track, lines.track_in)

    if here is not None:
        for piece, lines in ends:
            args = (cell, clear, here[0], lines.approach[0], piece.presentation, here[1], lines.track_in)
            route = direct(*args) or (air(*args) if from_home(piece, lines) is not None else None)
            if route is not None:
                return route, False, piece, lines
    for piece, lines in ends:
        route = from_home(piece, lines)
        if route is not None:
            return route, True, piece, lines
    return None, True, pc, ln


def retime(paths: Paths, rch: Reach, cell: CellConfig, mesh=None, clear: Clearance | None = None,
           paint_speeds_mm_s: np.ndarray | None = None) -> Trajectory:
    """Time the whole job. mesh: the part (trimesh, part frame, mm) for the clearance checks; None skips them.
    clear: the Clearance of an earlier retime of this part, reused where it fits (same mesh, cell and placement).
    paint_speeds_mm_s: (D,) the paint speed at each dense sample of rch (ocmg.modulate); None: the cell's paint
    speed everywhere. A piece's run-in and run-out run at the speed of its first and last sample.

    The body check at the timed samples can find a touch the checks while planning did not (they test postures a
    little apart, and a grazing capsule flickers between them): the steps between postures where that happens are
    marked in the Clearance and the program is planned again around them, up to REPLANS times."""
    if not np.array_equal(np.asarray(paths.path_ids), rch.path_ids):
        raise ValueError("retime: the Reach value was computed for different paths")
    problems: list[str] = [f"path {path}: piece cut after pose {i}: {why}" for path, i, why in rch.broken_moves]
    for pc in rch.pieces:
        if len(pc.dense) < 2:
            problems.append(f"path {pc.path}: pose {_pose(rch, pc, 0)} is reachable on its own "
                            f"from presentation {pc.presentation}, with no reachable neighbour; not painted")
    clear = Clearance.reuse(clear, mesh, cell, rch.part_to_base)
    for attempt in range(REPLANS + 1):
        moves, notes, left_out = _plan(rch, cell, clear, paths.n_paths, paint_speeds_mm_s)
        chunks, hits = _time_checked(cell, moves, clear)
        if attempt == REPLANS or not _mark_hit_steps(moves, chunks, hits, clear):
            break
    return _join(cell, rch, moves, chunks, hits, clear, problems + notes, left_out)


def _pose(rch: Reach, pc: Piece, k: int) -> int:
    """Index within its path of the pose at or before sample k of a piece."""
    return int(rch.dense_pose_index[pc.dense[k]]) - rch.path_slice(pc.path).start


def _split_known(rch: Reach, pc: Piece, clear: Clearance, problems: list) -> list[Piece]:
    """A piece cut at the steps the timed program found the robot body touching the part on (Clearance.mark_hits);
    the sub-pieces that still paint (>= 2 samples)."""
    bad = np.flatnonzero(clear.way_hits(pc.joints_deg, pc.presentation, pc.track_mm, known_only=True)[1:])
    out, start = [], 0
    for k in list(bad) + [len(pc.dense) - 1]:
        if k + 1 - start >= 2:
            out.append(Piece(pc.path, pc.presentation, pc.dense[start:k + 1], pc.joints_deg[start:k + 1],
                             pc.track_mm[start:k + 1], pc.roll_deg[start:k + 1]))
        start = k + 1
    problems += [f"path {pc.path}: piece cut after pose {_pose(rch, pc, int(k))}: the robot body would touch the "
                 "part on the way to the next sample" for k in bad]
    return out


def _plan(rch: Reach, cell: CellConfig, clear: Clearance, n_paths: int, paint_speeds_mm_s: np.ndarray | None):
    """The moves of the program (see the module docstring) -> (moves, problems, left_out)."""
    problems: list[str] = []
    home = np.asarray(cell.home_deg, float)
    m = cell.motion
    moves: list[Move] = []
    pieces = [sub for pc in _order(rch, cell) for sub in _split_known(rch, pc, clear, problems)]
    q, track, pres = home, 0.0, (pieces[0].presentation if pieces else 0)
    first_pres = pres
    painted = {pc.path for pc in pieces}
    problems += [f"path {path}: nothing reachable to paint; skipped" for path in range(n_paths)
                 if path not in painted]

    def air_legs(route, p):   # a leg at a fixed orientation (a lift off the part) is a linear move at approach speed
        return [Move("approach", legq, legt, -1, p, m.approach_speed_mm_s) if fixed_orientation(cell, legq) else
                Move("air", legq, legt, -1, p, m.air_speed_mm_s) for legq, legt in route]

    def way_home(at) -> list:
        """Legs (joints, track) home from `at`, all clear of the part: routed from the first place on the way back
        that has a route (a piece's retract end), else back the way the robot came, gun off. at: None (home) or
        (retract end (6,), track, presentation, the legs back to where it came from, the `at` it came from)."""
        legs = []
        while at is not None:
            q_end, t_end, p_end, back, came_from = at
            routed = air(cell, clear, q_end, home, p_end, t_end, t_end)
            if routed is not None:
                return legs + routed
            legs, at = legs + back, came_from
        return legs

    left_out: list[tuple[int, int]] = []
    here = None              # where the robot is, for way_home (None: at home)
    lines = piece_lines(cell, clear, pieces)
    check_direct(cell, clear, air_ends(pieces, lines, home))
    for pc, ln in zip(pieces, lines):
        # In: from here, or else home first (the clear way back) and in from there; from either end of the piece.
        route_in, via_home, pc, ln = _way_in(cell, clear, pc, ln, None if pc.presentation != pres or here is None
                                             else (q, track), home, track)
        p, t0, t1, approach, retract = pc.presentation, ln.track_in, ln.track_out, ln.approach, ln.retract
        run_in = ln.run_in
        stroke = np.concatenate([run_in[:-1], pc.joints_deg, ln.run_out[1:]])
        stroke_track = np.concatenate([ln.run_in_track[:-1], pc.track_mm, ln.run_out_track[1:]])
        if route_in is None:  # a program that drives through the part is worth less than one piece's paint
            problems.append(f"path {pc.path}: piece from pose {_pose(rch, pc, 0)} ({len(pc.dense)} samples) not "
                            "painted: no air move clear of the part reaches it")
            left_out.append((pc.path, len(pc.dense)))
            continue
        problems += ln.notes
        if via_home:
            moves += air_legs(way_home(here), pres)
            here = None
        if p != pres:
            moves.append(Move("wait", home[None], np.array([track]), -1, p, 0.0, cell.presentation.index_time_s))
            pres = p
        moves += air_legs(route_in, p)
        if len(approach) > 1:
            moves.append(Move("approach", approach, np.full(len(approach), t0), -1, p, m.approach_speed_mm_s))
        first = len(run_in) - 1
        speed = m.paint_speed_mm_s
        if paint_speeds_mm_s is not None:
            sp = paint_speeds_mm_s[pc.dense]
            speed = np.r_[np.full(len(run_in) - 1, sp[0]), sp, np.full(len(ln.run_out) - 1, sp[-1])]
        moves.append(Move("paint", stroke, stroke_track, pc.path, p, speed,
                           paint=(first, first + len(pc.joints_deg) - 1)))
        if len(retract) > 1:
            moves.append(Move("retract", retract, np.full(len(retract), t1), -1, p, m.approach_speed_mm_s))
        # The way back out (every leg of it checked clear), should no route home be found from here.
        back = [(retract[::-1], np.full(len(retract), t1)), (stroke[::-1], stroke_track[::-1]),
                (approach[::-1], np.full(len(approach), t0))]
        back = [leg for leg in back + [(legq[::-1], legt[::-1]) for legq, legt in route_in[::-1]] if len(leg[0]) > 1]
        q, track, here = retract[-1], t1, (retract[-1], t1, p, back, here)
    moves += air_legs(way_home(here), pres)
    if not moves:
        moves.append(Move("wait", home[None], np.zeros(1), -1, first_pres, 0.0, 0.0))
    return merge_lines(cell, moves), problems, tuple(left_out)


def _time_checked(cell: CellConfig, moves: list[Move], clear: Clearance):
    """Time every move, sample it (at most sample_dt_s apart, and exactly where the gun switches) and check the
    robot body at every sample; a move whose cubic spline swings into the part between the postures the checks
    passed is timed again through the monotone spline, where toppra can time it. Moves an earlier plan timed
    (clear.timed: (chunk, hits) by _move_key) are taken from there. Returns (chunks, hits per chunk (k, 4))."""
    done = clear.timed
    keys = [_move_key(mv) for mv in moves]
    new = [i for i, key in enumerate(keys) if key not in done]
    chunks = [_timed(cell, moves[i]) for i in new]
    if chunks:
        hits = clear.link_hits(np.concatenate([c["q"] for c in chunks]), np.concatenate([c["pres"] for c in chunks]),
                               np.concatenate([c["track"] for c in chunks]))
        hits = np.split(hits, np.cumsum([len(c["q"]) for c in chunks])[:-1])
    for i, c, h in zip(new, chunks, hits if chunks else []):
        mv = moves[i]
        if mv.kind != "wait" and c["duration"] > 0.0 and h.any():
            try:
                c = _timed(cell, mv, monotone=True)
                h = clear.link_hits(c["q"], mv.presentation, c["track"])
            except RuntimeError:   # toppra finds no timing on it: keep the cubic one (the final check reports)
                pass
        done[keys[i]] = (c, h)
    return [done[key][0] for key in keys], [done[key][1] for key in keys]


def _move_key(mv: Move) -> tuple:
    """What a move's timing depends on."""
    return (mv.kind, mv.path_id, mv.presentation, np.asarray(mv.speed_mm_s).tobytes(), mv.wait_s, mv.paint,
            mv.joints_deg.tobytes(),
            mv.track_mm.tobytes())


def _mark_hit_steps(moves: list[Move], chunks: list[dict], hits: list[np.ndarray], clear: Clearance) -> int:
    """Mark in clear the steps between a move's postures on which a timed sample has the body in the part; how
    many steps are new."""
    new = 0
    for mv, c, h in zip(moves, chunks, hits):
        bad = h.any(1)
        if mv.kind == "wait" or len(mv.joints_deg) < 2 or not bad.any():
            continue
        steps = np.clip(np.searchsorted(c["t_at"], c["t"][bad], side="right") - 1, 0, len(mv.joints_deg) - 2)
        new += clear.mark_hits(mv.joints_deg, mv.track_mm, mv.presentation, np.unique(steps))
    return new


def _join(cell: CellConfig, rch: Reach, moves: list[Move], chunks: list[dict], hits: list[np.ndarray],
          clear: Clearance, problems: list, left_out: tuple) -> Trajectory:
    """The timed moves' samples joined into a Trajectory, with the final checks."""
    keep = []
    t0 = 0.0
    problems = problems + speed_notes(moves, chunks)
    pending_change = True                        # the first sample states the presentation
    for mv, c, h in zip(moves, chunks, hits):
        pending_change |= mv.kind == "wait"
        if c["duration"] <= 0.0 and keep:
            continue                             # nothing moves; a pending presentation flag goes to the next sample
        sel = np.ones(len(c["t"]), bool)
        sel[0] = not keep                        # the shared end point of two moves is kept once
        change = np.zeros(len(c["t"]), bool)
        change[np.argmax(sel)] = pending_change
        keep.append(dict(c, t=t0 + c["t"], change=change, hits=h, sel=sel))
        pending_change = False
        t0 += c["duration"]
    cat = {k: np.concatenate([c[k][c["sel"]] for c in keep])
           for k in ("t", "q", "track", "xyz", "speed", "command", "change", "spray", "path", "pres", "hits")}
    tcp = cell.tcp_poses(cat["q"])                                      # robot base frame
    to_part = clear.to_part(cat["pres"], cat["track"])
    positions = np.einsum("nij,nj->ni", to_part[:, :3, :3], tcp[:, :3, 3]) + to_part[:, :3, 3]
    approach = np.einsum("nij,nj->ni", to_part[:, :3, :3], tcp[:, :3, 2])
    _final_check(clear, cat["q"], cat["track"], cat["pres"], cat["spray"], cat["path"], cat["hits"], rch, positions,
                 problems)
    return Trajectory(time_s=cat["t"], path_id=cat["path"].astype(int), positions_mm=positions, approach=approach,
                      speed_mm_s=cat["speed"], command_mm_s=cat["command"], spray=cat["spray"].astype(bool),
                      presentation=cat["pres"].astype(int),
                      presentation_change=cat["change"], joints_deg=cat["q"], tcp_pose_base=tcp,
                      problems=tuple(dict.fromkeys(problems)), track_mm=cat["track"], left_out=left_out)


def _timed(cell: CellConfig, mv: Move, monotone: bool = False) -> dict:
    """One move timed (time_move; a wait holds its posture) and sampled: times t (k,) from 0, at most sample_dt_s
    apart and exactly where the gun switches on and off; joints q, track, TCP xyz (cell frame), speed, spray, path id
    and presentation per sample, and the duration."""
    if mv.kind == "wait":
        fn, duration, t_at = hold(cell, mv.joints_deg[0], float(mv.track_mm[0])), mv.wait_s, None
    else:
        fn, duration, t_at = time_move(cell, mv.joints_deg, mv.track_mm, mv.speed_mm_s, optimal=mv.kind == "paint",
                                       monotone=monotone, linear=mv.kind != "air")
    dt = cell.motion.sample_dt_s
    speeds = np.asarray(mv.speed_mm_s, float)
    for _ in range(HOLD_ROUNDS if mv.paint is not None and duration > 0 else 0):
        slower = _held_speeds(cell, fn, t_at, speeds, mv.paint)   # each round's new ramps may be held slower too
        if slower is None:
            break
        speeds = slower
        fn, duration, t_at = time_move(cell, mv.joints_deg, mv.track_mm, speeds, monotone=monotone)

    def commanded(t):   # the commanded TCP speed at times t (between the move's samples: linear)
        return np.interp(t, t_at, speeds) if speeds.ndim else np.full(len(t), float(speeds))
    windows, late, open_mm = [], (0.0, 0.0), (None, None)
    if mv.paint is not None and duration > 0:   # the piece, between its first and last sample, at paint speed
        on, off = float(t_at[mv.paint[0]]), float(t_at[mv.paint[1]])
        windows = spray_windows(lambda t: fn(t)[3] / commanded(t), on, off, PAINT_SPEED_SHARE, dt)

        def xyz_at(t):
            return fn(t)[2]
        if cell.paint.without_run_in == "spray":   # ends with too little run-in or run-out to reach paint speed
            runs = (travel_mm(xyz_at, 0.0, on), travel_mm(xyz_at, off, duration))
            slow = (not windows or windows[0][0] > on + 1e-6, not windows or windows[-1][1] < off - 1e-6)
            opened = [r < cell.motion.braking_mm and s for r, s in zip(runs, slow)]
            windows = open_ends(windows, on, off, *opened)
            open_mm = tuple(r if o and windows else None for r, o in zip(runs, opened))
        late = unsprayed_ends_mm(xyz_at, on, off, windows)
    ts, spray = sample_times(duration, dt, windows)
    q, track, xyz, speed = fn(ts)
    return dict(t=ts, q=q, track=track, xyz=xyz, speed=speed, command=commanded(ts), spray=spray,
                path=np.where(spray, mv.path_id, -1),
                pres=np.full(len(ts), mv.presentation), duration=duration, t_at=t_at, unsprayed_ends_mm=late,
                open_ends_mm=open_mm)


def _held_speeds(cell: CellConfig, fn, t_at: np.ndarray, speeds: np.ndarray, paint: tuple[int, int]):
    """Where the robot's joints hold the TCP below the commanded speed on a straight stretch of a piece (near the
    wrist singularity, or at the edge of the reach), the speeds per sample of the move (m,) that command what the
    joints do there, down to the cell's [paint] min_speed_mm_s, so that the gun stays on at a slower, programmed
    speed instead of leaving a gap for repair; None where nothing changes. Slowing for a corner is left alone: the
    gun goes off there (a heavy spot otherwise)."""
    a, b = paint
    command = np.broadcast_to(speeds, (len(t_at),))[a:b + 1]
    _, _, xyz, held = fn(t_at[a:b + 1])
    slow = np.zeros(len(command), bool)
    for i, j in straight_runs(xyz, held < PAINT_SPEED_SHARE * command):
        slow[i:j] = True
    slow &= held >= cell.paint.min_speed_mm_s
    if not slow.any():
        return None
    out = np.array(np.broadcast_to(speeds, (len(t_at),)), float)
    out[a:b + 1][slow] = held[slow]
    return out


def _final_check(clear: Clearance, q, track, pres, spray, path, hits, rch: Reach, positions, problems: list) -> None:
    """The nozzle against the part on the samples actually produced, and the robot body's hits there (hits (n, 4)
    per link); each body hit is listed with the path and pose index nearest it (painting) or the sample index (air,
    approach, retract), and the link."""
    if clear.mesh is None:
        return
    nozzles = clear.nozzles(q, pres, track)
    # runs of consecutive samples in one presentation with the gun on, or off
    runs = np.split(np.arange(len(q)), np.flatnonzero((np.diff(pres) != 0) | (np.diff(spray) != 0)) + 1)
    bad = {}
    for r, c in zip(runs, clear.crossings_each([nozzles[r] for r in runs])):
        key = (int(pres[r[0]]), bool(spray[r[0]]))
        bad[key] = bad.get(key, 0) + int(c.sum())
    for (p, painting), n in sorted(bad.items()):
        if n:
            problems.append(f"presentation {p}: the nozzle is inside or crosses the part at {n} "
                            f"{'painting' if painting else 'air, approach or retract'} samples")
    bad = np.flatnonzero(hits.any(1))
    for run in np.split(bad, np.flatnonzero(np.diff(bad) > 1) + 1) if len(bad) else []:
        link = LINKS[int(np.argmax(hits[run].any(0)))]
        i = int(run[0])
        if spray[i]:
            sl = rch.path_slice(int(path[i]))
            k = int(np.argmin(np.linalg.norm(rch_positions(rch, sl) - positions[i], axis=1)))
            problems.append(f"path {int(path[i])}: pose {k}: the robot's {link} hits the part "
                            f"({len(run)} samples)")
        else:
            problems.append(f"samples {i}-{int(run[-1])} (air, approach or retract): the robot's {link} hits "
                            f"the part")


def rch_positions(rch: Reach, sl: slice) -> np.ndarray:
    """(n, 3) pose positions of one path (part frame), from the dense samples that are poses."""
    pose = rch.dense_positions_mm[rch.dense_is_pose]
    return pose[sl]
