"""Controller exporters: round trip (poses and gun switching read back from each program equal the trajectory's
samples, in the part frame, at every presentation), golden files, the registry, options and name sanitising."""
from __future__ import annotations

import os
import re
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ocmg.export import ExportPlan, export, parse_exporter_spec, plan_exports
from ocmg.exporters import fanuc_ls, krl, rapid, urscript
from ocmg.exporters.cycle import AIR, PAINT, arm_branch, cycle_of, identifier
from ocmg.exporters.thin import MIN_SPACING_MM, joint_error, linear_error
from ocmg.motion import Trajectory
from ocmg.plugins import Program
from ocmg.robot.cell import PresentationConfig, default_cell, read_cell_file
from ocmg.plugins import ExporterError, load_registry
from ocmg.robot.opw import forward, inverse
from test_export_grammars import KUKA_CELL, check_fanuc, check_krl, check_rapid, check_urscript, small_program

GOLDEN = Path(__file__).parent / "golden"
EXPORTERS = (rapid.exporter, krl.exporter, fanuc_ls.exporter, urscript.exporter)


def decode(name, files):
    text = {k: v.decode() for k, v in files.items()}
    if name == "rapid":
        return check_rapid(text)
    if name == "krl":
        return check_krl(*(next(v for k, v in text.items() if k.endswith(s)) for s in (".src", ".dat")))
    if name == "fanuc-ls":
        main = min(text, key=len)  # the main program's name has no _N suffix
        return check_fanuc(text, main)
    return check_urscript(next(iter(text.values())))


def expected(program):
    """Per trajectory sample: position (mm) and rotation in the part frame, presentation, gun."""
    t = program.trajectory
    base_to_part = np.linalg.inv(program.part_to_base)[t.presentation]
    return t.positions_mm, base_to_part[:, :3, :3] @ t.tcp_pose_base[:, :3, :3], t.presentation, t.spray


def assert_dropped_samples_follow(program, c, positions_mm, rotations):
    """Every trajectory sample between two exported targets lies within the thinning tolerances of the move between
    them: linear moves (positions_mm (m, 3), rotations (m, 3, 3) as read back from the program) by TCP and
    orientation, joint moves by the joint-linear interpolation of the targets' joints; and has the gun state of that
    move (on from the target where it switches on until the one where it switches off)."""
    t = program.trajectory
    pos, rot, pres, spray = expected(program)
    gun_after = np.cumsum(c.gun_on.astype(int) - c.gun_off.astype(int)) > 0
    for k in range(len(c) - 1):
        a, b = c.sample[k], c.sample[k + 1]
        if b - a < 2:
            continue
        inner = np.arange(a + 1, b)
        assert (pres[inner] == c.presentation[k + 1]).all() and (spray[inner] == gun_after[k]).all()
        if c.move[k + 1] == AIR:
            err = joint_error(np.r_[c.joints_deg[k:k + 1], t.joints_deg[inner], c.joints_deg[k + 1:k + 2]], 0,
                              len(inner) + 1)
        else:
            err = linear_error(np.r_[positions_mm[k:k + 1], pos[inner], positions_mm[k + 1:k + 2]],
                               np.r_[rotations[k:k + 1], rot[inner], rotations[k + 1:k + 2]], 0, len(inner) + 1)
        assert err.max() <= 1.0 + 1e-6, (k, err.max())


@pytest.mark.parametrize("exporter", EXPORTERS, ids=lambda e: e.name)
def test_round_trip_every_target_is_a_sample_and_every_dropped_sample_is_on_the_exported_motion(exporter):
    program = small_program()
    options = exporter.resolve_options({"max_lines": 60} if exporter.name == "rapid" else {})
    got = decode(exporter.name, exporter.export(program, options))
    pos, rot, pres, spray = expected(program)
    c = cycle_of(program)
    assert len(got.positions_mm) == len(c) < len(pos) and len(set(pres)) == 2
    gp, gr = np.array(got.positions_mm), np.array(got.rotations)
    assert np.abs(gp - pos[c.sample]).max() < 0.01                                # mm
    angle = Rotation.from_matrix(np.einsum("nji,njk->nik", gr, rot[c.sample])).magnitude()
    assert np.degrees(angle).max() < 0.01                                          # degrees
    np.testing.assert_array_equal(got.presentation, pres[c.sample])
    np.testing.assert_array_equal(got.gun, spray[c.sample])
    assert_dropped_samples_follow(program, c, gp, gr)
    # The frames the programs declare are the part's placement at each presentation (URScript in metres: mm here).
    for p in set(pres):
        frame = got.frames.get(int(p)) if exporter.name != "fanuc-ls" else program.part_to_base[p]
        np.testing.assert_allclose(frame[:3, 3], program.part_to_base[p][:3, 3], atol=0.01)
        assert np.degrees(Rotation.from_matrix(frame[:3, :3].T @ program.part_to_base[p][:3, :3]).magnitude()) < 0.01


