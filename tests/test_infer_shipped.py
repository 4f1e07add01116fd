"""The shipped planner: `ocmg models` lists it as the default, it stays within the package size budget, and `ocmg run`
and `ocmg predict` use it when no --model is given. Skipped while no model is shipped (pipeline/models/*.md says why);
the same resolution on a model folder made in the test is covered by test_infer.py."""
import json
from pathlib import Path

from ocmg.infer import load_planner
import pytest

from ocmg.models import DEFAULT_MODEL, MODELS_DIR, installed_models, resolve_model
from helpers import ocmg

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
pytestmark = pytest.mark.skipif(not (MODELS_DIR / f"{DEFAULT_MODEL}.pt").is_file(),
                                reason=f"no {DEFAULT_MODEL}.pt shipped in {MODELS_DIR}")



def test_the_default_model_is_installed_small_and_listed():
    models = installed_models()
    assert DEFAULT_MODEL in [m.name for m in models]
    assert sum(f.stat().st_size for f in MODELS_DIR.iterdir() if f.is_file()) < 60e6
    assert all(m.card is not None and "## Metrics" in m.card.read_text() for m in models)
    planner = load_planner(resolve_model(None), "cpu")
    assert planner.config.model.resolved and planner.scale_mm > 0
    listed = ocmg("models")
    assert listed.returncode == 0 and f"{DEFAULT_MODEL} (default)" in listed.stdout


def test_run_and_predict_use_the_shipped_model_without_model_option(tmp_path):
    out = tmp_path / "programs"
    result = ocmg("run", EXAMPLES / "parts" / "cabinet.obj", "--out", out, "--no-simulate")
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads((out / "cabinet" / "summary.json").read_text())
    assert summary["model"]["checkpoint"] == f"{DEFAULT_MODEL}.pt" and summary["plan"]["planner"] == "model"
    assert summary["n_paths"] >= 1 and (out / "cabinet" / "waypoints.csv").stat().st_size > 0

    from ocmg.data.synth.driver import synthesize

    synthesize("cuboids", 5, 0, tmp_path / "data", jobs=1)
    predicted = ocmg("predict", "--data", tmp_path / "data" / "cuboids", "--out", tmp_path / "pred", "--threads", "1")
    assert predicted.returncode == 0, predicted.stdout + predicted.stderr
    assert len(list((tmp_path / "pred").glob("*.txt"))) == len(
        json.loads((tmp_path / "data" / "cuboids" / "test_split.json").read_text()))
    wrong = ocmg("run", EXAMPLES / "parts" / "cabinet.obj", "--out", tmp_path / "o2", "--model", "nosuchmodel")
    assert wrong.returncode == 2 and "nosuchmodel: no such checkpoint file or shipped model" in wrong.stderr
