"""Retiming: TCP speed capped while painting, robot limits held, air moves clear of the part, presentation changes."""
from dataclasses import replace

import numpy as np
import pytest
import trimesh

from ocmg.paths import Paths
from ocmg.reach import reach
from ocmg.motion import Trajectory, verify, retime
from ocmg.robot.cell import MotionConfig, PresentationConfig, TrackConfig, default_cell

FIXED = PresentationConfig(kind="fixed")


def stroke(a, b, approach, step_mm=10.0):
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = int(np.ceil(np.linalg.norm(b - a) / step_mm)) + 1
    return np.linspace(a, b, n), np.tile(np.asarray(approach, float), (n, 1))


def plan(path_list, cell, mesh):
    paths = Paths.from_list(path_list)
    r = reach(paths, cell, part_bounds_mm=mesh.bounds)
    return paths, r, retime(paths, r, cell, mesh)


def one_metre_parts():
    """A straight 1 m stroke across the front of a 0.4 x 1.2 x 0.6 m box, in a fixed cell."""
    cell = replace(default_cell(), presentation=FIXED)
    box = trimesh.creation.box((400.0, 1200.0, 600.0))
    return (cell, box) + plan([stroke([-200, -500, 0], [-200, 500, 0], [1, 0, 0])], cell, box)


@pytest.fixture(scope="module")
def one_metre():
    return one_metre_parts()


def test_one_metre_stroke_takes_about_four_seconds_at_the_cap(one_metre):
    cell, box, paths, r, traj = one_metre
    paint = traj.spray
    duration = traj.time_s[paint][-1] - traj.time_s[paint][0]
    assert 3.99 < duration < 4.05                     # 1000 mm / 250 mm/s: the run-in and run-out take the ramps
    assert traj.speed_mm_s[paint].max() <= 1.01 * 250.0
    assert traj.speed_mm_s[paint].min() > 0.97 * 250.0  # the gun is on only at painting speed
    # the gun is on exactly from the first to the last pose of the stroke
    np.testing.assert_allclose(traj.positions_mm[paint][[0, -1]], paths.positions_mm[[0, -1]], atol=1e-6)
    assert (traj.path_id[paint] == 0).all() and (traj.path_id[~paint] == -1).all()
    assert verify(traj, cell) == [] and traj.problems == ()


def test_samples_are_consistent(one_metre):
    cell, box, paths, r, traj = one_metre
    assert isinstance(traj, Trajectory)
    assert np.diff(traj.time_s).max() <= cell.motion.sample_dt_s + 1e-12
    T = r.part_to_base[traj.presentation]
    from_joints = np.einsum("nij,nj->ni", np.linalg.inv(T)[:, :3, :3], traj.tcp_pose_base[:, :3, 3] - T[:, :3, 3])
    assert np.abs(from_joints - traj.positions_mm).max() < 0.5             # joint spline vs Cartesian spline
    np.testing.assert_allclose(np.linalg.norm(traj.approach, axis=1), 1.0, atol=1e-9)
    np.testing.assert_allclose(traj.joints_deg[[0, -1]], [cell.home_deg] * 2, atol=1e-9)   # home to home
    assert traj.presentation_change[0] and traj.presentation_change.sum() == 1


def test_joint_velocity_limits_slow_the_stroke_down():
    """A robot whose joints cannot carry the TCP at paint speed: the stroke is slower than the cap everywhere, so
    the gun stays off (a film laid at the wrong speed is out of spec) and the problems say why."""
    slow_robot = replace(default_cell().robot, velocity_deg_s=(10.0,) * 6)
    cell = replace(default_cell(), presentation=FIXED).with_robot(slow_robot)
    box = trimesh.creation.box((400.0, 1200.0, 600.0))
    _, _, traj = plan([stroke([-200, -500, 0], [-200, 500, 0], [1, 0, 0])], cell, box)
    assert verify(traj, cell) == []
    joint_speed = np.abs(np.diff(traj.joints_deg, axis=0) / np.diff(traj.time_s)[:, None])
    assert joint_speed.max() <= 10.0 * 1.01
    assert traj.time_s[-1] > 10.0        # J1 alone sweeps ~50 deg at <= 10 deg/s (about 4 s at the cap)
    assert not traj.spray.any()
    assert any("never reaches paint speed" in p for p in traj.problems)


