"""The value the reach stage hands on: joint solutions per pose and the painting pieces."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..robot.cell import CellConfig, Placement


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
    placement_share: share of the path samples reached in the placement search (1.0 for a fixed placement; for a
                   placement given to reach, the share reach reached).
    joints_deg:    (P, 6) controller joint angles, continuous along each piece; NaN where unreachable.
    track_mm:      (P,) robot position on its linear track (zeros without one).
    reachable:     (P,) bool.
    roll_deg:      (P,) chosen gun roll about the spray axis (relative to the transported reference x axis).
    tcp_rotation:  (P, 3, 3) chosen TCP orientation in the part frame (columns x, y, z; z = approach).
    path_ids:      (P,) as in the Paths value.
    reachable_counts: (n_paths, n_presentations) poses of each path each presentation reaches.
    unreachable:   ((path, index_in_path, reason), ...) for every pose with reachable False.
    unreached_stretches: ((path, index_in_path, length_mm, reason), ...) runs of the densified motion that no piece
                   paints (index: the pose at or before the run's start), e.g. the middle of a straight pass whose
                   two end poses are reached: what `unreachable` does not see.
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
    unreached_stretches: tuple[tuple[int, int, float, str], ...]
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
