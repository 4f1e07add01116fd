"""Coverage-driven repair: uncovered patches, directions, rounds (poses alone), reporting what no direction reaches,
and `ocmg run --paths` with a path deleted, repaired through the default cell."""
import json
import subprocess
import sys

import numpy as np
import pytest

from ocmg.data.paintnet import trajectory_bytes
from ocmg.data.synth.raster import box, solid
from ocmg.paths import Paths
from ocmg.raster import RasterConfig, plan_raster
from ocmg.repair import RepairConfig, patch_directions, repair_poses, uncovered_patches
from ocmg.repair.candidates import facing_patches
from ocmg.simplify import RdpConfig
from ocmg.robot.cell import default_cell
from ocmg.simulate import PaintSurface, coverage_figures, simulate_paths

from test_raster_parts import a_box, a_frame, a_pocket_part

SIM = default_cell().sim_config(target_um=5.0)  # a fixed target: the same threshold before and after repair


def _without_longest_path(paths: Paths) -> Paths:
    drop = int(np.argmax(paths.lengths_mm()))
    return Paths.from_list([p for i, p in enumerate(paths) if i != drop])


def test_uncovered_faces_form_one_patch_per_connected_area():
    surface = PaintSurface(a_box(), SIM)
    x = surface.centroids_mm[:, 0]
    thickness = np.where((np.abs(x) > 240) & (surface.centroids_mm[:, 2] > 100), 0.0, 20.0)
    patches = uncovered_patches(surface, coverage_figures(surface, thickness, SIM))
    assert len(patches) == 2
    assert sorted(np.sign(x[p]).mean() for p in patches) == [-1.0, 1.0]


def test_a_patch_no_direction_sees_is_split_into_its_facings():
    """One bare end of a box with strips of the top and sides: four parts that each look one way; the end face
    whole."""
    surface = PaintSurface(a_box(), SIM)
    x, n = surface.centroids_mm[:, 0], surface.normals
    bare = np.flatnonzero((x > 240) & (surface.centroids_mm[:, 2] > 100))
    parts = facing_patches(surface, bare)
    assert len(parts) == 4 and sum(map(len, parts)) == len(bare)
    for p in parts:
        assert (n[p] @ n[p[0]]).min() > 0.99
    assert any(set(p) == set(bare[n[bare, 0] > 0.9]) for p in parts)


def test_a_patch_is_sprayed_from_where_the_nozzle_sees_it():
    surface = PaintSurface(a_box(), SIM)
    top = np.flatnonzero(surface.normals[:, 2] > 0.9)
    options = patch_directions(surface, top, SIM.gun, 0.0, RasterConfig(), 0.5)
    assert options[0][0] == 0.0
    np.testing.assert_allclose(options[0][1], [0.0, 0.0, -1.0], atol=1e-9)  # straight down first
    assert all(d[2] < 0 for _, d in options)  # never from below the top face
    assert [t for t, _ in options] == sorted(t for t, _ in options)


@pytest.mark.parametrize("make", [a_box, a_frame, a_pocket_part], ids=["box", "frame", "pocket_part"])
def test_repair_lifts_a_plan_with_a_path_deleted_above_the_target(make):
    surface = PaintSurface(make(), SIM)
    paths, _ = plan_raster(surface, SIM.gun, True, SIM.pose_spacing_mm)
    cut = _without_longest_path(paths)
    fixed, log = repair_poses(surface, cut, SIM, RepairConfig(target=0.97))
    assert log["coverage_before"] < 0.97 <= log["coverage_after"], log
    assert log["paths_added"] == fixed.n_paths - cut.n_paths >= 1
    assert simulate_paths(surface, fixed, SIM).absolute_coverage == pytest.approx(log["coverage_after"], abs=1e-4)
    np.testing.assert_array_equal(fixed.positions_mm[:len(cut.positions_mm)], cut.positions_mm)  # plan kept