def test_verify_reports_a_trajectory_played_too_fast(one_metre):
    cell, box, paths, r, traj = one_metre
    fast = replace(traj, time_s=traj.time_s / 2, speed_mm_s=traj.speed_mm_s * 2)
    problems = verify(fast, cell)
    assert any("TCP speed" in p for p in problems) and any("between painting samples" in p for p in problems)
    slower_robot = replace(cell.robot, velocity_deg_s=(5.0,) * 6)
    assert any("J1 velocity" in p for p in verify(traj, cell.with_robot(slower_robot)))
    outside = traj.joints_deg.copy()
    outside[5, 4] = 130.0                                              # J5 limit is 115
    assert any("J5 spans" in p for p in verify(replace(traj, joints_deg=outside), cell))


def _nozzle_enters(box, nozzle):
    inside = box.contains(nozzle)
    d = np.diff(nozzle, axis=0)
    length = np.linalg.norm(d, axis=1)
    use = length > 1e-9
    loc, ray, _ = box.ray.intersects_location(nozzle[:-1][use], d[use] / length[use, None], multiple_hits=False)
    crosses = np.linalg.norm(loc - nozzle[:-1][use][ray], axis=1) <= length[use][ray]
    return inside.any() or crosses.any()


def test_air_moves_keep_the_nozzle_out_of_a_box():
    cell = replace(default_cell(), presentation=FIXED, placement="fixed", part_position_mm=(1000.0, 0.0, 800.0))
    box = trimesh.creation.box((300.0, 300.0, 300.0))
    left = stroke([-100, -150, 0], [100, -150, 0], [0, 1, 0])           # paint the -y side ...
    right = stroke([-100, 150, 0], [100, 150, 0], [0, -1, 0])          # ... then the +y side
    paths, r, traj = plan([left, right], cell, box)
    assert r.reachable.sum() >= 30 and traj.spray.any()
    T_inv = np.linalg.inv(r.part_to_base[0])
    nozzle = cell.nozzle_positions(traj.joints_deg) @ T_inv[:3, :3].T + T_inv[:3, 3]
    air = ~traj.spray
    runs = np.split(np.flatnonzero(air), np.flatnonzero(np.diff(np.flatnonzero(air)) > 1) + 1)
    assert not any(_nozzle_enters(box, nozzle[run]) for run in runs)
    # Not a vacuous check: going straight (in joint space) from the end of one side to the start of the other
    # would put the nozzle through the box.
    end0, start1 = np.flatnonzero(traj.path_id == 0)[-1], np.flatnonzero(traj.path_id == 1)[0]
    straight = np.linspace(traj.joints_deg[end0], traj.joints_deg[start1], 200)
    assert _nozzle_enters(box, cell.nozzle_positions(straight) @ T_inv[:3, :3].T + T_inv[:3, 3])
    assert verify(traj, cell) == [] and traj.problems == ()


def test_turntable_index_between_front_and_back_of_a_cuboid():
    cell = replace(default_cell(), motion=MotionConfig(paint_speed_mm_s=200.0))  # sample_dt_s 10 mm / 200 mm/s
    box = trimesh.creation.box((1500.0, 600.0, 600.0))
    front = stroke([-750, -250, 0], [-750, 250, 0], [1, 0, 0])
    back = stroke([750, -250, 0], [750, 250, 0], [-1, 0, 0])
    paths, r, traj = plan([back, front], cell, box)                      # listed back first on purpose
    assert [(pc.path, pc.presentation) for pc in r.pieces] == [(0, 2), (1, 0)]
    # paths run grouped by presentation: index 0 (front, path 1) first, then one index to 180 deg for the back
    painted = traj.path_id[traj.spray]
    assert painted[0] == 1 and painted[-1] == 0
    changes = np.flatnonzero(traj.presentation_change)
    assert len(changes) == 2 and changes[0] == 0
    i = changes[1]
    assert traj.presentation[i - 1] == 0 and traj.presentation[i] == 2
    home = np.asarray(cell.home_deg)
    waiting = np.abs(traj.joints_deg - home).max(1) < 1e-9
    assert waiting[i - 1] and waiting[i]                                # parked while the table turns
    j = i
    while waiting[j]:
        j += 1
    assert traj.time_s[j - 1] - traj.time_s[i - 1] >= cell.presentation.index_time_s - 1e-9
    assert verify(traj, cell) == [] and traj.problems == ()


