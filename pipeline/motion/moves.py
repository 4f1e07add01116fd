"""The moves of a program before timing (Move), and the joining of moves that run on one straight line."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..robot.cell import CellConfig
from .trajectory import SAME_ORIENTATION_RAD

_LINES = ("approach", "retract")   # the kinds of linear moves merge_lines joins


@dataclass
class Move:
    """One rest-to-rest move before timing: joints (m, 6) deg and track (m,) mm sampled densely along it (one posture
    for a wait). For a painting move, paint = (first, last) sample of the piece within it."""

    kind: str           # "paint", "approach", "retract", "air", "wait"
    joints_deg: np.ndarray
    track_mm: np.ndarray
    path_id: int
    presentation: int
    speed_mm_s: float | np.ndarray   # one TCP speed, or one per sample (m,): a painting move's modulated speeds
    wait_s: float = 0.0
    paint: tuple[int, int] | None = None


def fixed_orientation(cell: CellConfig, joints_deg: np.ndarray) -> bool:
    """Whether every posture of a move (m, 6) holds the gun at the orientation of its first (SAME_ORIENTATION_RAD)."""
    R = cell.tcp_poses(joints_deg)[:, :3, :3]
    cos = (np.einsum("ji,nji->n", R[0], R) - 1.0) / 2.0
    return bool(np.arccos(np.clip(cos, -1.0, 1.0)).max() < SAME_ORIENTATION_RAD)


def merge_lines(cell: CellConfig, moves: list[Move]) -> list[Move]:
    """Consecutive linear moves on one straight line (a retract and the lift that backs on off the part, a lift
    in and the approach) joined into one at the slower speed, so that the robot does not stop between them."""
    out: list[Move] = []
    for mv in moves:
        prev = out[-1] if out else None
        if (prev is not None and prev.kind in _LINES and mv.kind in _LINES and prev.presentation == mv.presentation
                and np.ptp(np.r_[prev.track_mm, mv.track_mm]) == 0.0 and
                np.array_equal(prev.joints_deg[-1], mv.joints_deg[0]) and _collinear(cell, prev, mv)):
            speed = min(float(prev.speed_mm_s), float(mv.speed_mm_s))
            out[-1] = Move(prev.kind, np.concatenate([prev.joints_deg, mv.joints_deg[1:]]),
                           np.concatenate([prev.track_mm, mv.track_mm[1:]]), -1, mv.presentation, speed)
        else:
            out.append(mv)
    return out


def _collinear(cell: CellConfig, a: Move, b: Move) -> bool:
    """Whether move b goes on along move a's straight line, the gun at one orientation."""
    T = cell.tcp_poses(np.stack([a.joints_deg[0], a.joints_deg[-1], b.joints_deg[-1]]))
    da, db = T[1, :3, 3] - T[0, :3, 3], T[2, :3, 3] - T[1, :3, 3]
    if np.linalg.norm(da) < 1e-6 or np.linalg.norm(db) < 1e-6:
        return False
    cos = da @ db / (np.linalg.norm(da) * np.linalg.norm(db))
    return bool(cos > 1.0 - 1e-6 and fixed_orientation(cell, np.concatenate([a.joints_deg, b.joints_deg])))