def test_a_plan_on_target_is_left_alone():
    surface = PaintSurface(a_box(), SIM)
    paths, _ = plan_raster(surface, SIM.gun, True, SIM.pose_spacing_mm)
    fixed, log = repair_poses(surface, paths, SIM)
    assert log["paths_added"] == 0 and log["rounds"] == [] and fixed.n_paths == paths.n_paths


def test_what_no_direction_reaches_is_reported_with_its_area():
    """A 10 mm slot 120 mm deep: its walls are visible from outside, but no nozzle 120 mm away sees their depths."""
    part = solid([box([-200, -150, 0], [200, 150, 200])], [box([-150, -5, 80], [150, 5, 201])])
    surface = PaintSurface(part, SIM)
    paths, _ = plan_raster(surface, SIM.gun, True, SIM.pose_spacing_mm)
    # every patch offered (the slot's walls are smaller than the patches repair leaves to the fan by default)
    fixed, log = repair_poses(surface, paths, SIM, RepairConfig(target=0.999, min_patch_share=0.0))
    left = log["patches_left"]
    assert log["coverage_after"] < 0.999 and left["count"] >= 1 and left["area_mm2"] > 1000
    deep = [p for p in left["largest"] if p["centre_mm"][2] < 170 and abs(p["centre_mm"][1]) < 6]
    assert deep and all(p["reason"].startswith("no direction reaches it") for p in deep)
    assert log["coverage_after"] >= log["coverage_before"]