@pytest.mark.slow
def test_no_air_move_goes_through_the_part_inside_an_open_crate():
    """The floor of an open crate, reached over its rim: the strokes fall into pieces in arm configurations that
    few air moves join. A piece the robot cannot reach from the last one goes via home; it leaves a piece the way it
    came when no route home is found; a piece no clear move reaches even from home is reported and left unpainted.
    The program touches the part nowhere and still paints most of the floor it reaches."""
    from helpers import open_crate

    from ocmg.motion.clearance import Clearance

    mesh = open_crate()
    rows = [np.stack([np.array([-600.0, 600.0])[:: 1 if i % 2 == 0 else -1], np.full(2, y), np.full(2, 20.0)], 1)
            for i, y in enumerate(np.arange(-400.0, 401.0, 100.0))]
    floor = np.concatenate(rows)
    paths = Paths.from_list([(floor, np.tile([0.0, 0.0, -1.0], (len(floor), 1)))])
    cell = default_cell()
    rch = reach(paths, cell, mesh.bounds, mesh)
    clear = Clearance(mesh, cell, rch.part_to_base)
    traj = retime(paths, rch, cell, mesh, clear)
    assert not any("hits the part" in p or "crosses" in p or "inside" in p for p in traj.problems), traj.problems
    assert not Clearance(mesh, cell, rch.part_to_base).link_hits(traj.joints_deg, traj.presentation,
                                                                 traj.track_mm).any()
    # A second program at that placement (repair's) reuses what the first found: nothing routed or timed anew.
    found = len(clear.routes), len(clear.timed)
    again = retime(paths, rch, cell, mesh, clear)
    assert (len(clear.routes), len(clear.timed)) == found
    np.testing.assert_array_equal(again.joints_deg, traj.joints_deg)
    left_out = sum(n for _, n in traj.left_out)
    assert 0 < sum("not painted: no air move clear" in p for p in traj.problems) <= len(traj.left_out)
    painted = sum(len(pc.dense) for pc in rch.pieces if len(pc.dense) >= 2) - left_out
    assert painted > 2 * left_out, (painted, left_out)


def test_the_gun_switches_exactly_where_the_piece_starts_and_no_step_exceeds_the_sample_time(monkeypatch):
    """A switch time within 1 ms of a sample moves the sample onto it only where the steps either side stay within
    sample_dt_s; otherwise the switch is a sample of its own (a pallet's program had a 40.x ms step)."""
    import ocmg.motion.plan as plan_module
    from ocmg.motion.moves import Move

    cell = default_cell()
    dt = cell.motion.sample_dt_s
    duration = 1.0

    def linear_move(cell, joints_deg, track_mm, speed_mm_s, optimal=True, monotone=False, linear=True):
        def sample(t):
            t = np.asarray(t, float)
            return np.zeros((len(t), 6)), np.zeros(len(t)), np.zeros((len(t), 3)), np.full(len(t), 1000.0)
        return sample, duration, np.asarray([dt + 0.0005, 0.5, 1.0 - dt - 0.0007])   # when each sample is passed

    monkeypatch.setattr(plan_module, "time_move", linear_move)
    move = Move("paint", np.zeros((3, 6)), np.zeros(3), 0, 0, 250.0, paint=(0, 2))
    chunk = plan_module._timed(cell, move)
    steps = np.diff(chunk["t"])
    assert steps.max() <= dt * (1 + 1e-9) and steps.min() > 0
    on = chunk["t"][chunk["spray"]]
    assert on[0] == pytest.approx(dt + 0.0005) and on[-1] == pytest.approx(1.0 - dt - 0.0007)


