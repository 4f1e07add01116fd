"""Training: the tiny preset overfits hand-made parts, checkpoints load with weights_only and resume exactly, and the
train/predict commands run end to end on a synthetic PaintNet-format dataset."""
import json
from dataclasses import replace

import numpy as np
import pytest
import torch
from click.testing import CliRunner
from rich.console import Console

from ocmg.data.paintnet import read_trajectory
from ocmg.data.preprocess import PreprocessedSample, downsample_poses, make_segments
from ocmg.cli.predict import predict
from ocmg.cli.train import train
from ocmg.learning.config import fit_to_data, make_preset
from ocmg.learning.model import MaskPlannerNet
from ocmg.prediction import assign_masks
from ocmg.infer import Planner, load_planner
from ocmg.learning.train import BEST, LAST, LOG_FILE, fit
from ocmg.normalization import Normalization

QUIET = Console(quiet=True)


@pytest.fixture(autouse=True)
def one_thread():
    """The tiny networks run fastest on one thread (and the test machine's cores are shared)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def box_sample(name, half, n_paths, n_points=1024, seed=0, spacing=0.1):
    """A box (half extents in n.u.) with zig-zag raster paths on its top, front and right faces (one path per face),
    approach = -face normal; the GT as the preprocessing would give it."""
    rng = np.random.default_rng(seed)
    half = np.asarray(half, float)
    faces = [(2, 1.0, (0, 1)), (1, -1.0, (0, 2)), (0, 1.0, (1, 2)), (2, -1.0, (0, 1)), (1, 1.0, (0, 2)),
             (0, -1.0, (1, 2))]
    areas = np.array([half[u] * half[v] for _, _, (u, v) in faces])
    which = rng.choice(6, n_points, p=areas / areas.sum())
    points = rng.uniform(-1, 1, (n_points, 3)) * half
    for f, (axis, sign, _) in enumerate(faces):
        points[which == f, axis] = sign * half[axis]
    per_path = []
    for axis, sign, (u, v) in faces[:n_paths]:
        rows = []
        for r, row in enumerate(np.linspace(-0.8, 0.8, 3) * half[v]):
            p = np.zeros((200, 3))
            p[:, axis], p[:, v] = sign * half[axis], row
            p[:, u] = np.linspace(-half[u], half[u], 200)[::(-1) ** r]
            rows.append(p)
        p = np.concatenate(rows)
        normal = np.zeros(3)
        normal[axis] = sign
        per_path.append(downsample_poses(np.hstack([p, np.tile(-0.25 * normal, (len(p), 1))]), spacing))
    poses = np.concatenate(per_path)
    ids = np.concatenate([np.full(len(p), i) for i, p in enumerate(per_path)])
    segments, seg_ids = make_segments(poses, ids, 4, 1)
    return PreprocessedSample(name, points.astype(np.float32), poses, ids, segments, seg_ids,
                              Normalization((0.0, 0.0, 0.0), 1000.0))


def pcd_numpy(pred_poses, gt_poses):
    d = ((pred_poses[:, None] - gt_poses[None]) ** 2).sum(-1)
    return 1e4 * (d.min(1).mean() + d.min(0).mean())


def planner_quality(planner, samples):
    pcds, paths = [], []
    for s in samples:
        pred = planner.predict(s.points_nu, seed=0)
        pcds.append(pcd_numpy(pred.segments.reshape(-1, 6), s.poses_nu))
        paths.append(len(assign_masks(pred.mask_logits, pred.confidence_logits)[1]))
    return float(np.mean(pcds)), paths


@pytest.mark.slow
def test_tiny_preset_overfits_two_parts(tmp_path):
    samples = [box_sample("a", (0.8, 0.3, 0.3), n_paths=2, seed=0), box_sample("b", (0.3, 0.8, 0.4), 3, seed=1)]
    config = make_preset("tiny")
    untrained_cfg = fit_to_data(config, max(len(s.segments) for s in samples), 3)
    torch.manual_seed(config.schedule.seed)
    untrained = Planner(MaskPlannerNet(untrained_cfg.model).eval(), untrained_cfg, 1000.0, torch.device("cpu"))
    pcd_before, _ = planner_quality(untrained, samples)

    result = fit(config, samples, [], 1000.0, "handmade", tmp_path, console=QUIET, progress=False)
    planner = load_planner(result.last_checkpoint)
    pcd_after, paths = planner_quality(planner, samples)
    assert pcd_after < pcd_before / 10, (pcd_before, pcd_after)
    assert paths == [2, 3]
    records = [json.loads(line) for line in (tmp_path / LOG_FILE).read_text().splitlines()]
    assert len(records) == config.schedule.epochs
    assert records[-1]["train_mask_bce"] < records[config.loss.mask_from_epoch]["train_mask_bce"]


def short_config():
    cfg = make_preset("tiny")
    return replace(cfg, schedule=replace(cfg.schedule, epochs=6, checkpoint_every=3, validate_every=3,
                                         lr_milestones=(2, 5)),
                   loss=replace(cfg.loss, curriculum_milestones=(2, 4), mask_from_epoch=3))


def three_parts():
    return [box_sample(f"p{i}", half, n, seed=i) for i, (half, n) in
            enumerate([((0.8, 0.3, 0.3), 2), ((0.3, 0.8, 0.4), 3), ((0.5, 0.5, 0.5), 3)])]


def test_checkpoint_loads_weights_only_and_resume_continues_the_run(tmp_path):
    parts = three_parts()
    train_parts, val_parts = parts[:2] + parts[:1], parts[2:]
    straight = fit(short_config(), train_parts, val_parts, 1000.0, "fp", tmp_path / "a", console=QUIET,
                   progress=False)
    ckpt = torch.load(straight.last_checkpoint, weights_only=True)
    assert ckpt["epoch"] == 6 and ckpt["scale_mm"] == 1000.0 and ckpt["fingerprint"] == "fp"
    assert ckpt["config"]["model"]["n_segments"] == straight.config.model.n_segments
    assert ckpt["curriculum"] == {"w_backward_point": pytest.approx(1.0), "w_backward_segment": pytest.approx(1.0),
                                  "mask_loss": True}
    assert {"optimizer", "scheduler", "rng", "best"} <= set(ckpt)
    assert straight.best_checkpoint is not None and (tmp_path / "a" / BEST).is_file()

    fit(short_config(), train_parts, val_parts, 1000.0, "fp", tmp_path / "b", epochs=3, console=QUIET,
        progress=False)
    with pytest.raises(ValueError, match="dataset changed"):
        fit(short_config(), train_parts, val_parts, 1000.0, "other", tmp_path / "b", resume=True, console=QUIET)
    resumed = fit(short_config(), train_parts, val_parts, 1000.0, "fp", tmp_path / "b", resume=True, epochs=6,
                  console=QUIET, progress=False)
    assert resumed.epochs_run == 3
    a, b = torch.load(straight.last_checkpoint, weights_only=True), torch.load(resumed.last_checkpoint,
                                                                                weights_only=True)
    # Exact up to the bf16 rounding of the stored Adam moments (the price of a last.pt small enough to commit).
    for k, v in a["model"].items():
        torch.testing.assert_close(v, b["model"][k], rtol=0, atol=2e-3, msg=k)  # two Adam steps of lr 1e-3
    log_a = [json.loads(x) for x in (tmp_path / "a" / LOG_FILE).read_text().splitlines()]
    log_b = [json.loads(x) for x in (tmp_path / "b" / LOG_FILE).read_text().splitlines()]
    assert [r["train_total"] for r in log_a[:4]] == [r["train_total"] for r in log_b[:4]]  # before the moments are read
    # (the bf16 moments' rounding drifts the losses after resume by up to 0.12 % on an AMD EPYC, 0.1 % on a Xeon)
    np.testing.assert_allclose([r["train_total"] for r in log_a], [r["train_total"] for r in log_b], rtol=3e-3)

    planner = load_planner(resumed.last_checkpoint)  # rebuilt from the checkpoint alone
    net = MaskPlannerNet(straight.config.model)
    net.load_state_dict(b["model"])
    same = Planner(net.eval(), straight.config, 1000.0, torch.device("cpu"))
    np.testing.assert_array_equal(planner.predict(parts[0].points_nu).segments,
                                  same.predict(parts[0].points_nu).segments)


@pytest.mark.slow
def test_a_committed_run_resumes_on_a_fresh_machine_with_its_data_made_again(tmp_path):
    """What a repository holds of a run (config, recipe, log, last.pt; no data, no cache, no best.pt) resumes with
    `ocmg train --resume --out RUN` alone: the data are generated again from the recipe, checked against its hash,
    and the loss curve continues as the uninterrupted run's (within 1e-3 relative: bf16 Adam moments)."""
    import shutil

    from ocmg.data.synth.driver import synthesize
    from ocmg.learning.runs import train_folders

    data = tmp_path / "data"
    synthesize("cuboids", 6, 3, data, jobs=1)
    straight, committed = tmp_path / "a", tmp_path / "clone" / "run"

    def commit_after_two_epochs(record):  # what a commit made at that moment holds
        if record["epoch"] == 1:
            committed.mkdir(parents=True)
            for name in ("config.json", "recipe.json", LOG_FILE, LAST):
                shutil.copy(straight / name, committed / name)

    train_folders([data / "cuboids"], straight, preset="tiny", epochs=4, settings=("schedule.checkpoint_every=1",),
                  cache_dir=tmp_path / "cache-a", console=QUIET, progress=False, on_epoch=commit_after_two_epochs)
    assert (committed / LAST).stat().st_size < 15e6
    runner = CliRunner()
    shutil.rmtree(data)  # a fresh machine: no data, no cache

    resumed = runner.invoke(train, ["--resume", "--out", str(committed), "--epochs", "4", "--threads", "1",
                                    "--quiet", "--cache-dir", str(tmp_path / "cache-c")])
    assert resumed.exit_code == 0, resumed.output
    assert "generating it again" in resumed.output and (data / "cuboids" / "train_split.json").is_file()
    log_a = [json.loads(x) for x in (straight / LOG_FILE).read_text().splitlines()]
    log_c = [json.loads(x) for x in (committed / LOG_FILE).read_text().splitlines()]
    assert [r["epoch"] for r in log_c] == [0, 1, 2, 3]
    assert all(r["cpu"] and r["precision"] in ("fp32", "bf16") for r in log_c)
    np.testing.assert_allclose([r["train_total"] for r in log_c], [r["train_total"] for r in log_a], rtol=1e-3)

    (data / "cuboids" / "00000" / "trajectory.txt").write_text("X;Y;Z;A;B;C;strokeId\n")
    changed = runner.invoke(train, ["--resume", "--out", str(committed), "--epochs", "5", "--threads", "1",
                                    "--quiet", "--cache-dir", str(tmp_path / "cache-c")])
    assert changed.exit_code != 0 and "differ from those the run" in changed.output


