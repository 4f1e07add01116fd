"""Small parts for the raster planner and repair tests (mm, standing on z = 0), and `ocmg run --planner raster`
end to end through the default cell on them."""
import json
import subprocess
import sys

import pytest

from ocmg.data.synth.raster import box, solid


def a_box():
    return box([-250, -175, 0], [250, 175, 400])


def a_frame():
    """A window frame standing upright: 700 x 500 mm, 60 mm bars, 50 mm deep, one crossbar."""
    outer = box([-350, -25, 0], [350, 25, 500])
    holes = [box([-290, -30, 60], [290, 30, 220]), box([-290, -30, 280], [290, 30, 440])]
    return solid([outer], holes)


def an_open_shelf():
    """An open-front shelf 500 x 300 x 400 mm of 20 mm boards, open towards -y, one shelf board."""
    outer = box([-250, -150, 0], [250, 150, 400])
    cavities = [box([-230, -160, 20], [230, 130, 190]), box([-230, -160, 210], [230, 130, 380])]
    return solid([outer], cavities)


def a_tall_shelf():
    """An open-front shelf 600 x 400 x 900 mm of 20 mm boards, open towards -y, three compartments 273 mm high."""
    t, h = 20.0, (900 - 4 * 20.0) / 3
    cavities = [box([-300 + t, -210, t + k * (h + t)], [300 - t, 200 - t, t + k * (h + t) + h]) for k in range(3)]
    return solid([box([-300, -200, 0], [300, 200, 900])], cavities)


def a_bent_bracket():
    """A bent sheet-metal bracket: 3 mm sheet, a 300 x 200 base, a 250 mm web up one side, a 80 mm lip."""
    t = 3.0
    return solid([box([0, 0, 0], [300, 200, t]), box([0, 0, 0], [t, 200, 250]), box([300 - t, 0, 0], [300, 200, 80])])


def a_pocket_part():
    """A 500 x 400 x 150 mm block with a 250 x 110 mm pocket 100 mm deep (its walls only visible at an angle)."""
    return solid([box([-250, -200, 0], [250, 200, 150])], [box([-125, -55, 50], [125, 55, 151])])


PARTS = {"box": a_box, "frame": a_frame, "open_shelf": an_open_shelf, "tall_shelf": a_tall_shelf,
         "bent_bracket": a_bent_bracket, "pocket_part": a_pocket_part}


# Through the default cell: the shelves' compartment floors need the gun leaning out of the opening (repair screens
# one direction per tilt through the robot)
CELL_PARTS = tuple(PARTS)


@pytest.fixture(scope="module")
def raster_run(tmp_path_factory):
    """`ocmg run --planner raster` (repair on by default) on the parts, through the default cell."""
    root = tmp_path_factory.mktemp("raster_run")
    for name in CELL_PARTS:
        PARTS[name]().export(root / f"{name}.stl")
    out = root / "programs"
    result = subprocess.run([sys.executable, "-m", "ocmg", "run", str(root), "--planner", "raster", "--jobs", "2",
                             "--out", str(out)], capture_output=True, text=True, timeout=1800)
    return out, result


@pytest.mark.slow
def test_raster_run_writes_programs_with_the_repair_in_the_summary(raster_run):
    out, result = raster_run
    assert result.returncode == 0, result.stdout + result.stderr
    assert "raster (geometric), repair to 97 % coverage" in result.stdout
    for name in CELL_PARTS:
        summary = json.loads((out / name / "summary.json").read_text())
        assert summary["plan"]["planner"] == "raster" and summary["n_paths"] >= 3
        log = summary["repair"]
        modulated = summary["modulation"]        # the program kept: modulated, or the repaired one at one speed
        final = modulated["modulated"]["coverage"] if modulated.get("kept") else log["coverage_after"]
        assert log["target"] == 0.97 and final == pytest.approx(summary["coverage"], abs=1e-4)
        dropped = log["pruned"]["paths_dropped"] if log["pruned"]["kept"] else 0   # pruning may drop plan paths
        assert summary["n_paths"] + dropped >= log["paths_added"] >= 0
        rows = (out / name / "paths.txt").read_text().split()
        strokes = {r.split(";")[-1] for r in rows if ";" in r}
        assert len(strokes) >= summary["n_paths"]  # every path exported (a path cut across presentations: pieces)


@pytest.mark.slow
def test_raster_run_reaches_the_coverage_target_through_the_cell(raster_run):
    out, result = raster_run
    assert result.returncode == 0, result.stdout + result.stderr
    for name in CELL_PARTS:
        summary = json.loads((out / name / "summary.json").read_text())
        assert summary["coverage"] >= 0.97, (name, summary["repair"])
