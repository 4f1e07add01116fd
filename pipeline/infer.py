"""The `infer` stage: a trained planner (checkpoint -> network in eval mode) and its prediction for one part's point
cloud. The run path imports only this module, the network definition and its config, never the training code."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import trimesh

from .ingest import Part
from .learning.config import TrainConfig
from .learning.model import MaskPlannerNet
from .normalization import Normalization
from .paths import Paths
from .sample import mesh_cloud, sample_part

CHECKPOINT_FORMAT = "ocmg-maskplanner-1"


@dataclass(frozen=True)
class Prediction:
    """One forward pass of the planner, in normalized units.

    segments:          (K, lam, 6) short path segments; poses [x, y, z, 0.25*ax, 0.25*ay, 0.25*az].
    mask_logits:       (N, K) logit that segment k belongs to path mask n.
    confidence_logits: (N,) logit that mask n is a real path.
    normalization:     maps the segments back to the part's millimetres.
    """

    segments: np.ndarray
    mask_logits: np.ndarray
    confidence_logits: np.ndarray
    normalization: Normalization


def checkpoint_device(device: str | torch.device | None = None) -> torch.device:
    if device is None:
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def autocast_for(config: TrainConfig, device: torch.device, training: bool = True) -> torch.autocast:
    """bf16 autocast of the network where the preset asks for it (the losses always run in float32). On CPU only in
    training: a single-cloud forward pass is faster in float32."""
    enabled = config.cuda_autocast if device.type == "cuda" else config.cpu_bf16 and training
    return torch.autocast(device.type, dtype=torch.bfloat16, enabled=enabled)


def read_checkpoint(path: Path) -> dict:
    """A checkpoint dict (weights_only load); raises ValueError naming the file when it is not one of ours."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: checkpoint not found")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several types for foreign or corrupt files
        raise ValueError(f"{path}: not a readable checkpoint ({type(err).__name__}: {err})") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{path}: not an ocmg planner checkpoint (format {CHECKPOINT_FORMAT!r} expected)")
    return ckpt


@dataclass
class Planner:
    """A network in eval mode with its preset and the dataset scale (mm per normalized unit)."""

    model: MaskPlannerNet
    config: TrainConfig
    scale_mm: float
    device: torch.device

    @property
    def n_points(self) -> int:
        return self.config.data.n_points

    def predict(self, points_nu: np.ndarray, normalization: Normalization | None = None,
                seed: int = 0) -> Prediction:
        """(n, 3) cloud in n.u. -> Prediction. A cloud of another size is first subsampled (or resampled with
        repeats) to the preset's point count; the same cloud and seed give the same prediction."""
        points = np.asarray(points_nu, np.float32)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise ValueError(f"points_nu must be an (n, 3) array, got shape {points.shape}")
        if not np.isfinite(points).all():
            raise ValueError("points_nu contains NaN or infinite values")
        if len(points) != self.n_points:
            rng = np.random.default_rng(seed)
            points = points[rng.choice(len(points), self.n_points, replace=len(points) < self.n_points)]
        x = torch.from_numpy(points).to(self.device).unsqueeze(0)
        with torch.inference_mode(), autocast_for(self.config, self.device, training=False):
            out = self.model(x, generator=torch.Generator().manual_seed(int(seed)))
        norm = normalization if normalization is not None else Normalization((0.0, 0.0, 0.0), self.scale_mm)
        return Prediction(out.segments[0].float().cpu().numpy(), out.mask_logits[0].float().cpu().numpy(),
                          out.confidence_logits[0].float().cpu().numpy(), norm)


def planner_from_checkpoint(ckpt: dict, device: str | torch.device | None = None) -> Planner:
    """A checkpoint dict (a training run's, or a shipped float16 one) -> Planner; weights are cast to float32."""
    config = TrainConfig.from_dict(ckpt["config"])
    model = MaskPlannerNet(config.model)
    model.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in ckpt["model"].items()})
    dev = checkpoint_device(device)
    return Planner(model.to(dev).eval(), config, float(ckpt["scale_mm"]), dev)


def load_planner(checkpoint: Path | str, device: str | torch.device | None = None) -> Planner:
    """Checkpoint file (best.pt or last.pt of a run, or a shipped model) -> Planner on device (CUDA when
    available by default)."""
    ckpt = read_checkpoint(Path(checkpoint))
    try:
        return planner_from_checkpoint(ckpt, device)
    except (KeyError, TypeError, ValueError, AttributeError, RuntimeError) as err:  # a damaged or foreign dict
        raise ValueError(f"{checkpoint}: not a usable planner checkpoint ({type(err).__name__}: "
                         f"{str(err).strip().splitlines()[0] if str(err).strip() else ''})") from None


def predict_part(planner: Planner, part: Part, seed: int = 0) -> Prediction:
    """An ingested Part (mesh or scanned cloud, mm) -> Prediction, its cloud sampled and normalized as the training
    data was."""
    cloud = sample_part(part, planner.scale_mm, planner.n_points, seed)
    return planner.predict(cloud.points_nu, cloud.normalization, seed)


def predict_mesh(planner: Planner, mesh_mm: trimesh.Trimesh, seed: int = 0) -> Prediction:
    """A mesh in mm (e.g. a dataset sample's) -> Prediction, sampled and normalized as the training data was."""
    cloud = mesh_cloud(mesh_mm, planner.scale_mm, planner.n_points, seed)
    return planner.predict(cloud.points_nu, cloud.normalization, seed)


def prediction_paths(prediction: Prediction, threshold: float = 0.5) -> Paths:
    """All K*lam raw poses in mm as Paths, each segment labelled with its assigned mask (reference 5.1); rows are
    grouped by path id (segments in index order, each segment's poses consecutive)."""
    from .concatenate import assign_masks  # concatenate imports Prediction from here

    k, lam, _ = prediction.segments.shape
    seg_ids, _ = assign_masks(prediction.mask_logits, prediction.confidence_logits, threshold)
    order = np.argsort(seg_ids, kind="stable")
    poses = prediction.segments[order].reshape(k * lam, 6)
    positions_mm, approach = prediction.normalization.poses_to_mm(poses)
    return Paths(positions_mm, approach, np.repeat(seg_ids[order], lam))