@pytest.mark.slow
def test_train_and_predict_commands_on_synthetic_cuboids(tmp_path):
    from ocmg.data.synth.driver import synthesize

    synthesize("cuboids", 6, 0, tmp_path / "data", jobs=1)
    data = tmp_path / "data" / "cuboids"
    run = tmp_path / "run"
    runner = CliRunner()
    args = ["--data", str(data), "--preset", "tiny", "--out", str(run), "--epochs", "2", "--threads", "1",
            "--cache-dir", str(tmp_path / "cache"), "--quiet"]
    res = runner.invoke(train, args)
    assert res.exit_code == 0, res.output
    assert "per-epoch log" in res.output and (run / LAST).is_file() and (run / "config.json").is_file()
    assert len((run / LOG_FILE).read_text().splitlines()) == 2
    again = runner.invoke(train, args)
    assert again.exit_code != 0 and "--resume" in again.output

    res = runner.invoke(predict, ["--model", str(run / LAST), "--data", str(data), "--split", "test",
                                  "--out", str(tmp_path / "pred"), "--threads", "1"])
    assert res.exit_code == 0, res.output
    test_names = json.loads((data / "test_split.json").read_text())
    config = json.loads((run / "config.json").read_text())
    k, lam = config["model"]["n_segments"], config["model"]["lam"]
    for name in test_names:
        paths = read_trajectory(tmp_path / "pred" / f"{name}.txt")  # the PaintNet reader accepts it
        assert len(paths.positions_mm) == k * lam
        assert np.allclose(np.linalg.norm(paths.approach, axis=1), 1.0, atol=1e-5)
        assert np.abs(paths.positions_mm).max() < 5000  # millimetres, near the part


@pytest.mark.slow
def test_predict_can_write_concatenated_paths(tmp_path):
    from ocmg.data.synth.driver import synthesize

    synthesize("cuboids", 4, 1, tmp_path / "data", jobs=1)
    data = tmp_path / "data" / "cuboids"
    run = tmp_path / "run"
    runner = CliRunner()
    res = runner.invoke(train, ["--data", str(data), "--preset", "tiny", "--out", str(run), "--epochs", "1",
                                "--threads", "1", "--cache-dir", str(tmp_path / "cache"), "--quiet"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(predict, ["--model", str(run / LAST), "--data", str(data), "--split", "test",
                                  "--out", str(tmp_path / "pred"), "--threads", "1", "--concatenate"])
    assert res.exit_code == 0 and "concatenated paths" in res.output, res.output
    config = json.loads((run / "config.json").read_text())
    for name in json.loads((data / "test_split.json").read_text()):
        paths = read_trajectory(tmp_path / "pred" / f"{name}.txt")
        assert paths.n_paths >= 1
        assert len(paths.positions_mm) != config["model"]["n_segments"] * config["model"]["lam"]  # not raw poses
