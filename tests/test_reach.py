"""Reachability: every pose solved or reported, presentations chosen per path, continuous joint paths."""
from dataclasses import replace

import numpy as np
import pytest

from ocmg.paths import Paths
from ocmg.reach import reach
from ocmg.robot.cell import PresentationConfig, default_cell
from ocmg.robot.model import KUKA_KR16_2

CUBOID = np.array([[-750.0, -300.0, -300.0], [750.0, 300.0, 300.0]])     # a 1.5 m long cuboid, centred


def stroke(a, b, approach, step_mm=10.0):
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = int(np.ceil(np.linalg.norm(b - a) / step_mm)) + 1
    return np.linspace(a, b, n), np.tile(np.asarray(approach, float), (n, 1))


def test_far_pose_is_reported_with_its_path_and_index():
    cell = replace(default_cell(), presentation=PresentationConfig(kind="fixed"))
    good = stroke([-200, -200, 0], [-200, 200, 0], [1, 0, 0])
    far = (good[0].copy(), good[1].copy())
    far[0][7] += [-5000.0, 0.0, 0.0]                                     # 5 m further out than its neighbours
    paths = Paths.from_list([good, far])
    r = reach(paths, cell, part_bounds_mm=np.array([[-200.0, -300, -300], [200, 300, 300]]))
    assert r.reachable[r.path_slice(0)].all()
    assert r.unreachable == ((1, 7, "out of reach"),)
    j = r.joints_deg[r.path_slice(1)]
    assert np.isnan(j[7]).all() and not np.isnan(np.delete(j, 7, axis=0)).any()
    assert r.reachable.sum() == len(paths.path_ids) - 1


def test_cuboid_back_side_is_reached_from_another_turntable_index():
    cell = default_cell()                                                # turntable 0/90/180/270, auto placement
    front = stroke([-750, -250, 0], [-750, 250, 0], [1, 0, 0])           # face towards the robot at index 0
    back = stroke([750, -250, 0], [750, 250, 0], [-1, 0, 0])             # the far face
    r = reach(Paths.from_list([front, back]), cell, part_bounds_mm=CUBOID)
    assert (r.presentation[r.path_slice(0)] == 0).all()
    assert r.reachable_counts[1, 0] == 0                                 # the back is out of reach at index 0 ...
    assert (r.presentation[r.path_slice(1)] == 2).all()                  # ... and fully reached at 180 degrees
    assert [(pc.path, pc.presentation) for pc in r.pieces] == [(0, 0), (1, 2)]
    assert r.reachable.all() and r.unreachable == ()


@pytest.mark.parametrize("robot", [None, KUKA_KR16_2], ids=["irb52", "kr16"])
def test_joints_follow_the_poses_continuously(robot):
    cell = replace(default_cell(), presentation=PresentationConfig(kind="fixed"))
    if robot is not None:
        cell = cell.with_robot(robot)
    # a wavy stroke with a tilting spray direction
    t = np.linspace(0, 1, 60)
    pos = np.stack([-200 + 30 * np.sin(6 * t), -300 + 600 * t, 100 * np.cos(4 * t)], axis=1)
    app = np.stack([np.ones_like(t), 0.3 * np.sin(5 * t), -0.3 * t], axis=1)
    app /= np.linalg.norm(app, axis=1, keepdims=True)
    paths = Paths.from_list([(pos, app)])
    r = reach(paths, cell, part_bounds_mm=np.array([[-250.0, -400, -300], [250, 400, 300]]))
    assert r.reachable.all()
    tcp = cell.tcp_poses(r.joints_deg)
    T = r.part_to_base[r.presentation]
    np.testing.assert_allclose(tcp[:, :3, 3], np.einsum("nij,nj->ni", T[:, :3, :3], pos) + T[:, :3, 3], atol=1e-6)
    np.testing.assert_allclose(tcp[:, :3, 2], np.einsum("nij,nj->ni", T[:, :3, :3], app), atol=1e-9)
    assert np.abs(np.diff(r.dense_joints_deg, axis=0)).max() < 10.0     # no jumps between 10 mm samples
    lim = cell.robot.limits_deg
    assert ((r.joints_deg >= lim[:, 0]) & (r.joints_deg <= lim[:, 1])).all()
    assert (np.abs(r.joints_deg[:, 4]) >= cell.reach.wrist_singularity_deg).all()


