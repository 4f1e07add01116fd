"""The clearance test of the moves around the painting: the robot body (robot.body capsules) and the nozzle against
the part mesh, remembering the moves already checked so that routes never check one twice."""
from __future__ import annotations

import numpy as np

from ..rays import mesh_rays
from ..robot.body import LINKS, body_hits, fill_steps
from ..robot.cell import CellConfig


def _rows(joints_deg: np.ndarray, track_mm: np.ndarray, presentation: int) -> np.ndarray:
    """(m, 8) postures with their track position and presentation, rounded to compare."""
    return np.round(np.c_[joints_deg, track_mm, np.full(len(joints_deg), presentation)], 6) + 0.0   # (no -0.0)


def _step_key(a: np.ndarray, b: np.ndarray) -> bytes:
    """A step between two _rows, either way round."""
    return (np.r_[a, b] if tuple(a) <= tuple(b) else np.r_[b, a]).tobytes()


class Clearance:
    """The robot against the part mesh (part frame): link capsules (robot.body) and nozzle segment crossings by
    embree rays, plus an inside test of the nozzle when the mesh is watertight. Without a mesh nothing collides.
    Steps between postures on which a timed program had the body touch the part (mark_hits) count as hits.
    What it finds stays valid for the same mesh, cell and placement (reuse): one Clearance serves every retime of a
    part there, so the routes and timed moves an earlier program found are not searched for again."""

    def __init__(self, mesh, cell: CellConfig, part_to_base: np.ndarray):
        self.mesh = mesh
        self.cell = cell
        self._known: set[bytes] = set()
        self._known_rows: set[bytes] = set()                     # the postures at either end of a marked step
        self._moves_checked: dict[tuple, bool] = {}              # moves_hit() by move, until the next new mark
        self.routes: dict = {}                                   # air(): the routes found, by their ends
        self.timed: dict = {}                                    # retime(): moves timed and checked, by content
        self.part_to_base = np.array(part_to_base, float)
        self.base_to_part = np.linalg.inv(part_to_base)          # (P, 4, 4), the base at track position 0
        lo, hi = mesh.bounds if mesh is not None else (np.zeros(3), np.zeros(3))
        self.lo = lo - cell.motion.clearance_mm                 # the part's bounding box grown by the clearance
        self.hi = hi + cell.motion.clearance_mm
        self.centre = (lo + hi) / 2

    @classmethod
    def reuse(cls, clear: Clearance | None, mesh, cell: CellConfig, part_to_base: np.ndarray) -> Clearance:
        """`clear` if it is the one for that mesh, cell and placement (P, 4, 4), else a new one."""
        if (clear is not None and mesh is clear.mesh and cell is clear.cell
                and np.array_equal(part_to_base, clear.part_to_base)):
            return clear
        return cls(mesh, cell, part_to_base)

    def to_part(self, presentation, track_mm) -> np.ndarray:
        """(m, 4, 4) robot base -> part frame for presentations (m,) or one, and track positions (m,)."""
        track = np.atleast_1d(np.asarray(track_mm, float))
        return self.cell.along_track(self.base_to_part[presentation], track)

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

    def nozzles(self, joints_deg: np.ndarray, presentation, track_mm=0.0) -> np.ndarray:
        """(m, 6) -> (m, 3) nozzle positions in the part frame."""
        p = self.cell.nozzle_positions(joints_deg)
        T = self.to_part(presentation, np.broadcast_to(track_mm, len(p)))
        return np.einsum("nij,nj->ni", T[:, :3, :3], p) + T[:, :3, 3]

    def crossings_each(self, polylines: list) -> list[np.ndarray]:
        """Nozzle polylines (m_i, 3) in the part frame -> (m_i,) bool each: the point is inside, or the segment
        ending there crosses the surface; all in one ray query."""
        out = [np.zeros(len(p), bool) for p in polylines]
        if self.mesh is None or not polylines:
            return out
        points = np.concatenate(polylines)
        bad = self.mesh.contains(points) if self.mesh.is_watertight and len(points) else np.zeros(len(points), bool)
        if len(points) > 1:
            d = np.diff(points, axis=0)
            length = np.linalg.norm(d, axis=1)
            first = np.cumsum([len(p) for p in polylines])[:-1]
            within = np.ones(len(d), bool)
            within[first[(first > 0) & (first < len(points))] - 1] = False    # no segment between two polylines
            use = (length > 1e-9) & within
            if use.any():
                crossing = ~mesh_rays(self.mesh).clear(points[:-1][use], d[use] / length[use, None], length[use])
                bad[1:][np.flatnonzero(use)[crossing]] = True
        return np.split(bad, np.cumsum([len(p) for p in polylines])[:-1])

    def link_hits(self, joints_deg: np.ndarray, presentation, track_mm=0.0) -> np.ndarray:
        """(m, 6) -> (m, 4) bool per link of robot.body.LINKS touching the part."""
        if self.mesh is None:
            return np.zeros((len(joints_deg), len(LINKS)), bool)
        T = self.to_part(presentation, np.broadcast_to(track_mm, len(joints_deg)))
        return body_hits(self.cell.robot, self.cell.flange_to_nozzle(), self.mesh, joints_deg, T)

    def mark_hits(self, joints_deg: np.ndarray, track_mm: np.ndarray, presentation: int, steps) -> int:
        """Record steps k -> k + 1 of a move's postures (m, 6), track (m,) as touching the part; how many are new."""
        rows = _rows(joints_deg, track_mm, presentation)
        before = len(self._known)
        for k in steps:
            self._known.add(_step_key(rows[k], rows[k + 1]))
            self._known_rows |= {rows[k].tobytes(), rows[k + 1].tobytes()}
        if len(self._known) > before:      # a move found clear may hold a step marked now (a hit stays a hit)
            self._moves_checked = {key: hit for key, hit in self._moves_checked.items() if hit}
        return len(self._known) - before

    def way_hits(self, joints_deg: np.ndarray, presentation: int, track_mm=0.0, known_only: bool = False):
        """(m, 6) postures of a move -> (m,) bool: the robot body touches the part at that posture or on the way to
        it from the one before (checked at the postures robot.body.fill_steps puts between them, which the move's
        timing passes through, and by the steps marked). known_only: the marked steps alone."""
        return self.way_hits_each([joints_deg], [presentation], [track_mm], known_only)[0]

    def way_hits_each(self, moves: list, presentations, tracks, known_only: bool = False) -> list[np.ndarray]:
        """way_hits of several moves (joints (m_i, 6), presentation, track (m_i,) or one) in one body check."""
        tracks = [np.broadcast_to(np.asarray(t, float), len(q)) for q, t in zip(moves, tracks)]
        out = [np.zeros(len(q), bool) for q in moves]
        if self.mesh is None or not moves:
            return out
        if self._known:
            for q, t, p, o in zip(moves, tracks, presentations, out):
                if len(q) > 1:
                    rows = _rows(q, t, p)
                    member = np.array([row.tobytes() in self._known_rows for row in rows])
                    for k in np.flatnonzero(member[:-1] & member[1:]):
                        o[k + 1] = _step_key(rows[k], rows[k + 1]) in self._known
        if known_only:
            return out
        filled = [fill_steps(q, t) for q, t in zip(moves, tracks)]
        hit = self.link_hits(np.concatenate([f[0] for f in filled]),
                             np.concatenate([np.full(len(f[0]), p) for f, p in zip(filled, presentations)]),
                             np.concatenate([f[1] for f in filled])).any(1)
        for o, (_, _, at), h in zip(out, filled, np.split(hit, np.cumsum([len(f[0]) for f in filled])[:-1])):
            o |= np.logical_or.reduceat(h, np.r_[0, at[:-1] + 1]) if len(at) > 1 else h[at]
        return out

    def move_hits(self, joints_deg: np.ndarray, presentation: int, track_mm=0.0) -> bool:
        """Whether a move (m, 6) puts the robot body into the part or the nozzle across its surface."""
        return bool(self.moves_hit([joints_deg], [presentation], [track_mm])[0])

    def moves_hit(self, moves: list, presentations, tracks) -> np.ndarray:
        """move_hits of several moves (joints (m_i, 6), presentation, track (m_i,) or one) -> (k,) bool, in one
        body check and one ray query; a move checked before is answered from that check (routes try the same moves
        more than once)."""
        out = np.zeros(len(moves), bool)
        if self.mesh is None or not moves:
            return out
        tracks = [np.broadcast_to(np.asarray(t, float), len(q)) for q, t in zip(moves, tracks)]
        keys = [(q.tobytes(), int(p), t.tobytes()) for q, p, t in zip(moves, presentations, tracks)]
        todo = []
        for i, key in enumerate(keys):
            known = self._moves_checked.get(key)
            if known is None:
                todo.append(i)
            else:
                out[i] = known
        if not todo:
            return out
        moves, presentations, tracks = ([x[i] for i in todo] for x in (moves, presentations, tracks))
        nozzles = self.nozzles(np.concatenate(moves), np.repeat(presentations, [len(q) for q in moves]),
                               np.concatenate(tracks))
        nozzles = self.crossings_each(np.split(nozzles, np.cumsum([len(q) for q in moves])[:-1]))
        ways = self.way_hits_each(moves, presentations, tracks)
        for i, c, w in zip(todo, nozzles, ways):
            out[i] = self._moves_checked[keys[i]] = bool(c.any() or w.any())
        return out
