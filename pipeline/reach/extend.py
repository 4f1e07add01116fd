"""A program's Reach grown by more paths, solving only those (extend_reach), or cut to some of its paths
(select_reach): paths are independent in reach once the part's placement is fixed."""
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


def select_reach(previous: Reach, keep: np.ndarray) -> Reach:
    """The Reach of some of previous's paths (keep: path ids, increasing), renumbered 0..len(keep)-1 in that order,
    as `reach` gives it for those paths at previous's placement."""
    keep = np.asarray(keep, int)
    new_id = np.full(previous.reachable_counts.shape[0], -1)
    new_id[keep] = np.arange(len(keep))
    poses, dense = new_id[previous.path_ids] >= 0, new_id[previous.dense_path_ids] >= 0
    pose_at, dense_at = np.cumsum(poses) - 1, np.cumsum(dense) - 1

    def kept(problems):
        return tuple((int(new_id[path]), *rest) for path, *rest in problems if new_id[path] >= 0)

    pieces = tuple(replace(pc, path=int(new_id[pc.path]), dense=dense_at[pc.dense]) for pc in previous.pieces
                   if new_id[pc.path] >= 0)
    cut = {name: getattr(previous, name)[poses] for name in (
        "presentation", "joints_deg", "track_mm", "reachable", "roll_deg", "tcp_rotation")}
    cut |= {name: getattr(previous, name)[dense] for name in (
        "dense_is_pose", "dense_positions_mm", "dense_tcp_rotation", "dense_joints_deg", "dense_reachable",
        "dense_presentation")}
    return replace(previous, **cut, path_ids=new_id[previous.path_ids[poses]],
                   reachable_counts=previous.reachable_counts[keep], unreachable=kept(previous.unreachable),
                   unreached_stretches=kept(previous.unreached_stretches), broken_moves=kept(previous.broken_moves),
                   pieces=pieces, dense_pose_index=pose_at[previous.dense_pose_index[dense]],
                   dense_path_ids=new_id[previous.dense_path_ids[dense]])