def test_configuration_is_the_ik_branch_of_the_joints():
    program = small_program()
    robot = program.cell.robot
    q = program.trajectory.joints_deg
    branch = arm_branch(robot, q)
    k = 4 * branch[:, 0] + 2 * branch[:, 1] + branch[:, 2]
    chosen = inverse(robot, forward(robot, np.radians(q)))[np.arange(len(q)), k]
    d = np.degrees(chosen) - q
    assert np.abs(d - 360.0 * np.round(d / 360.0)).max() < 1e-6


def test_every_program_carries_the_whole_cycle():
    """Home at both ends, a presentation change, approach, the strokes with the gun on, retract, home."""
    program = small_program()
    c = cycle_of(program)
    home = np.asarray(program.cell.home_deg)
    np.testing.assert_allclose(c.joints_deg[[0, -1]], [home, home], atol=1e-6)
    assert c.change.sum() == 2 and c.gun_on.sum() == 2 and c.gun_off.sum() == 2
    assert (c.dwell_s[c.change] == 0.0).all()    # the turntable is a controller axis: the move turns it, no wait
    for e in EXPORTERS:
        text = b"".join(e.export(program, e.resolve_options({})).values()).decode()
        switches = {"rapid": ("gunOn,", "gunOff,"), "krl": ("=TRUE", "=FALSE"), "fanuc-ls": ("=ON", "=OFF"),
                    "urscript": (", True)", ", False)")}[e.name]
        assert [text.count(s) for s in switches] in ([2, 2], [3, 3]), e.name  # (RAPID: TriggIO set-up too)


@pytest.mark.parametrize("exporter", EXPORTERS, ids=lambda e: e.name)
def test_golden_files(exporter):
    """The two-path program of every format as reviewed by eye (KRL for the KUKA cell, the others for the default
    cell); OCMG_UPDATE_GOLDEN=1 rewrites them."""
    files = exporter.export(small_program(KUKA_CELL if exporter.name == "krl" else None), exporter.resolve_options({}))
    folder = GOLDEN / exporter.name
    if os.environ.get("OCMG_UPDATE_GOLDEN"):
        folder.mkdir(parents=True, exist_ok=True)
        for name, data in files.items():
            (folder / name).write_bytes(data)
    assert sorted(files) == sorted(p.name for p in folder.iterdir())
    for name, data in files.items():
        assert data == (folder / name).read_bytes(), f"{exporter.name}: {name} differs from the golden file"


def test_identifiers_are_sanitised_per_language():
    assert identifier("3 Böx part (v2).stl", 24, upper=True) == "PART_3_B_X_PART_V2_STL"
    assert identifier("x" * 50, 24) == "x" * 24
    assert identifier("end", 63, urscript.RESERVED) == "end_P"
    assert identifier("MODULE", 28, rapid.RESERVED) == "MODULE_P"
    program = small_program()
    from dataclasses import replace

    odd = replace(program, part_name="2nd part; DROP/..")
    names = {e.name: sorted(e.export(odd, e.resolve_options({}))) for e in EXPORTERS}
    assert names["krl"] == ["PART_2ND_PART_DROP.dat", "PART_2ND_PART_DROP.src"]
    assert names["urscript"] == ["part_2nd_part_drop.script"]


