"""extend_reach(): a program's Reach grown by more paths, solving only those (paths are independent in reach once
the part's placement is fixed)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..paths import Paths
from ..robot.cell import CellConfig
from .result import Reach
from .solve import reach


def extend_reach(previous: Reach, more: Paths, cell: CellConfig, part_bounds_mm: np.ndarray | None = None,
                 mesh=None) -> Reach:
    """The Reach of `previous`'s paths followed by `more` (their path ids after previous's), as `reach` gives it for
    the concatenated paths at previous's placement: previous's poses, pieces and problems kept as they are, only
    `more` solved. part_bounds_mm and mesh as given to the reach that made `previous`."""
    new = reach(more, cell, part_bounds_mm, mesh, placement=previous.placement)
    if not np.allclose(new.part_to_base, previous.part_to_base):
        raise ValueError("extend_reach: the part bounds differ from those previous was reached with")
    paths0 = previous.reachable_counts.shape[0]
    poses0, dense0 = len(previous.path_ids), len(previous.dense_path_ids)

    def shifted(problems):
        return tuple((path + paths0, *rest) for path, *rest in problems)

    pieces = tuple(replace(pc, path=pc.path + paths0, dense=pc.dense + dense0) for pc in new.pieces)
    cat = {name: np.concatenate([getattr(previous, name), getattr(new, name)]) for name in (
        "presentation", "joints_deg", "track_mm", "reachable", "roll_deg", "tcp_rotation", "dense_is_pose",
        "dense_positions_mm", "dense_tcp_rotation", "dense_joints_deg", "dense_reachable", "dense_presentation")}
    return replace(previous, **cat, path_ids=np.r_[previous.path_ids, new.path_ids + paths0],
                   reachable_counts=np.vstack([previous.reachable_counts, new.reachable_counts]),
                   unreachable=previous.unreachable + shifted(new.unreachable),
                   unreached_stretches=previous.unreached_stretches + shifted(new.unreached_stretches),
                   broken_moves=previous.broken_moves + shifted(new.broken_moves), pieces=previous.pieces + pieces,
                   dense_pose_index=np.r_[previous.dense_pose_index, new.dense_pose_index + poses0],
                   dense_path_ids=np.r_[previous.dense_path_ids, new.dense_path_ids + paths0])
