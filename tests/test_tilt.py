"""A tilt-rotate positioner (issue 27): the presentations it makes, the faces it makes paintable, the axis the
programs move."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ocmg.data.synth.shelves import even_columns, shelf_mesh
from ocmg.exporters import fanuc_ls, krl, rapid
from ocmg.exporters.cycle import cycle_of
from ocmg.plugins import Program
from ocmg.robot.cell import PresentationConfig, default_cell, read_cell_file
from ocmg.simulate import PaintSurface, coverage_figures
from test_export_formats import decode
from test_export_grammars import small_program

CELL = str(Path(__file__).parents[1] / "examples" / "cells" / "tilt_rotate.toml")
TILTING = PresentationConfig(angles_deg=(0.0, 90.0, 180.0, 270.0), tilts_deg=(0.0, 60.0))


def test_a_tilt_rotate_positioner_leans_every_turn_back_about_the_parts_lowest_point():
    upright = default_cell()
    cell = replace(upright, presentation=TILTING)
    bounds = np.array([[-300.0, -200.0, 0.0], [300.0, 200.0, 800.0]])
    T = cell.part_to_base(bounds)
    assert T.shape == (8, 4, 4) and cell.presentation.count == 8
    np.testing.assert_allclose(T[:4], upright.part_to_base(bounds), atol=1e-9)   # tilt 0: the plain turntable
    bottom, top = np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.0, 0.0, 800.0, 1.0])
    for k in range(4, 8):
        np.testing.assert_allclose(T[k] @ bottom, T[k - 4] @ bottom, atol=1e-9)  # the pivot stays put
        moved = (T[k] @ top - T[k - 4] @ top)[:3]
        # the top leans away from the robot (base +x, the part stands on base x): by h sin 60, down by h (1 - cos 60)
        np.testing.assert_allclose(moved, [800.0 * np.sin(np.pi / 3), 0.0, -400.0], atol=1e-6)
    assert [cell.presentation.label(k) for k in (1, 5)] == ["turntable at 90.0 deg, tilted 0.0 deg",
                                                            "turntable at 90.0 deg, tilted 60.0 deg"]
    np.testing.assert_array_equal(cell.presentation.tilt_deg(np.arange(8)), [0, 0, 0, 0, 60, 60, 60, 60])


def test_auto_placement_keeps_a_leant_part_out_of_the_floor():
    """A low, deep part that the default cell would stand on the floor: leant back 60 degrees its back edge would
    go below it, so the tilting cell raises the table."""
    bounds = np.array([[-400.0, -400.0, 0.0], [400.0, 400.0, 200.0]])
    low = replace(default_cell(), height_range_mm=(0.0, 300.0))
    cell = replace(low, presentation=TILTING)
    for c in (low, cell):
        placement = c.default_placement(bounds)
        corners = np.array([[x, y, z, 1.0] for x in bounds[:, 0] for y in bounds[:, 1] for z in bounds[:, 2]])
        lowest = min((T @ corners.T)[2].min() for T in c.part_to_base(bounds, placement))
        assert lowest >= c.floor_z_mm - 1e-6
    dip = 400.0 * np.sqrt(2) * np.sin(np.pi / 3)
    assert low.default_placement(bounds).height_mm == 300.0 and cell.heights_mm(bounds) == pytest.approx((dip, dip))


def test_the_shipped_tilt_rotate_cell_reads_and_out_of_range_tilts_are_refused(tmp_path):
    cell = read_cell_file(CELL)[0]
    assert cell.presentation.tilting and cell.presentation.count == 8
    assert cell.sim_config().floor_tilt_deg == 60.0
    bad = tmp_path / "cell.toml"
    bad.write_text('robot = "abb_irb52_7_145"\n[presentation]\ntilts_deg = [0.0, 120.0]\n')
    with pytest.raises(ValueError, match=r"cell\.toml.*presentation\.tilts_deg.*at most 90"):
        read_cell_file(str(bad))


def test_leaning_the_part_makes_shelf_undersides_paintable_but_never_the_base_it_stands_on():
    """A 2 x 2 cabinet: upright, the compartments' ceilings look down at no gun that sprays from above; leant back
    60 degrees they face the robot. The carcass's bottom rests on the table in every presentation."""
    mesh = shelf_mesh((600.0, 300.0, 600.0), 18.0, even_columns((600.0, 300.0, 600.0), 18.0, 2, 2))
    upright = PaintSurface(mesh, default_cell().sim_config())
    leant = PaintSurface(mesh, replace(default_cell(), presentation=TILTING).sim_config())
    n, z = upright.normals, upright.centroids_mm[:, 2]
    ceilings = (n[:, 2] < -0.9) & (z > 100.0)
    base = (n[:, 2] < -0.9) & (z < 1.0)
    assert ceilings.any() and base.any()
    assert not upright.exterior[ceilings].any()
    assert leant.exterior[ceilings].mean() > 0.95
    assert not leant.exterior[base].any()
    assert not (upright.exterior & ~leant.exterior).any()          # leaning only adds
    assert leant.exterior[leant.visible_faces].mean() > 0.99