def test_registry_options_and_errors():
    registry = load_registry()
    assert {"rapid", "krl", "fanuc-ls", "urscript", "waypoints-csv", "paintnet-offline"} <= set(registry.exporters)
    assert parse_exporter_spec("rapid:zone=z10,speed=v250") == ("rapid", {"zone": "z10", "speed": "v250"})
    plan = plan_exports(["rapid:zone=z5,speed=v300"], {"krl": {"apo_mm": 2, "foreign_robot": True}}, "cell.toml",
                        registry)
    assert plan.names == ("waypoints-csv", "paintnet-offline", "krl", "rapid")
    opts = dict(plan.chosen[3][1])
    assert opts["zone"] == "z5" and opts["speed"] == 300.0 and opts["signal"] == "doSpray"
    assert plan.to_dict()["krl"]["apo_mm"] == 2.0
    with pytest.raises(ExporterError, match="exporter 'rapid' has no option 'zonne'.*--exporter rapid:zonne=z1"):
        plan_exports(["rapid:zonne=z1"], registry=registry)
    with pytest.raises(ExporterError, match=r"exporter 'krl' has no option 'speed' \(\[exporters.krl\] in c.toml"):
        plan_exports([], {"krl": {"speed": 1}}, "c.toml", registry)
    with pytest.raises(ExporterError, match="exporter 'rapid' option 'zone'.*zN"):
        plan_exports(["rapid:zone=fast"], registry=registry)
    with pytest.raises(ExporterError, match="unknown exporter 'nope'"):
        plan_exports(["nope"], registry=registry)
    files = export(small_program(), plan)
    assert {"waypoints.csv", "paths.txt", "BOX_PART_1.src", "Box_Part_1.mod"} <= set(files)
    assert b"MoveL p1,vAir,z5" in b"".join(files.values()) or b",z5," in b"".join(files.values())


def test_a_broken_plugin_is_reported_with_its_package_and_does_not_stop_the_others(monkeypatch):
    import importlib.metadata as md

    import ocmg.plugins as plugins

    real = md.entry_points(group=plugins.ENTRY_POINT_GROUP)
    dist = next(iter(real)).dist
    broken = md.EntryPoint("vendor-x", "no_such_module_ocmg:exporter", plugins.ENTRY_POINT_GROUP)
    broken._for(dist)
    not_an_exporter = md.EntryPoint("vendor-y", "os:path", plugins.ENTRY_POINT_GROUP)
    not_an_exporter._for(dist)
    monkeypatch.setattr(plugins, "entry_points", lambda group: [*real, broken, not_an_exporter])
    registry = plugins.load_registry()
    assert "rapid" in registry.exporters and "vendor-x" not in registry.exporters
    text = "\n".join(map(str, registry.failures))
    assert "vendor-x = 'no_such_module_ocmg:exporter'" in text and "from package 'ocmg'" in text
    assert "ModuleNotFoundError" in text and "not an ocmg.plugins.Exporter" in text
    with pytest.raises(ExporterError, match="unknown exporter 'vendor-x'.*failed to load"):
        plan_exports(["vendor-x"], registry=registry)


def test_export_plan_survives_pickling_for_the_workers():
    import pickle

    plan = plan_exports(["urscript:blend_mm=2"])
    again = pickle.loads(pickle.dumps(plan))
    assert isinstance(again, ExportPlan) and again.to_dict() == plan.to_dict()


def test_a_linear_track_is_an_external_axis_where_the_format_has_one():
    from dataclasses import replace

    program = small_program()
    t = program.trajectory
    track = np.round(np.linspace(0.0, 500.0, len(t.time_s)), 3)
    moved = replace(program, trajectory=replace(t, track_mm=track))
    c = cycle_of(moved)
    assert c.extax_names == ("turntable_deg", "track_mm")
    np.testing.assert_allclose(c.extax[:, 1], track[c.sample])
    out = {e.name: b"".join(e.export(moved, e.resolve_options({})).values()).decode() for e in EXPORTERS}
    i = len(c) // 2
    last = f"{track[c.sample[i]]:.3f}"
    assert f"robtarget p{i} := " in out["rapid"] and f",{last},9E+09,9E+09,9E+09,9E+09]];" in out["rapid"]
    assert re.search(rf"DECL E6POS XP{i}=\{{[^}}]*E1 [-0-9.]+,E2 {last},", out["krl"])
    assert f"E2 = {last} mm" in out["fanuc-ls"]