def test_the_gun_is_off_where_the_tcp_slows_into_a_turn():
    """Two passes joined by a sharp U-turn: the TCP brakes into the corners, so the gun goes off before them and on
    again once the TCP is back at paint speed; every sprayed sample is within 2 % of the paint speed."""
    cell = replace(default_cell(), presentation=FIXED)
    box = trimesh.creation.box((400.0, 1200.0, 600.0))
    there, _ = stroke([-200, -500, 100], [-200, 500, 100], [1, 0, 0])
    turn, _ = stroke([-200, 500, 100], [-200, 500, 50], [1, 0, 0])      # too short to reach paint speed on
    back, _ = stroke([-200, 500, 50], [-200, -500, 50], [1, 0, 0])
    pts = np.concatenate([there, turn[1:], back[1:]])
    paths, r, traj = plan([(pts, np.tile([1.0, 0, 0], (len(pts), 1)))], cell, box)
    speed = cell.motion.paint_speed_mm_s
    assert np.abs(traj.speed_mm_s[traj.spray] / speed - 1).max() <= 0.02
    runs = np.flatnonzero(np.diff(traj.spray.astype(int)) == 1)
    assert len(runs) == 2                                     # on for each pass, off through the turn
    assert (traj.path_id[traj.spray] == 0).all()
    turning = (~traj.spray) & (np.abs(traj.positions_mm[:, 1] - 500) < 5) & (traj.time_s > traj.time_s[runs[0]])
    assert turning.any() and traj.speed_mm_s[turning].min() < 0.5 * speed   # the corner is braked into, gun off
    assert not any("paint speed" in p for p in traj.problems)   # the run-in and run-out are long enough


def test_on_a_track_the_run_in_keeps_the_rail_moving_so_the_stroke_is_sprayed_from_its_first_pose():
    """A 2 m stroke along a linear track, which the robot rides abreast of the gun: the run-in and run-out continue
    the rail's motion (a rail that stood still there would leave the arm to take up its share at once where the
    stroke starts, and the gun off over the stroke's first centimetres)."""
    cell = replace(default_cell(), presentation=FIXED, track=TrackConfig(axis_xy=(0.0, 1.0)))
    box = trimesh.creation.box((400.0, 2400.0, 600.0))
    paths, r, traj = plan([stroke([-200, -1000, 0], [-200, 1000, 0], [1, 0, 0])], cell, box)
    paint = np.flatnonzero(traj.spray)
    np.testing.assert_allclose(traj.positions_mm[paint[[0, -1]]], paths.positions_mm[[0, -1]], atol=1e-6)
    assert np.abs(traj.speed_mm_s[paint] / cell.motion.paint_speed_mm_s - 1).max() <= 0.02
    assert not any("paint speed" in p for p in traj.problems), traj.problems
    # three samples (about 20 mm) into the run-in and the run-out, the rail is still moving
    assert abs(traj.track_mm[paint[0]] - traj.track_mm[paint[0] - 3]) > 5.0
    assert abs(traj.track_mm[paint[-1] + 3] - traj.track_mm[paint[-1]]) > 5.0
    assert verify(traj, cell) == []


