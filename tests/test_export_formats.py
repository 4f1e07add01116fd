"""Controller exporters: round trip (poses and gun switching read back from each program equal the trajectory's
samples, in the part frame, at every presentation), golden files, the registry, options and name sanitising."""
from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ocmg.export import ExportPlan, export, parse_exporter_spec, plan_exports
from ocmg.exporters import fanuc_ls, krl, rapid, urscript
from ocmg.exporters.cycle import arm_branch, cycle_of, identifier
from ocmg.plugins import ExporterError, load_registry
from ocmg.robot.opw import forward, inverse
from test_export_grammars import check_fanuc, check_krl, check_rapid, check_urscript, small_program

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


@pytest.mark.parametrize("exporter", EXPORTERS, ids=lambda e: e.name)
def test_round_trip_poses_and_spray_at_every_sample(exporter):
    program = small_program()
    options = exporter.resolve_options({"max_lines": 60} if exporter.name == "rapid" else {})
    got = decode(exporter.name, exporter.export(program, options))
    pos, rot, pres, spray = expected(program)
    c = cycle_of(program)
    assert len(got.positions_mm) == len(c) and len(set(pres)) == 2
    # Every trajectory sample is the target it collapsed into (repeats of one posture share one target).
    target_of = np.searchsorted(c.sample, np.arange(len(pos)), side="right") - 1
    gp, gr = np.array(got.positions_mm)[target_of], np.array(got.rotations)[target_of]
    assert np.abs(gp - pos).max() < 0.01                                          # mm
    angle = Rotation.from_matrix(np.einsum("nji,njk->nik", gr, rot)).magnitude()
    assert np.degrees(angle).max() < 0.01                                          # degrees
    np.testing.assert_array_equal(np.array(got.presentation)[target_of], pres)
    np.testing.assert_array_equal(np.array(got.gun)[target_of], spray)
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
    assert (c.dwell_s[c.change][1:] == program.cell.presentation.index_time_s).all()
    for e in EXPORTERS:
        text = b"".join(e.export(program, e.resolve_options({})).values()).decode()
        switches = {"rapid": ("gunOn,", "gunOff,"), "krl": ("=TRUE", "=FALSE"), "fanuc-ls": ("=ON", "=OFF"),
                    "urscript": (", True)", ", False)")}[e.name]
        assert [text.count(s) for s in switches] in ([2, 2], [3, 3]), e.name  # (RAPID: TriggIO set-up too)


@pytest.mark.parametrize("exporter", EXPORTERS, ids=lambda e: e.name)
def test_golden_files(exporter):
    """The two-path program of every format as reviewed by eye; OCMG_UPDATE_GOLDEN=1 rewrites them."""
    files = exporter.export(small_program(), exporter.resolve_options({}))
    folder = GOLDEN / exporter.name
    if os.environ.get("OCMG_UPDATE_GOLDEN"):
        folder.mkdir(parents=True, exist_ok=True)
        for name, data in files.items():
            (folder / name).write_bytes(data)
    assert sorted(files) == sorted(p.name for p in folder.iterdir())
    for name, data in files.items():
        assert data == (folder / name).read_bytes(), f"{exporter.name}: {name} differs from the golden file"


def test_long_programs_are_split_within_the_line_limit_and_still_decode():
    program = small_program()
    n = len(cycle_of(program))
    modules = rapid.exporter.export(program, rapid.exporter.resolve_options({"max_lines": 30}))
    assert len(modules) >= 4 and all(v.count(b"\n") <= 30 for v in modules.values())
    assert len(decode("rapid", modules).positions_mm) == n          # rapidchecker on every module, then the moves
    programs = fanuc_ls.exporter.export(program, fanuc_ls.exporter.resolve_options({"max_lines": 20}))
    counts = [int(re.search(rb"LINE_COUNT\t= (\d+);", v).group(1)) for v in programs.values()]
    assert len(programs) >= 4 and max(counts) <= 20
    assert len(decode("fanuc-ls", programs).positions_mm) == n      # the main program CALLs the parts in order
    with pytest.raises(ExporterError, match="max_lines.*from 20"):
        fanuc_ls.exporter.resolve_options({"max_lines": "5"}, "test")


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
    plan = plan_exports(["rapid:zone=z5,speed=v300"], {"krl": {"apo_mm": 2}}, "cell.toml", registry)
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