@lru_cache(maxsize=None)
def arc_program(cell_file: str | None = None):
    """Own test part, dense where the planner's output is sparse: three 300 mm arc strokes (radius 250 mm, across the
    robot's y = 0, so J1 crosses 0 deg inside each stroke) sampled every 1.5 mm at a fixed orientation, each reached
    from home by a joint air move through a via posture sampled every 0.5 deg and left by a joint move home."""
    cell = read_cell_file(cell_file)[0] if cell_file else default_cell()
    cell = type(cell)(**{**cell.__dict__, "presentation": PresentationConfig(kind="fixed")})
    frame = cell.part_to_base(np.array([[-200.0, -400.0, -300.0], [200.0, 400.0, 300.0]]))
    tool_inv = np.linalg.inv(cell.flange_to_tcp())
    home = np.asarray(cell.home_deg, float)
    R = np.stack([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]], axis=1)    # spray along +x
    rows, spray, path_id, speed = [], [], [], []

    def joint_line(qa, qb):
        n = max(2, int(np.ceil(np.abs(qb - qa).max() / 0.5)) + 1)
        return [qa + f * (qb - qa) for f in np.linspace(0.0, 1.0, n)]

    for k, z in enumerate((-150.0, 0.0, 150.0)):
        theta = np.linspace(-0.6, 0.6, 201)
        pts = np.c_[np.full(len(theta), -200.0), 250.0 * np.sin(theta), z + 250.0 * (1 - np.cos(theta)) - 40.0]
        T = np.repeat(np.eye(4)[None], len(pts), 0)
        T[:, :3, :3], T[:, :3, 3] = R, pts
        q, stroke = home, []
        for cand in np.degrees(inverse(cell.robot, frame[0] @ T @ tool_inv)):
            d = cand - q
            d -= 360.0 * np.round(d / 360.0)
            q = q + d[np.nanargmin(np.where(np.isnan(d).any(1), np.inf, np.abs(d).max(1)))]
            stroke.append(q)
        via = home + np.array([20.0, 10.0, -5.0, 30.0, 0.0, 0.0])
        air = joint_line(home, via)[:-1] + joint_line(via, stroke[0])[:-1]
        back = joint_line(stroke[-1], home)[1:]
        rows += air + stroke + back
        spray += [False] * len(air) + [True] * len(stroke) + [False] * len(back)
        path_id += [-1] * len(air) + [k] * len(stroke) + [-1] * len(back)
        speed += [800.0] * len(air) + [250.0] * (len(stroke) - 1) + [0.0] + [800.0] * (len(back) - 1) + [0.0]
    joints = np.round(np.array(rows), 9)
    n = len(joints)
    tcp = cell.tcp_poses(joints)
    to_part = np.linalg.inv(frame[0])
    change = np.zeros(n, bool)
    change[0] = True
    traj = Trajectory(time_s=np.arange(n) * 0.006, path_id=np.array(path_id),
                      positions_mm=tcp[:, :3, 3] @ to_part[:3, :3].T + to_part[:3, 3],
                      approach=tcp[:, :3, 2] @ to_part[:3, :3].T, speed_mm_s=np.array(speed), spray=np.array(spray),
                      presentation=np.zeros(n, int), presentation_change=change, joints_deg=joints,
                      tcp_pose_base=tcp, problems=())
    return Program("arc part", traj, cell, frame)


def _fixed(c) -> np.ndarray:
    """(m,) targets the thinning always keeps: gun switches, stops, dwells, presentation changes, kind changes."""
    fixed = c.gun_on | c.gun_off | c.stop | c.change | (c.dwell_s > 0)
    fixed[:-1] |= (c.move[:-1] != c.move[1:]) | (c.presentation[:-1] != c.presentation[1:])
    fixed[[0, -1]] = True
    return fixed


def _linear_configurations(name: str, files: dict[str, bytes]) -> list[tuple[bytes, bytes, bytes]]:
    """(configuration before, after, move kind) of every move in program order, read from the program text."""
    text = b"\n".join(v for k, v in sorted(files.items(), key=lambda kv: (len(kv[0]), kv[0])))
    if name == "rapid":
        conf = dict(re.findall(rb"robtarget (p\d+) := \[\[[^]]*\],\[[^]]*\],(\[[^]]*\])", text))
        moves = [(m, conf[p]) for m, p in re.findall(rb"(MoveL|MoveJ|TriggL|TriggJ) (p\d+)", text)]
    elif name == "krl":
        conf = dict(re.findall(rb"DECL E6POS (XP\d+)=\{[^}]*(S \d+,T \d+)", text))
        moves = [(m, conf[p]) for m, p in re.findall(rb"\n(LIN|PTP) (XP\d+)", text)]
    else:
        moves = list(zip(re.findall(rb":([LJ]) P\[", text), re.findall(rb"CONFIG : '([^']*)'", text)))
    return [(a[1], b[1], b[0]) for a, b in zip(moves, moves[1:])]