@pytest.mark.parametrize("without_run_in", ["spray", "leave"])
def test_a_stroke_with_no_room_for_its_run_in_is_sprayed_from_its_first_pose_or_left_as_the_cell_says(without_run_in):
    """A block 46 mm before the stroke's start (the gun's 35 mm capsule leaves 11 mm) stops the run-in short of the
    distance the TCP needs to reach paint speed: "spray" keeps the gun on from the first pose while the TCP
    accelerates, "leave" switches it on only at paint speed; either way the problem says so, and the rest of the
    stroke is at paint speed."""
    cell = default_cell()
    cell = replace(cell, presentation=FIXED, paint=replace(cell.paint, without_run_in=without_run_in))
    block = trimesh.creation.box((200.0, 40.0, 200.0))
    block.apply_translation([-300.0, -566.0, 0.0])
    part = trimesh.util.concatenate([trimesh.creation.box((400.0, 1200.0, 600.0)), block])
    paths, r, traj = plan([stroke([-200, -500, 0], [-200, 500, 0], [1, 0, 0])], cell, part)
    paint = np.flatnonzero(traj.spray)
    start = np.linalg.norm(traj.positions_mm[paint[0]] - paths.positions_mm[0])
    at_speed = traj.speed_mm_s[paint] >= 0.98 * cell.motion.paint_speed_mm_s
    np.testing.assert_allclose(traj.positions_mm[paint[-1]], paths.positions_mm[-1], atol=1e-6)   # room at the end
    if without_run_in == "spray":
        assert start < 1e-6 and not at_speed[0] and at_speed[-1]
        assert any("start is sprayed while the TCP is below paint speed" in p for p in traj.problems), traj.problems
    else:
        assert 5.0 < start < 31.0 and at_speed.all()
        assert any("start (" in p and "is not sprayed" in p for p in traj.problems), traj.problems
    assert np.mean(at_speed) > 0.95


def test_where_the_joints_hold_a_straight_stroke_slower_the_gun_stays_on_at_a_programmed_slower_speed(one_metre):
    cell, box, paths, r, traj = one_metre
    on = traj.spray
    # J1's rate at the paint speed along the stroke peaks where the stroke passes closest to the base axis: a J1
    # limit between its rate at the ends and that peak holds the middle of the stroke slower
    rate = np.abs(np.diff(traj.joints_deg[on, 0])) / np.diff(traj.time_s[on])
    ends = max(rate[:5].max(), rate[-5:].max())
    assert rate.max() > 1.1 * ends
    limit = 0.5 * (rate.max() + ends)
    slow_j1 = replace(cell.robot, velocity_deg_s=(limit,) + tuple(cell.robot.velocity_deg_s[1:]))
    slow = retime(paths, r, cell.with_robot(slow_j1), box)
    on = slow.spray
    command = slow.commanded_mm_s(250.0)
    assert not any("straight stretch" in p for p in slow.problems)     # no gap where J1 holds it slower
    sprayed = np.linalg.norm(np.diff(slow.positions_mm, axis=0), axis=1)[on[1:] & on[:-1]].sum()
    assert sprayed > 0.98 * 1000.0
    assert command[on].min() < 0.97 * 250.0 and command[on].min() >= cell.paint.min_speed_mm_s
    assert np.abs(slow.speed_mm_s[on] / command[on] - 1).max() <= 0.02
    assert verify(slow, cell.with_robot(slow_j1)) == []


def _tcp_accel_per_axis(traj: Trajectory) -> np.ndarray:
    """(n,) the largest TCP acceleration over the base axes at each sample (finite differences; 0 at the ends)."""
    t, xyz = traj.time_s, traj.tcp_pose_base[:, :3, 3]
    v = np.diff(xyz, axis=0) / np.diff(t)[:, None]
    a = np.diff(v, axis=0) / ((t[2:] - t[:-2]) / 2)[:, None]
    return np.r_[0.0, np.abs(a).max(1), 0.0]


def test_joint_moves_run_at_the_joint_limits_and_linear_moves_at_the_cartesian_one():
    """Air moves are joint moves (MoveJ, PTP, J): the controller runs them at the joints' accelerations, so the
    timing does too, and the TCP accelerates there beyond the linear moves' Cartesian limit; the approach, retract
    and painting lines hold it."""
    cell = replace(default_cell(), presentation=FIXED, placement="fixed", part_position_mm=(1000.0, 0.0, 800.0))
    box = trimesh.creation.box((300.0, 300.0, 300.0))
    left = stroke([-100, -150, 0], [100, -150, 0], [0, 1, 0])
    right = stroke([-100, 150, 0], [100, 150, 0], [0, -1, 0])
    paths, r, traj = plan([left, right], cell, box)
    assert verify(traj, cell) == [] and traj.problems == ()          # joint accelerations within their limits
    accel = _tcp_accel_per_axis(traj)
    R = traj.tcp_pose_base[:, :3, :3]
    turning = np.r_[np.einsum("nji,nji->n", R[1:], R[:-1]) < 3.0 - 1e-6, False]   # the gun turns: a joint move
    limit = cell.motion.cartesian_accel_mm_s2
    assert accel[turning].max() > 2.0 * limit
    steady = ~turning & ~np.r_[False, turning[:-1]] & ~np.r_[turning[1:], False]
    assert accel[steady].max() <= 1.1 * limit


