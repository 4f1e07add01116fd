"""The cell is the one owner of the gun, the paint speed and the floor rule: a cell with a 200 mm stand-off and a
300 mm/s paint speed plans, times, simulates and reports with exactly those values in `ocmg run`, `ocmg simulate
--cell` and `ocmg eval --cell`."""
import csv
import json

import numpy as np
import pytest
import trimesh

from ocmg.data.paintnet import read_trajectory, trajectory_bytes, write_sample, write_splits
from ocmg.robot.cell import default_cell, load_cell, pose_matrix
from ocmg.settings import run_settings
from ocmg.simulate import GunConfig
from helpers import ocmg

CELL_FILE = "[tool.gun]\nstandoff_mm = 200.0\n[motion]\npaint_speed_mm_s = 300.0\n[paint]\nmodulate = false\n"
COAT_TARGET_UM = 0.3 * GunConfig(standoff_mm=200.0).coat_um(300.0)  # the default target at this cell's speed


@pytest.fixture(scope="module")
def booth(tmp_path_factory):
    """The cell file, a 400 x 300 x 300 mm box and `ocmg run --planner raster` of it through the cell."""
    root = tmp_path_factory.mktemp("cell_owner")
    (root / "booth.toml").write_text(CELL_FILE)
    (root / "parts").mkdir()
    trimesh.creation.box((400.0, 300.0, 300.0)).export(root / "parts" / "box.stl")
    result = ocmg("run", root / "parts", "--planner", "raster", "--no-repair", "--cell", root / "booth.toml",
                  "--units", "mm", "--out", root / "out")
    assert result.returncode == 0, result.stdout + result.stderr
    return root


def _sim_values(config: dict) -> tuple:
    return config["gun"]["standoff_mm"], config["speed_mm_s"], config["time_step_s"]


@pytest.mark.slow
def test_run_plans_times_simulates_and_reports_with_the_cells_gun_and_speed(booth):
    cell = load_cell(booth / "booth.toml")
    out = booth / "out" / "box"
    summary = json.loads((out / "summary.json").read_text())
    assert _sim_values(summary["simulation"]) == (200.0, 300.0, 10.0 / 300.0)
    assert summary["simulation"]["floor"] is True           # the part stands on the turntable
    assert summary["coverage_figures"]["target_um"] == pytest.approx(COAT_TARGET_UM)
    with open(out / "waypoints.csv") as fh:
        rows = list(csv.DictReader(fh))
    spray = [r for r in rows if r["spray"] == "1"]
    speed = np.array([float(r["speed_mm_s"]) for r in spray])
    assert speed.max() <= 1.01 * 300.0 and np.median(speed) == pytest.approx(300.0, rel=0.02)
    steps = np.diff([float(r["time_s"]) for r in rows])
    assert steps.max() <= 10.0 / 300.0 + 1e-3                # one 10 mm grid step at the paint speed
    # The robot's joints put this cell's TCP, 200 mm ahead of the nozzle, on the planned deposition points.
    first = [r for r in spray if r["presentation"] == "0"]
    joints = np.array([[float(r[f"j{i}_deg"]) for i in range(1, 7)] for r in first])
    tcp_part = np.array([[float(r[k]) for k in ("x_mm", "y_mm", "z_mm")] for r in first])
    placed = summary["placement"]
    to_part = np.linalg.inv(pose_matrix(placed["position_mm"], placed["rotation_deg"]))

    def error_mm(c):
        tcp = c.tcp_poses(joints)[:, :3, 3] @ to_part[:3, :3].T + to_part[:3, 3]
        return np.linalg.norm(tcp - tcp_part, axis=1).max()

    assert error_mm(cell) < 1.0 and error_mm(default_cell()) > 50.0
    with np.load(out / "report.npz") as report:
        assert float(report["paint_speed_mm_s"]) == 300.0


def test_simulate_paints_with_the_cells_gun_and_speed(booth):
    out = booth / "sim.json"
    result = ocmg("simulate", booth / "parts" / "box.stl", booth / "out" / "box" / "paths.txt", "--cell",
                  booth / "booth.toml", "--json", out)
    assert result.returncode == 0, result.stdout + result.stderr
    figures = json.loads(out.read_text())
    assert _sim_values(figures["config"]) == (200.0, 300.0, 10.0 / 300.0)
    assert figures["cell"] == str(booth / "booth.toml") and figures["target_um"] == pytest.approx(COAT_TARGET_UM)


@pytest.mark.slow
def test_eval_simulates_with_the_cells_gun_and_speed(booth):
    paths = read_trajectory(booth / "out" / "box" / "paths.txt")
    category = booth / "data" / "boxes"
    write_sample(category, "box", trimesh.creation.box((400.0, 300.0, 300.0)), paths)
    write_splits(category, ["box"], ["box"])
    (booth / "pred").mkdir()
    (booth / "pred" / "box.txt").write_bytes(trajectory_bytes(paths))
    out = booth / "eval.json"
    result = ocmg("eval", "--data", category, "--pred", booth / "pred", "--cell", booth / "booth.toml", "--out", out)
    assert result.returncode == 0, result.stdout + result.stderr
    scores = json.loads(out.read_text())
    assert (scores["gun"]["standoff_mm"], scores["speed_mm_s"]) == (200.0, 300.0)
    assert scores["cell"] == str(booth / "booth.toml")
    assert scores["categories"]["boxes"]["summary"]["coverage"]["mean"] == pytest.approx(1.0)


def test_run_settings_simulate_as_the_cell_paints_and_choose_the_planner_in_one_place(booth):
    cell = load_cell(booth / "booth.toml")
    settings = run_settings(cell, planner="raster")
    assert settings.sim == cell.sim_config() and settings.sim.gun.standoff_mm == 200.0
    assert run_settings(cell, paths_dir=booth).planner == "paths"
    with pytest.raises(ValueError, match="--planner raster plans from the part alone"):
        run_settings(cell, planner="raster", paths_dir=booth)
    with pytest.raises(ValueError, match="give a planner"):
        run_settings(cell, planner="paths")
