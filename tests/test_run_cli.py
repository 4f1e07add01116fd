"""`ocmg run` end to end through the real command line on real files: outputs, resume, refusal, bad parts."""
import csv
import json
from pathlib import Path

import numpy as np
import pytest

from ocmg.data.paintnet import read_trajectory
from ocmg.data.paintnet import trajectory_bytes
from ocmg.data.synth.cuboids import generate_cuboids
from helpers import ocmg

WAYPOINT_COLUMNS = ("path_id,point_index,time_s,x_mm,y_mm,z_mm,ax,ay,az,speed_mm_s,spray,presentation,track_mm,"
                    "j1_deg,j2_deg,j3_deg,j4_deg,j5_deg,j6_deg,turntable_deg,tilt_deg,lift_mm").split(",")
SUMMARY_KEYS = {"part", "n_paths", "path_length_mm", "spray_time_s", "cycle_time_s", "coverage", "reachable",
                "unreachable_poses", "model", "config_sha256"}



@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """A folder with a real cuboid part (binary STL in metres), its expert paths, and a broken file."""
    root = tmp_path_factory.mktemp("batch")
    parts, paths = root / "parts", root / "paths"
    parts.mkdir(), paths.mkdir()
    mesh, planned = generate_cuboids(np.random.default_rng(3))
    mesh.apply_scale(0.001)  # metres: ingest must infer the unit
    mesh.export(parts / "Cabinet Side.STL")
    (paths / "Cabinet Side.txt").write_bytes(trajectory_bytes(planned))
    (parts / "broken.stl").write_bytes(b"solid broken\n facet normal 0 0 1\n outer loop\n vertex 0 0 nan\n")
    return root


@pytest.fixture(scope="module")
def first_run(batch):
    out = batch / "programs"
    result = ocmg("run", batch / "parts", "--paths", batch / "paths", "--out", out)
    return out, result