@pytest.mark.parametrize("program_of", [small_program, arc_program], ids=["box", "arc"])
def test_thinned_targets_spacing_air_moves_configurations(program_of):
    program = program_of()
    c = cycle_of(program)
    step = np.linalg.norm(np.diff(c.positions_mm, axis=0), axis=1)
    short = (step < MIN_SPACING_MM) & (c.presentation[1:] == c.presentation[:-1])
    fixed = _fixed(c)
    assert (fixed[:-1] & fixed[1:])[short].all()          # short moves only between two targets that must stay
    air = c.move == AIR
    assert air.sum() <= 10 * (air & ~np.r_[False, air[:-1]]).sum()
    assert_dropped_samples_follow(program, c, c.positions_mm, c.rotations)
    assert (arm_branch(program.cell.robot, c.joints_deg) == c.branch).all()   # the stroke's branch is every target's
    kuka = program_of(KUKA_CELL)
    for e, p in ((rapid.exporter, program), (krl.exporter, kuka), (fanuc_ls.exporter, program)):
        moves = _linear_configurations(e.name, e.export(p, e.resolve_options({})))
        assert all(a == b for a, b, kind in moves if kind in (b"MoveL", b"TriggL", b"LIN", b"L")), e.name
        assert any(a != b for a, b, _ in moves) or e.name == "krl"      # it changes, at joint moves


def test_the_arc_is_thinned_to_its_tolerance_and_its_configuration_ignores_j1_crossing_zero():
    program = arc_program()
    t, c = program.trajectory, cycle_of(program)
    stroke = t.path_id == 0
    assert (t.joints_deg[stroke, 0].min() < 0 < t.joints_deg[stroke, 0].max())
    painted = c.move == PAINT
    assert 6 <= painted.sum() <= 3 * 20 and len(c) < len(t.time_s) / 20
    assert (c.config_joints_deg[painted, 0] == c.config_joints_deg[np.argmax(painted), 0]).all()


def test_long_programs_are_split_between_strokes_within_the_line_limit_and_still_decode():
    program = arc_program()
    c = cycle_of(program)
    modules = rapid.exporter.export(program, rapid.exporter.resolve_options({"max_lines": 50}))
    parts = [v.decode() for k, v in modules.items() if re.search(r"_M\d+\.mod$", k)]
    assert len(parts) >= 3 and all(v.count(b"\n") <= 50 for v in modules.values())
    for v in parts:       # each routine starts with a joint move and ends with the gun off: splits between strokes
        assert re.findall(r"\n    (MoveL|MoveJ|TriggL|TriggJ) ", v)[0] in ("MoveJ", "TriggJ")
        assert re.findall(r",(gunOn|gunOff),", v)[-1:] in ([], ["gunOff"])
    assert len(decode("rapid", modules).positions_mm) == len(c)
    programs = fanuc_ls.exporter.export(program, fanuc_ls.exporter.resolve_options({"max_lines": 30}))
    counts = [int(re.search(rb"LINE_COUNT\t= (\d+);", v).group(1)) for v in programs.values()]
    assert len(programs) >= 4 and max(counts) <= 30
    for k, v in programs.items():
        if re.search(r"_\d+\.ls$", k):
            assert re.findall(rb":([LJ]) P\[", v)[0] == b"J" and v.rfind(b"=OFF") >= v.rfind(b"=ON")
    assert len(decode("fanuc-ls", programs).positions_mm) == len(c)
    scripts = urscript.exporter.export(program, urscript.exporter.resolve_options({"max_lines": 40}))
    assert len(scripts) >= 3 and sorted(scripts) == [f"arc_part_{k}.script" for k in range(1, len(scripts) + 1)]
    total = 0
    for k in range(1, len(scripts) + 1):
        text = scripts[f"arc_part_{k}.script"].decode()
        assert text.count("\n") <= 40 and f"def arc_part_{k}():" in text and "set_tcp(" in text
        moves = re.findall(r"\n  (movej|movel|movep)\(", text)
        assert moves[0] == "movej" and text.rfind(", False)") >= text.rfind(", True)")   # between strokes
        total += len(check_urscript(text).positions_mm)
    assert total == len(c)
    with pytest.raises(ValueError, match="one stroke needs .* lines"):
        fanuc_ls.exporter.export(program, fanuc_ls.exporter.resolve_options({"max_lines": 20}))
    with pytest.raises(ExporterError, match="max_lines.*from 20"):
        fanuc_ls.exporter.resolve_options({"max_lines": "5"}, "test")