def test_sparse_poses_are_checked_between_them():
    """Two poses 600 mm apart give the same motion as the same stroke sampled every 10 mm."""
    cell = replace(default_cell(), presentation=PresentationConfig(kind="fixed"))
    bounds = np.array([[-250.0, -400, -300], [250, 400, 300]])
    dense = reach(Paths.from_list([stroke([-200, -300, 0], [-200, 300, 0], [1, 0, 0])]), cell, bounds)
    sparse = reach(Paths.from_list([stroke([-200, -300, 0], [-200, 300, 0], [1, 0, 0], step_mm=600.0)]), cell,
                   bounds)
    assert len(sparse.joints_deg) == 2 and len(sparse.dense_joints_deg) == len(dense.dense_joints_deg) == 61
    np.testing.assert_allclose(sparse.dense_joints_deg, dense.dense_joints_deg, atol=1e-6)
    np.testing.assert_allclose(sparse.dense_positions_mm, dense.dense_positions_mm, atol=1e-9)


def test_wrist_joint_winding_past_its_limit_unwinds_once():
    """J6 (+-400 deg on the IRB 52) turning steadily through 900 deg: it starts low enough to use the whole range,
    runs continuously to its limit, unwinds by 360 once, and goes on."""
    from ocmg.reach.pieces import unwrap_path
    from ocmg.reach.states import wrapping_joints

    cell = default_cell()
    turn = np.arange(0.0, 900.0, 10.0)
    joints = np.zeros((len(turn), 6))
    joints[:, 4] = 30.0
    joints[:, 5] = (turn + 180.0) % 360.0 - 180.0                      # what IK reports: angles in [-180, 180)
    out = unwrap_path(joints, np.ones(len(turn), bool), cell.robot.limits_deg, wrapping_joints(cell))
    steps = np.diff(out[:, 5])
    assert np.count_nonzero(np.abs(steps) > 30.0) == 1                 # exactly one unwind
    assert (out[:, 5] <= 400.0).all() and (out[:, 5] >= -400.0).all()
    assert out[0, 5] < -350.0                                          # 700+ deg of the turn before unwinding
    np.testing.assert_allclose(steps[np.abs(steps) <= 30.0], 10.0)


def test_extending_a_reach_with_more_paths_equals_reaching_them_all_at_its_placement():
    """Repair adds paths to a reached program: extend_reach solves only those, and the program it describes is the
    one reach gives for all the paths at the same placement (poses, pieces, problems, dense samples)."""
    from ocmg.reach import extend_reach

    cell = default_cell()
    front = stroke([-750, -250, 0], [-750, 250, 0], [1, 0, 0])
    back = stroke([750, -250, 0], [750, 250, 0], [-1, 0, 0])
    side = stroke([-500, -300, -100], [500, -300, -100], [0, 1, 0])
    far = (front[0] + [-5000.0, 0.0, 0.0], front[1])                    # unreachable: its problems move along
    first = reach(Paths.from_list([front, back]), cell, part_bounds_mm=CUBOID)
    grown = extend_reach(first, Paths.from_list([side, far]), cell, part_bounds_mm=CUBOID)
    whole = reach(Paths.from_list([front, back, side, far]), cell, part_bounds_mm=CUBOID, placement=first.placement)
    assert np.array_equal(grown.path_ids, whole.path_ids)
    for name in ("presentation", "reachable", "joints_deg", "dense_pose_index", "dense_path_ids", "dense_joints_deg"):
        np.testing.assert_allclose(getattr(grown, name), getattr(whole, name), err_msg=name)
    assert grown.unreachable == whole.unreachable and len(grown.unreachable) == len(far[0])
    assert [(pc.path, pc.presentation, pc.dense.tolist()) for pc in grown.pieces] == \
        [(pc.path, pc.presentation, pc.dense.tolist()) for pc in whole.pieces]
    assert np.array_equal(grown.reachable_counts, whole.reachable_counts)