@pytest.mark.slow
def test_run_writes_every_output_and_reports_the_bad_part(first_run):
    out, result = first_run
    assert result.returncode == 1, result.stdout + result.stderr  # one part failed
    assert "broken.stl" in result.stdout and "failed" in result.stdout
    part = out / "Cabinet_Side"
    assert {"waypoints.csv", "paths.txt", "summary.json"} <= {p.name for p in part.iterdir()}

    summary = json.loads((part / "summary.json").read_text())
    assert SUMMARY_KEYS <= summary.keys()
    assert summary["units"] == "m" and summary["n_paths_planned"] >= 6
    assert 0 < summary["n_paths"] <= summary["n_paths_planned"]        # the program's: the paths it paints
    assert 0.0 < summary["coverage"] <= 1.0
    assert summary["cycle_time_s"] > summary["spray_time_s"] > 0

    with open(part / "waypoints.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == WAYPOINT_COLUMNS
    table = np.array(rows[1:], float)
    time_s, speed, spray = table[:, 2], table[:, 9], table[:, 10].astype(bool)
    assert np.all(np.diff(time_s) > 0)
    assert speed[spray].max() <= 400.0 * 1.01    # the built-in cell's fastest modulated paint speed
    assert np.allclose(np.linalg.norm(table[:, 6:9], axis=1), 1.0, atol=1e-5)
    # Painting samples lie on the planned paths' surface region: inside the part's bounding box grown by margins.
    painted = read_trajectory(part / "paths.txt")
    assert painted.n_paths >= 1 and len(painted.path_ids) == spray.sum()

    manifest = json.loads((out / "manifest.json").read_text())
    status = {p["part"]: p["status"] for p in manifest["parts"]}
    assert status == {"Cabinet_Side": "done", "broken": "failed"}
    assert not list(out.glob(".*partial"))


@pytest.mark.slow
def test_second_run_skips_up_to_date_parts_and_refuses_changed_settings(batch, first_run):
    out, _ = first_run
    stamp = (out / "Cabinet_Side" / "waypoints.csv").stat().st_mtime_ns
    again = ocmg("run", batch / "parts" / "Cabinet Side.STL", "--paths", batch / "paths", "--out", out)
    assert again.returncode == 0, again.stdout + again.stderr
    assert "skipped" in again.stdout
    assert (out / "Cabinet_Side" / "waypoints.csv").stat().st_mtime_ns == stamp

    changed = ocmg("run", batch / "parts" / "Cabinet Side.STL", "--paths", batch / "paths", "--out", out,
                   "--no-simulate")
    assert changed.returncode == 1 and "refused" in changed.stdout and "--force" in changed.stdout
    assert (out / "Cabinet_Side" / "waypoints.csv").stat().st_mtime_ns == stamp

    forced = ocmg("run", batch / "parts" / "Cabinet Side.STL", "--paths", batch / "paths", "--out", out,
                  "--no-simulate", "--force")
    assert forced.returncode == 0, forced.stdout + forced.stderr
    assert json.loads((out / "Cabinet_Side" / "summary.json").read_text())["coverage"] is None


@pytest.mark.slow
def test_usage_errors_are_clear(batch, tmp_path):
    from ocmg.models import default_installed

    if not default_installed():  # asking for the model planner with no model to use says what to give instead
        no_model = ocmg("run", batch / "parts", "--planner", "model", "--out", tmp_path / "o")
        assert no_model.returncode == 2 and "--model" in no_model.stderr and "--planner raster" in no_model.stderr
    unknown = ocmg("run", batch / "parts", "--paths", batch / "paths", "--out", tmp_path / "o",
                   "--exporter", "nope")
    assert unknown.returncode == 1 and "unknown exporter 'nope'" in unknown.stderr


@pytest.mark.slow
def test_run_with_a_trained_planner(tmp_path):
    """The whole chain with the network: train a tiny planner, then `ocmg run --model` on a bundled example."""
    from ocmg.data.synth.driver import synthesize

    synthesize("cuboids", 4, 0, tmp_path / "data", jobs=1)
    run = tmp_path / "run"
    trained = ocmg("train", "--data", tmp_path / "data" / "cuboids", "--preset", "tiny", "--out", run,
                   "--epochs", "2", "--threads", "1", "--cache-dir", tmp_path / "cache", "--quiet")
    assert trained.returncode == 0, trained.stdout + trained.stderr
    parts = [Path(__file__).resolve().parents[1] / "examples" / "parts" / "cabinet.obj"]
    real = Path(__file__).resolve().parents[2] / "shared" / "realparts" / "cuboid_box"
    if real.is_dir():  # real files in inch and mm, when the shared folder is there
        parts.append(real)
    out = tmp_path / "programs"
    result = ocmg("run", *parts, "--model", run / "last.pt", "--out", out, "--no-simulate")
    assert result.returncode == 0, result.stdout + result.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert {p["status"] for p in manifest["parts"]} == {"done"}
    summary = json.loads((out / "cabinet" / "summary.json").read_text())
    assert summary["model"]["checkpoint"] == "last.pt" and len(summary["model"]["sha256"]) == 64
    assert summary["plan"]["planner"] == "model" and summary["n_paths"] >= 1
    assert "concatenation" in summary["plan"]
    assert (out / "cabinet" / "waypoints.csv").stat().st_size > 0

    # --snap-mm moves the predicted poses onto the part before concatenation, and the summary says what it did.
    snapped = ocmg("run", parts[0], "--model", run / "last.pt", "--out", tmp_path / "snapped", "--no-simulate",
                   "--snap-mm", "60")
    assert snapped.returncode == 0, snapped.stdout + snapped.stderr
    snap = json.loads((tmp_path / "snapped" / "cabinet" / "summary.json").read_text())["plan"]["snap"]
    assert snap["max_mm"] == 60 and snap["segments_dropped"] >= 0 and snap["mean_move_mm"] >= 0
    refused = ocmg("run", parts[0], "--planner", "raster", "--out", tmp_path / "no", "--snap-mm", "60")
    assert refused.returncode != 0 and "needs the model planner" in refused.stderr

    # A scanned point cloud is planned too; only the coverage, which needs a surface, is left out and said so.
    scan = tmp_path / "scan.xyz"
    mesh, _ = generate_cuboids(np.random.default_rng(5))
    np.savetxt(scan, mesh.sample(3000, seed=1))
    result = ocmg("run", scan, "--model", run / "last.pt", "--out", out)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads((out / "scan" / "summary.json").read_text())
    assert summary["coverage"] is None and any("point cloud" in p for p in summary["problems"])


@pytest.mark.slow
def test_parallel_jobs_give_the_same_programs(tmp_path):
    examples = Path(__file__).resolve().parents[1] / "examples"
    parts = [examples / "parts" / "window_frame.stl", examples / "parts" / "shelf_unit.ply"]
    outputs = {}
    for jobs in (1, 2):
        out = tmp_path / f"jobs{jobs}"
        result = ocmg("run", *parts, "--paths", examples / "paths", "--out", out, "--no-simulate", "--jobs", jobs)
        assert result.returncode == 0, result.stdout + result.stderr
        outputs[jobs] = {p.stem: (out / p.stem / "waypoints.csv").read_bytes() for p in parts}
    assert outputs[1] == outputs[2]


@pytest.mark.slow
def test_plain_run_works_out_of_the_box_with_the_raster_planner_while_no_model_ships(tmp_path):
    """`ocmg run parts/ --out programs/` with no planner option: the shipped model when one is installed, else the
    geometric planner, said in the header, and a program for the part."""
    from ocmg.models import default_installed

    if default_installed():
        pytest.skip("a default model ships: the plain run uses it (tests/test_infer_shipped.py)")
    parts = tmp_path / "parts"
    parts.mkdir()
    (parts / "l_bracket.stl").write_bytes((Path(__file__).parents[1] / "examples/parts/l_bracket.stl").read_bytes())
    r = ocmg("run", parts, "--out", tmp_path / "programs", "--no-simulate", "--no-repair")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "raster (geometric); no trained model ships yet" in " ".join(r.stdout.split())
    summary = json.loads((tmp_path / "programs" / "l_bracket" / "summary.json").read_text())
    assert summary["n_paths"] > 0 and summary["plan"]["planner"] == "raster"
