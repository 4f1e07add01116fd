"""Spray paths in the part frame: the value that flows from the dataset, the planner and the concatenation
onwards, plus the conversion between approach vectors and the PaintNet Euler angles."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

# PaintNet/MaskPlanner convention: R = Rotation.from_euler('yzx', [B, C, A], degrees=True), approach = R @ e_x.
EULER_ORDER = "yzx"


@dataclass(frozen=True)
class Paths:
    """Ordered spray paths of one part.

    positions_mm: (P, 3) paint deposition points (120 mm in front of the nozzle), part frame.
    approach:     (P, 3) unit vectors from the nozzle towards the surface.
    path_ids:     (P,) int, grouped and in time order, contiguous 0..n_paths-1.
    """

    positions_mm: np.ndarray
    approach: np.ndarray
    path_ids: np.ndarray

    def __post_init__(self):
        n = len(self.positions_mm)
        if self.positions_mm.shape != (n, 3) or self.approach.shape != (n, 3) or self.path_ids.shape != (n,):
            raise ValueError(
                f"Paths arrays disagree: positions {self.positions_mm.shape}, approach {self.approach.shape}, "
                f"path_ids {self.path_ids.shape}"
            )

    @classmethod
    def from_list(cls, paths: Sequence[tuple[np.ndarray, np.ndarray]]) -> "Paths":
        """Build from [(positions_mm (n_i, 3), approach (n_i, 3)), ...]; empty paths are skipped."""
        kept = [(np.asarray(p, float), np.asarray(a, float)) for p, a in paths if len(p) > 0]
        if not kept:
            return cls(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=int))
        ids = np.concatenate([np.full(len(p), i, dtype=int) for i, (p, _) in enumerate(kept)])
        return cls(np.concatenate([p for p, _ in kept]), np.concatenate([a for _, a in kept]), ids)

    @property
    def n_paths(self) -> int:
        return int(self.path_ids.max()) + 1 if len(self.path_ids) else 0

    def __iter__(self) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Yields (positions_mm (n_i, 3), approach (n_i, 3)) per path, in id order."""
        bounds = np.flatnonzero(np.diff(self.path_ids)) + 1
        for sl in np.split(np.arange(len(self.path_ids)), bounds):
            if len(sl):
                yield self.positions_mm[sl], self.approach[sl]

    @property
    def starts(self) -> np.ndarray:
        """(n_paths + 1,) index of each path's first pose in the arrays, and their length at the end."""
        return np.r_[0, np.cumsum(np.bincount(self.path_ids, minlength=self.n_paths))]

    def lengths_mm(self) -> np.ndarray:
        """(n_paths,) polyline length of each path."""
        return np.array([np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p, _ in self])


def approach_to_euler_deg(approach: np.ndarray) -> np.ndarray:
    """(n, 3) unit approach vectors -> (n, 3) angles [A, B, C] in degrees with R(A,B,C) @ e_x == approach.

    The roll about the spray axis is free (the gun is rotation-symmetric); we take A = 0, which gives
    approach = (cosC cosB, sinC cosB, -sinB).
    """
    a = np.asarray(approach, float)
    b = -np.arcsin(np.clip(a[:, 2], -1.0, 1.0))
    c = np.arctan2(a[:, 1], a[:, 0])
    return np.degrees(np.stack([np.zeros(len(a)), b, c], axis=1))


def euler_deg_to_approach(abc_deg: np.ndarray) -> np.ndarray:
    """(n, 3) PaintNet angles [A, B, C] in degrees -> (n, 3) approach vectors R @ e_x."""
    abc = np.asarray(abc_deg, float)
    rot = Rotation.from_euler(EULER_ORDER, abc[:, [1, 2, 0]], degrees=True)
    return rot.apply(np.array([1.0, 0.0, 0.0]))