def test_a_reach_cut_to_some_of_its_paths_equals_reaching_those_alone_at_its_placement():
    """Pruning drops paths from a reached program: select_reach keeps the others' solutions, renumbered, as reach
    gives them for those paths alone (the unreachable path's problems gone with it)."""
    from ocmg.reach import select_reach

    cell = default_cell()
    front = stroke([-750, -250, 0], [-750, 250, 0], [1, 0, 0])
    far = (front[0] + [-5000.0, 0.0, 0.0], front[1])
    back = stroke([750, -250, 0], [750, 250, 0], [-1, 0, 0])
    side = stroke([-500, -300, -100], [500, -300, -100], [0, 1, 0])
    whole = reach(Paths.from_list([front, far, back, side]), cell, part_bounds_mm=CUBOID)
    cut = select_reach(whole, np.array([0, 2, 3]))
    alone = reach(Paths.from_list([front, back, side]), cell, part_bounds_mm=CUBOID, placement=whole.placement)
    for name in ("path_ids", "presentation", "reachable", "joints_deg", "dense_pose_index", "dense_path_ids",
                 "dense_joints_deg", "dense_positions_mm", "reachable_counts"):
        np.testing.assert_allclose(getattr(cut, name), getattr(alone, name), err_msg=name)
    assert cut.unreachable == alone.unreachable == ()
    assert [(pc.path, pc.presentation, pc.dense.tolist()) for pc in cut.pieces] == \
        [(pc.path, pc.presentation, pc.dense.tolist()) for pc in alone.pieces]


def test_state_programme_finds_the_least_cost_sequence():
    """The per-pose choice of (roll, branch) state is the sequence of least joint motion plus posture cost, checked
    against every sequence of a small random problem (poses with no valid state passed over)."""
    import itertools

    from ocmg.reach.states import features, path_states, posture, POSTURE_WEIGHT_S2

    rng = np.random.default_rng(3)
    lim = np.array([[-170.0, 170.0], [-90.0, 150.0], [-200.0, 75.0], [-400.0, 400.0], [-120.0, 120.0],
                    [-400.0, 400.0]])
    wrap = (lim[:, 1] - lim[:, 0]) > 360.0
    weights, home = np.array([1.0, 1.0, 1.2, 0.5, 0.5, 0.4]), np.zeros(6)
    for trial in range(20):
        m, S = 5, 4
        cands = rng.uniform(-150.0, 150.0, (2, m, S, 6))
        valid = rng.random((2, m, S)) < 0.6
        valid[1, 2] = False                                    # a pose the second presentation cannot reach
        states, cost = path_states(cands, valid, weights, wrap, lim, home)
        def seq_cost(q):                                       # (n, 6) joints along the path
            f = np.zeros((len(q), 6 + wrap.sum()))
            for k in range(len(q)):
                features(q[k], weights, wrap, f[k])
            return np.sum(np.diff(f, axis=0) ** 2) + POSTURE_WEIGHT_S2 * sum(posture(r, lim, home) for r in q)

        for p in range(2):
            poses = [i for i in range(m) if valid[p, i].any()]
            best = min(seq_cost(cands[p, poses, list(seq)])
                       for seq in itertools.product(*[np.flatnonzero(valid[p, i]) for i in poses]))
            assert cost[p] == pytest.approx(best, rel=1e-9)
            assert valid[p, poses, states[p, poses]].all()
            assert seq_cost(cands[p, poses, states[p, poses]]) == pytest.approx(best, rel=1e-9)