def test_the_programs_move_the_tilt_as_the_third_external_axis():
    """Turntable angles 0 and 180 at tilts 0 and 60: the second stroke's presentation 2 is angle 0, leant 60 deg."""
    base = small_program()
    cell = replace(base.cell, presentation=PresentationConfig(angles_deg=(0.0, 180.0), tilts_deg=(0.0, 60.0)))
    program = Program(base.part_name, base.trajectory, cell, base.part_to_base)
    c = cycle_of(program)
    assert c.extax_names == ("turntable_deg", "tilt_deg")
    tilt = c.extax[:, 1]
    np.testing.assert_array_equal(tilt, np.where(c.presentation == 2, 60.0, 0.0))
    files = {e.name: e.export(program, e.resolve_options({"foreign_robot": True}))
             for e in (rapid.exporter, krl.exporter, fanuc_ls.exporter)}
    for name, written in files.items():
        decode(name, written)       # each format's own checks
    out = {name: b"".join(written.values()).decode() for name, written in files.items()}
    assert ",[0.000,9E+09,60.000,9E+09,9E+09,9E+09]];" in out["rapid"]
    assert "! presentation 2: turntable at 0.0 deg, tilted 60.0 deg (eax_a, eax_c)" in out["rapid"]
    assert ";presentation 2: turntable at 0.0 deg, tilted 60.0 deg (E1, E3)" in out["krl"]
    assert "E1 0.000,E2 0.000,E3 60.000," in out["krl"]
    assert "E3 = 60.000 deg" in out["fanuc-ls"]


@pytest.mark.slow
def test_a_cabinet_through_the_tilt_rotate_cell_is_painted_inside_its_compartments_ceilings_included(tmp_path):
    """`ocmg run` (the real CLI) on a generated 1 x 2 cabinet through examples/cells/tilt_rotate.toml: nothing of
    its visible surface is outside what the cell can paint, most of it is painted, the leant presentations paint,
    each compartment is accounted for (painted share, why not all) in the summary and the report, and every
    sample's joints put the gun where the part frame of its presentation says (the program runs as simulated)."""
    import csv
    import json

    from ocmg.robot.cell import Placement
    from ocmg.robot.opw import forward
    from helpers import ocmg

    size = (500.0, 300.0, 520.0)
    mesh = shelf_mesh(size, 18.0, even_columns(size, 18.0, 1, 2))
    part = tmp_path / "cabinet.stl"
    mesh.export(part)
    r = ocmg("run", part, "--out", tmp_path / "out", "--cell", CELL)
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads((tmp_path / "out" / "cabinet" / "summary.json").read_text())
    visible = summary["coverage_figures"]["visible_surface"]
    assert visible["cannot_paint_share"] == 0.0 and visible["coverage"] > 0.9
    cavities = summary["cavities"]              # the two compartments, each accounted for
    assert [c["opens_toward"] for c in cavities] == ["-y", "-y"]
    assert all(c["painted"] > 0.8 and (c["why"] or c["painted"] == 1.0) for c in cavities)
    assert "<h2>Cavities</h2>" in (tmp_path / "out" / "cabinet" / "report.html").read_text()
    rows = list(csv.DictReader((tmp_path / "out" / "cabinet" / "waypoints.csv").open()))
    painted = [row for row in rows if row["spray"] == "1"]
    assert {int(row["presentation"]) for row in painted} & {4, 5, 6, 7}     # leant back 60 deg
    assert all(float(row["tilt_deg"]) == (60.0 if int(row["presentation"]) >= 4 else 0.0) for row in rows)
    assert all(float(row["turntable_deg"]) == 90.0 * (int(row["presentation"]) % 4) for row in rows)
    cell = read_cell_file(CELL)[0]
    pl = summary["placement"]
    frames = cell.part_to_base(mesh.bounds, Placement(pl["distance_mm"], pl["height_mm"], pl["yaw_deg"]))
    joints = np.radians([[float(row[f"j{k}_deg"]) for k in range(1, 7)] for row in painted])
    tcp = forward(cell.robot, joints) @ cell.flange_to_tcp()
    part_xyz = np.array([[float(row[k]) for k in ("x_mm", "y_mm", "z_mm")] for row in painted])
    p = np.array([int(row["presentation"]) for row in painted])
    base_xyz = np.einsum("nij,nj->ni", frames[p, :3, :3], part_xyz) + frames[p, :3, 3]
    np.testing.assert_allclose(tcp[:, :3, 3], base_xyz, atol=1.0)   # the summary's placement is rounded


def test_the_run_line_says_when_the_cell_cannot_paint_part_of_the_visible_surface():
    from ocmg.cli.run import _part_line
    from ocmg.run import PartOutcome

    mesh = shelf_mesh((600.0, 300.0, 600.0), 18.0, even_columns((600.0, 300.0, 600.0), 18.0, 2, 2))
    surface = PaintSurface(mesh, default_cell().sim_config())
    figures = coverage_figures(surface, np.full(surface.n_faces, 30.0), default_cell().sim_config()).figures()
    summary = {"n_paths": 3, "path_length_mm": 1000.0, "cycle_time_s": 60.0, "coverage": 1.0,
               "unreachable_poses": 0, "coverage_figures": figures}
    line = " ".join(_part_line(PartOutcome("cab", "cab.stl", "done", summary=summary)).split())
    share = figures["visible_surface"]["cannot_paint_share"]
    assert share > 0.05 and f"{100 * share:.0f} % of the visible surface is outside what the cell can paint" in line
    assert "examples/cells/tilt_rotate.toml" in line