@pytest.mark.slow
def test_run_repairs_ready_made_paths_with_a_path_deleted_through_the_cell(tmp_path):
    part = a_box()
    part.export(tmp_path / "box.stl")
    surface = PaintSurface(part, default_cell().sim_config())
    paths, _ = plan_raster(surface, SIM.gun, True, SIM.pose_spacing_mm)
    (tmp_path / "paths").mkdir()
    (tmp_path / "paths" / "box.txt").write_bytes(trajectory_bytes(_without_longest_path(paths)))
    out = tmp_path / "programs"
    result = subprocess.run([sys.executable, "-m", "ocmg", "run", str(tmp_path / "box.stl"), "--paths",
                             str(tmp_path / "paths"), "--out", str(out)], capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads((out / "box" / "summary.json").read_text())
    log = summary["repair"]
    assert log["coverage_before"] < 0.97 <= log["coverage_after"] == summary["coverage"], log
    pruned = log["pruned"]["paths_dropped"] if log["pruned"]["kept"] else 0     # repair's, never the painter's
    assert log["paths_added"] >= 1 and summary["n_paths_planned"] == paths.n_paths - 1 + log["paths_added"] - pruned
    assert summary["n_paths"] <= summary["n_paths_planned"]      # the program's: the planned paths it paints


def test_repair_paints_a_patch_from_the_direction_the_robot_reaches():
    """With a screen (the robot) that cannot spray the patches straight on, repair paints them with a tilted
    candidate of the same round and still lifts the plan above the target."""
    from ocmg.repair import repair_rounds

    surface = PaintSurface(a_box(), SIM)
    paths, _ = plan_raster(surface, SIM.gun, True, SIM.pose_spacing_mm)
    before = simulate_paths(surface, _without_longest_path(paths), SIM)
    offered = []

    def no_square_spray(offers):
        offered.extend(offers)
        return [[[np.full(len(p), k > 0) for p, _ in c] for k, c in enumerate(candidates)] for candidates in offers]

    added, after, rounds, _ = repair_rounds(surface, before, SIM, RepairConfig(target=0.97),
                                            screen=no_square_spray)
    assert before.absolute_coverage < 0.97 <= after.absolute_coverage and rounds[0]["candidates"] > 1
    square = {tuple(np.round(c[0][0][1][0], 6)) for c in offered}  # first (least tilted) candidate's direction
    sprayed = {tuple(np.round(a, 6)) for p in added for a in p.approach}
    assert sprayed and not sprayed & square


def test_a_second_pass_offers_nothing_the_first_already_tried():
    """Through the cell repair may run its rounds twice (from the timed program's paint); what a first pass tried
    for a patch, and found the robot cannot reach, is not offered again."""
    from ocmg.repair import repair_rounds

    surface = PaintSurface(a_box(), SIM)
    paths, _ = plan_raster(surface, SIM.gun, True, SIM.pose_spacing_mm)
    before = simulate_paths(surface, _without_longest_path(paths), SIM)
    offered = []

    def out_of_reach(offers):
        # every candidate by its first pose and spray direction
        offered.append({(tuple(np.round(c[0][0][0], 3)), tuple(np.round(c[0][1][0], 6)))
                        for candidates in offers for c in candidates})
        return [[[np.zeros(len(p), bool) for p, _ in c] for c in candidates] for candidates in offers]

    config = RepairConfig(target=0.97, rounds=2)
    added, after, _, tried = repair_rounds(surface, before, SIM, config, screen=out_of_reach)
    first = set().union(*offered)
    offered.clear()
    added2, _, _, _ = repair_rounds(surface, after, SIM, config, screen=out_of_reach, tried=tried)
    assert not added and not added2 and first
    assert offered and not set().union(*offered) & first


def test_a_part_placed_anew_that_paints_less_is_repaired_again_where_it_stood(monkeypatch):
    """Repair may stand the part elsewhere for its paths; when that program paints less than the plan did (on the
    crate example it did), the next pass screens and reaches the repair paths with the part where it stood, and its
    program is the one kept."""
    import ocmg.repair.cell as repair_module
    from types import SimpleNamespace

    from ocmg.repair import repair

    surface = PaintSurface(a_box(), SIM)
    paths, _ = plan_raster(surface, SIM.gun, True, SIM.pose_spacing_mm)
    longest = np.argsort(paths.lengths_mm())
    each = list(paths)
    plan = Paths.from_list([p for i, p in enumerate(each) if i != longest[-1]])
    before = simulate_paths(surface, plan, SIM)
    worse = simulate_paths(surface, Paths.from_list([p for i, p in enumerate(each) if i not in longest[-2:]]), SIM)
    full = simulate_paths(surface, paths, SIM)
    cells = []

    class Cell:       # the robot side: the first pass places the part anew, a pass after it may not
        def __init__(self, mesh, cell, bounds, rdp, plan, reached, may_place=True):
            self.placed_anew = may_place
            cells.append(self)

        def screen(self, offers):
            return offers

        def reach_program(self, added):
            return SimpleNamespace(part_to_base=np.eye(4)[None] + (self.placed_anew * 1000.0))

    def rounds(surface, coverage, sim, config, raster, screen, tried, overtravel_mm, budget):
        return [Paths.from_list([each[int(longest[-1])]])], full, [{"patches": 1}], tried

    programs = []

    def simulated(surface, *args, **kwargs):
        return worse if cells[-1].placed_anew else full

    monkeypatch.setattr(repair_module, "ThroughCell", Cell)
    monkeypatch.setattr(repair_module, "repair_rounds", rounds)
    monkeypatch.setattr(repair_module, "retime", lambda *a: programs.append(a[1]) or SimpleNamespace(
        problems=(), positions_mm=None, approach=None, time_s=None, spray=None, presentation=None))
    monkeypatch.setattr(repair_module, "simulate_program", simulated)
    monkeypatch.setattr(repair_module, "verify", lambda *a: [])
    got = repair(surface, None, plan, None, None, (), before, default_cell(), np.zeros((2, 3)), RdpConfig(),
                 RepairConfig(target=0.97, passes=2, prune=False))   # the mocked programs paint no paths
    assert [c.placed_anew for c in cells] == [True, False]          # the second pass with the part where it stood
    assert got.coverage is full and got.log["discarded_coverage"] == round(worse.absolute_coverage, 4)
    assert len(programs) == 2 and got.reached is programs[1]


def test_repair_keeps_within_its_path_budget_and_leaves_patches_smaller_than_the_minimum_to_the_fan(monkeypatch):
    from ocmg.repair import repair_rounds, rounds as rounds_module
    from ocmg.repair.rounds import repair_log

    surface = PaintSurface(a_box(), SIM)
    paths, _ = plan_raster(surface, SIM.gun, True, SIM.pose_spacing_mm)
    before = simulate_paths(surface, Paths.from_list(list(paths)[::3]), SIM)   # two paths in three left out
    free, free_after, _, _ = repair_rounds(surface, before, SIM, RepairConfig(target=0.999))
    assert sum(p.n_paths for p in free) > 1
    one, one_after, _, tried = repair_rounds(surface, before, SIM, RepairConfig(target=0.999), budget=1)
    assert sum(p.n_paths for p in one) == 1 and one_after.absolute_coverage < free_after.absolute_coverage
    log = repair_log(surface, before, one_after, one, [], tried.exhausted, RepairConfig(), SIM.gun, budget=1)
    assert log["path_budget"] == 1 and "the path budget is spent" in {r["reason"] for r in log["patches_left"]["largest"]}
    monkeypatch.setattr(rounds_module, "PART_SHARE", 1.0)       # the part's own area does not cap the minimum
    huge = RepairConfig(target=0.999, min_patch_share=1000.0)   # every patch is smaller than 1000 footprints
    none, none_after, rounds, tried = repair_rounds(surface, before, SIM, huge)
    assert not none and none_after.absolute_coverage == before.absolute_coverage
    log = repair_log(surface, before, none_after, none, rounds, tried.exhausted, huge, SIM.gun)
    assert all(r["reason"].startswith("smaller than") for r in log["patches_left"]["largest"])


def test_on_a_part_small_against_the_footprint_repair_still_offers_its_patches():
    """A 60 mm cube has 0.02 m^2 to paint: a tenth of the footprint (1767 mm^2) would be a tenth of a face, so the
    smallest patch repaired is 0.1 % of the part's paintable area instead."""
    from ocmg.repair.rounds import PART_SHARE, smallest_patch_mm2

    small = PaintSurface(solid([box([-30, -30, 0], [30, 30, 60])], []), SIM)
    big = PaintSurface(solid([box([-1000, -1000, 0], [1000, 1000, 1000])], []), SIM)
    area = small.areas_mm2[small.exterior].sum()
    assert smallest_patch_mm2(RepairConfig(), SIM.gun, small) == pytest.approx(PART_SHARE * area)
    assert smallest_patch_mm2(RepairConfig(), SIM.gun, big) == pytest.approx(0.1 * np.pi * 75.0 ** 2)


def test_paths_whose_paint_the_rest_lays_are_pruned_but_never_the_protected_ones():
    """Two half-box passes, one pass over the whole box and a dab on one half: one path does the job of the other
    three, and a path that paints nothing goes too; with the first two protected, the whole-box pass goes."""
    from ocmg.repair.prune import redundant_paths

    surface = PaintSurface(a_box(), SIM)
    left = surface.centroids_mm[:, 0] < 0
    dab = left & (surface.centroids_mm[:, 2] > surface.centroids_mm[:, 2].max() - 20)
    films = {0: np.where(left, 6.0, 0.0), 1: np.where(left, 0.0, 6.0), 2: np.full(surface.n_faces, 6.0),
             3: np.where(dab, 6.0, 0.0)}   # path 4 paints nothing
    assert redundant_paths(surface, films, 5, SIM.target_um, max_loss_mm2=0.0) == [0, 1, 3, 4]
    assert redundant_paths(surface, films, 5, SIM.target_um, max_loss_mm2=0.0, keep=2) == [2, 3, 4]
    assert redundant_paths(surface, {0: films[0], 1: films[1]}, 2, SIM.target_um, max_loss_mm2=1.0) == []
