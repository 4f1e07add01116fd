"""The straight lines around each painted piece: its run-in and run-out on the piece's own line (the gun off, so it
switches at paint speed), the approach and retract along the spray axis, and the air moves they most likely need."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..reach import Piece
from ..robot.cell import CellConfig
from .clearance import Clearance
from .route import off_lines, run_lines


@dataclass
class PieceLines:
    """The straight lines around one piece: run-in (ending at its first posture) and run-out, joints (m, 6) and
    track (m,) each; approach (ending where the run-in starts) and retract (from the run-out's end), joints (m, 6)
    at the run-in's first and the run-out's last track position; the lines the robot's limits shortened,
    (which, mm got, mm asked) each, of path `path`."""

    run_in: np.ndarray
    run_in_track: np.ndarray
    run_out: np.ndarray
    run_out_track: np.ndarray
    approach: np.ndarray
    retract: np.ndarray
    shortened: tuple
    path: int

    @property
    def notes(self) -> list[str]:
        return [f"path {self.path}: {what} shortened to {got:.0f} mm of {want:g} mm (robot limits)"
                for what, got, want in self.shortened]

    def reversed(self) -> "PieceLines":
        """The lines of the piece run from its end (plan._reversed): run-in and run-out swapped and turned
        round, the retract the approach and the approach the retract."""
        swap = {"approach": "retract", "retract": "approach"}
        return PieceLines(self.run_out[::-1], self.run_out_track[::-1], self.run_in[::-1], self.run_in_track[::-1],
                          self.retract[::-1], self.approach[::-1],
                          tuple((swap[what], got, want) for what, got, want in self.shortened), self.path)

    @property
    def track_in(self) -> float:
        return float(self.run_in_track[0])

    @property
    def track_out(self) -> float:
        return float(self.run_out_track[-1])


def piece_lines(cell: CellConfig, clear: Clearance, pieces: list[Piece]) -> list[PieceLines]:
    """The PieceLines of every piece (solved for all at once): runs run_in_mm, approach_mm and retract_mm long, every
    one cut short at the sample before the robot body would touch the part (the air move that follows is routed
    around)."""
    if not pieces:
        return []
    m = cell.motion
    pres = [pc.presentation for pc in pieces]

    def cut(moves, tracks):
        hits = clear.way_hits_each(moves, pres, tracks)
        return [1 + (int(np.argmax(h[1:])) if h[1:].any() else len(h) - 1) for h in hits]

    ends = {}
    for side, (a, b) in (("in", (0, 1)), ("out", (-1, -2))):
        got = run_lines(cell, np.stack([pc.joints_deg[a] for pc in pieces]),
                        np.stack([pc.joints_deg[b] for pc in pieces]), m.run_in_mm,
                        [pc.track_mm[a] for pc in pieces], [pc.track_mm[b] for pc in pieces])
        n = cut([q for q, _ in got], [t for _, t in got])
        ends[side] = [(q[:k], t[:k]) for (q, t), k in zip(got, n)]
    approach, got_in = off_lines(cell, np.stack([q[-1] for q, _ in ends["in"]]), m.approach_mm)
    retract, got_out = off_lines(cell, np.stack([q[-1] for q, _ in ends["out"]]), m.retract_mm)
    approach = [q[:k] for q, k in zip(approach, cut(approach, [t[-1] for _, t in ends["in"]]))]
    retract = [q[:k] for q, k in zip(retract, cut(retract, [t[-1] for _, t in ends["out"]]))]
    out = []
    for k, pc in enumerate(pieces):
        short = tuple((what, float(got), want) for what, got, want in (("approach", got_in[k], m.approach_mm),
                                                                        ("retract", got_out[k], m.retract_mm))
                      if want > 0 and got < want - 1.0)
        (qi, ti), (qo, to) = ends["in"][k], ends["out"][k]
        out.append(PieceLines(qi[::-1], ti[::-1], qo, to, approach[k][::-1], retract[k], short, pc.path))
    return out


def air_ends(pieces: list[Piece], lines: list[PieceLines], home: np.ndarray) -> list[tuple]:
    """The air moves the plan will most likely ask for, (from, to, presentation, track from, track to) each: from one
    piece's retract to the next one's approach in the same presentation, from home to the first piece of a
    presentation and from its last one home."""
    out = []
    for k, (pc, ln) in enumerate(zip(pieces, lines)):
        prev = pieces[k - 1] if k else None
        t_prev = lines[k - 1].track_out if prev is not None else 0.0
        p = pc.presentation
        if prev is not None and prev.presentation == p:
            out.append((lines[k - 1].retract[-1], ln.approach[0], p, t_prev, ln.track_in))
        else:
            out.append((home, ln.approach[0], p, t_prev, ln.track_in))
        if k == len(pieces) - 1 or pieces[k + 1].presentation != p:
            out.append((ln.retract[-1], home, p, ln.track_out, ln.track_out))
    return out