def test_the_retract_and_a_lift_on_its_line_are_one_move_a_turn_off_it_is_not():
    """Backing off the part, the gun retracts along the spray axis and lifts on along it out of the part's box: one
    straight line, which the robot runs without stopping in the middle; a lift that turns off the line starts a
    move of its own."""
    from ocmg.motion.moves import Move, merge_lines
    from ocmg.motion.route import line

    cell = default_cell()
    q0 = np.asarray(cell.home_deg, float)
    T0 = cell.tcp_poses(q0)[0]

    def along(T, d_mm):
        out = T.copy()
        out[:3, 3] += d_mm
        return out

    T1 = along(T0, -100.0 * T0[:3, 2])
    retract = line(cell, q0, T0, T1)

    def moves(T2):
        lift = line(cell, retract[-1], T1, T2)
        return [Move(kind, q, np.zeros(len(q)), -1, 0, 500.0) for kind, q in
                (("retract", retract), ("approach", lift))]
    straight = merge_lines(cell, moves(along(T1, -150.0 * T0[:3, 2])))
    assert len(straight) == 1 and len(straight[0].joints_deg) == len(retract) + 15
    assert len(merge_lines(cell, moves(along(T1, [0.0, 0.0, 150.0])))) == 2


def test_the_next_stroke_runs_from_its_end_nearer_the_robot():
    """Two strokes drawn the same way across a face, one above the other: the second is painted from where the
    first ends (boustrophedon), not after a run back across the face; the spray paints the same either way."""
    cell = replace(default_cell(), presentation=FIXED)
    box = trimesh.creation.box((400.0, 1200.0, 600.0))
    low, high = (stroke([-200, -400, z], [-200, 400, z], [1, 0, 0]) for z in (-100, 100))
    paths, r, traj = plan([low, high], cell, box)
    assert verify(traj, cell) == [] and traj.problems == ()
    order = [int(p) for p in dict.fromkeys(traj.path_id[traj.spray])]
    first, second = (traj.positions_mm[traj.spray & (traj.path_id == p)] for p in order)
    assert np.linalg.norm(second[0] - first[-1]) < np.linalg.norm(second[-1] - first[-1])
    assert abs(second[0][1] - first[-1][1]) < 100.0              # both ends on the same side of the face


def test_a_piece_run_from_its_end_has_its_lines_joined_end_to_end():
    """A piece's lines turned round for running it from its end (the way in when its start is boxed in): the
    approach ends where the run-in starts, the run-in at the piece's first posture, the run-out leaves from its
    last, the retract from the run-out's end, and a shortened retract is now the shortened approach."""
    from ocmg.motion.piece_lines import piece_lines
    from ocmg.motion.clearance import Clearance
    import ocmg.motion.plan as plan_module

    cell, box, paths, r, traj = one_metre_parts()
    pc = r.pieces[0]
    ln = piece_lines(cell, Clearance(box, cell, r.part_to_base), [pc])[0]
    ln = replace(ln, shortened=(("retract", 40.0, 100.0),))
    back, rev = plan_module._reversed(pc), ln.reversed()
    for a, b in ((rev.approach[-1], rev.run_in[0]), (rev.run_in[-1], back.joints_deg[0]),
                 (back.joints_deg[-1], rev.run_out[0]), (rev.run_out[-1], rev.retract[0])):
        np.testing.assert_allclose(a, b, atol=1e-9)
    assert rev.notes == [f"path {pc.path}: approach shortened to 40 mm of 100 mm (robot limits)"]
    assert rev.reversed().notes == ln.notes
