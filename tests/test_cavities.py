"""Cavities (issue 27): compartments and open tops found in the part, and the summary's account of each."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import trimesh

from ocmg.data.synth.shelves import even_columns, shelf_mesh
from ocmg.robot.cell import PresentationConfig, default_cell
from ocmg.simulate import PaintSurface, coverage_figures
from ocmg.simulate.cavities import cavity_account, find_cavities

SIM = default_cell().sim_config()
LEANING = replace(default_cell(), presentation=PresentationConfig(tilts_deg=(0.0, 60.0))).sim_config()


def cabinet(back: bool = True) -> trimesh.Trimesh:
    size = (600.0, 300.0, 600.0)
    return shelf_mesh(size, 18.0, even_columns(size, 18.0, 2, 2), back=back)


def test_each_compartment_is_a_cavity_that_opens_where_its_front_is():
    closed, through = PaintSurface(cabinet(), SIM), PaintSurface(cabinet(back=False), SIM)
    assert find_cavities(closed).openings == ("-y",) * 4
    assert find_cavities(through).openings == ("+y, -y",) * 4
    cav = find_cavities(closed)
    # a compartment's ceiling lines its cavity, the carcass's outside none
    n, c = closed.normals, closed.centroids_mm
    ceiling = (n[:, 2] < -0.9) & (c[:, 2] > 250) & (c[:, 2] < 300) & (c[:, 0] < 0)
    assert len(set(cav.face[ceiling])) == 1 and cav.face[ceiling][0] >= 0
    outside = (n[:, 2] > 0.9) & (c[:, 2] > 599)
    assert (cav.face[outside] == -1).all()
    assert cav.of_points(np.array([[-150.0, 0.0, 150.0], [0.0, 0.0, 700.0]])).tolist()[1] == -1


def test_an_open_box_opens_upward_and_solid_parts_have_no_cavity():
    outer = trimesh.creation.box((400.0, 300.0, 200.0))
    inner = trimesh.creation.box((360.0, 260.0, 200.0))
    inner.apply_translation([0.0, 0.0, 20.0])
    tray = outer.difference(inner)
    assert find_cavities(PaintSurface(tray, SIM)).openings == ("+z",)
    assert find_cavities(PaintSurface(trimesh.creation.box((400.0, 300.0, 200.0)), SIM)).count == 0


def test_the_account_names_the_compartment_left_bare_and_why():
    """All painted but one compartment's ceiling (paintable: the cell leans the part): that cavity is short and
    says why (an unreachable pose in it, the repair's reason for the patch there); the others are whole with
    nothing to explain."""
    surface = PaintSurface(cabinet(), LEANING)
    cav = find_cavities(surface)
    n, c = surface.normals, surface.centroids_mm
    bare = surface.exterior & (n[:, 2] < -0.9) & (cav.face == cav.face[np.argmax((n[:, 2] < -0.9) & (c[:, 2] > 250)
                                                                                  & (c[:, 0] < 0))])
    coverage = coverage_figures(surface, np.where(bare, 0.0, 30.0), LEANING)
    centre = c[bare].mean(axis=0)
    left = [{"area_mm2": 5000.0, "centre_mm": centre.tolist(), "reason": "still uncovered after 5 round(s)"}]
    rows = cavity_account(cav, surface, coverage.uncovered_faces, centre[None],
                          ["the robot's wrist hits the part"], left)
    short = [r for r in rows if r["painted"] < 1.0]
    assert bare.any() and len(short) == 1 and left[0]["cavity"] == short[0]["cavity"]
    assert short[0]["why"] == ["1 unreachable pose(s): the robot's wrist hits the part",
                               "patch of 5000 mm^2: still uncovered after 5 round(s)"]
    assert short[0]["unpainted_mm2"] == round(float(surface.areas_mm2[bare].sum()), 1)
    assert all(r["why"] == [] and r["painted"] == 1.0 for r in rows if r is not short[0])