def test_the_valve_delay_switches_the_gun_that_long_before_the_point_in_every_format_with_triggers():
    base = small_program()
    cell = replace(base.cell, tool=replace(base.cell.tool, valve_delay_s=0.08))
    program = Program(base.part_name, base.trajectory, cell, base.part_to_base)
    text = {e.name: b"".join(e.export(program, e.resolve_options({})).values()).decode() for e in EXPORTERS}
    assert text["rapid"].count("TriggIO gunOn,0.080\\Time\\DOp:=doSpray,1;") == 1
    assert text["rapid"].count("TriggIO gunOff,0.080\\Time\\DOp:=doSpray,0;") == 1
    assert text["krl"].count("TRIGGER WHEN DISTANCE=1 DELAY=-80 DO") == 4
    assert text["fanuc-ls"].count("TB .08sec,DO[1]=") == 4
    assert "valve_delay_s 0.080 s is not compensated" in text["urscript"]
    for e in EXPORTERS:       # still clean for the language checks, and the same targets and gun switches
        got = decode(e.name, e.export(program, e.resolve_options({"max_lines": 60} if e.name == "rapid" else {})))
        np.testing.assert_array_equal(got.gun, expected(program)[3][cycle_of(program).sample])


def test_a_turntable_that_indexes_on_its_own_is_waited_for_and_one_the_controller_turns_is_not(tmp_path):
    base = small_program()
    waits = {"rapid": "WaitTime 4.000;", "krl": "WAIT SEC 4.000", "fanuc-ls": "WAIT 4.00(sec)",
             "urscript": "sleep(4.000)"}
    for index_by in ("axis", "wait"):
        cell = replace(base.cell, presentation=replace(base.cell.presentation, index_by=index_by))
        program = Program(base.part_name, base.trajectory, cell, base.part_to_base)
        for e in EXPORTERS:
            options = e.resolve_options({} if e.name == "rapid" else {"foreign_robot": True})
            text = b"".join(e.export(program, options).values()).decode()
            # UR arms have no external axis: their programs wait either way
            assert (waits[e.name] in text) == (index_by == "wait" or e.name == "urscript"), (index_by, e.name)
    cell_file = tmp_path / "cell.toml"
    cell_file.write_text('robot = "abb_irb52_7_145"\n[presentation]\nindex_by = "wait"\n')
    assert read_cell_file(str(cell_file))[0].presentation.index_by == "wait"
    cell_file.write_text('robot = "abb_irb52_7_145"\n[presentation]\nindex_by = "plc"\n')
    with pytest.raises(ValueError, match=r"cell\.toml.*presentation\.index_by.*axis.*wait"):
        read_cell_file(str(cell_file))


def test_a_lifting_turntables_programs_name_each_presentations_angle():
    """A turntable of 2 angles at 2 lifts (4 presentations, as the car cell's): presentation 2 is angle 0, lifted."""
    base = small_program()
    cell = replace(base.cell, presentation=PresentationConfig(angles_deg=(0.0, 180.0), lifts_mm=(0.0, 900.0)))
    program = Program(base.part_name, base.trajectory, cell, base.part_to_base)
    c = cycle_of(program)
    assert set(c.presentation) == {0, 2}
    np.testing.assert_array_equal(c.extax[:, list(c.extax_names).index("turntable_deg")], 0.0)
    text = b"".join(rapid.exporter.export(program, rapid.exporter.resolve_options({})).values()).decode()
    assert "! presentation 2: turntable at 0.0 deg, lifted 900 mm (eax_a)" in text
    assert "WaitTime 4.000;" in text     # the lift is no controller axis: the trajectory's wait for it stays
    for e in EXPORTERS[1:]:
        assert e.export(program, e.resolve_options({"foreign_robot": True}))
