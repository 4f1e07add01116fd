"""Training from category folders: the orchestration behind `ocmg train` (and the learning-curve bench) as one
library function. Reads the splits, resolves the preset (or the resumed run's config), preprocesses with the cache,
carves validation from train and calls `train.fit`."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

from rich.console import Console

from ..data.preprocess import dataset_scale_mm
from .config import TrainConfig, category_key, make_preset, with_epochs, with_overrides
from .dataset import carve_validation, dataset_fingerprint, preprocess_refs, split_refs
from ..infer import read_checkpoint
from .train import LAST, FitResult, fit


def default_cache_dir() -> Path:
    """~/.cache/ocmg/preprocessed (or under $XDG_CACHE_HOME): never inside a dataset."""
    root = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(root) / "ocmg" / "preprocessed"


def run_config(data_dirs: list[Path], run_dir: Path, preset: str | None = None, category: str | None = None,
               settings: tuple[str, ...] = (), resume: bool = False, epochs: int | None = None) -> TrainConfig:
    """The config a training run uses: the resumed run's own, or the preset for the category key with --epochs
    (milestones scaled) and then the settings applied."""
    if resume:
        config = TrainConfig.from_dict(read_checkpoint(Path(run_dir) / LAST)["config"])
        if preset is not None and config.preset != preset:
            raise ValueError(f"{run_dir} was trained with preset {config.preset!r}, not {preset!r}")
        if settings:
            raise ValueError(f"{run_dir}: settings cannot change when resuming (the run keeps its config)")
        return config
    if (Path(run_dir) / LAST).exists():
        raise ValueError(f"{run_dir} already holds a run; resume it (--resume) or choose another folder (--out)")
    config = make_preset(preset or "cpu", category or category_key([Path(d).name for d in data_dirs]))
    if epochs:
        config = with_epochs(config, epochs)
    return with_overrides(config, settings)


def train_folders(data_dirs: list[Path], run_dir: Path, *, preset: str | None = None, category: str | None = None,
                  settings: tuple[str, ...] = (), resume: bool = False, epochs: int | None = None,
                  encoder_weights: Path | None = None, device: str | None = None, cache_dir: Path | None = None,
                  console: Console | None = None, progress: bool = True,
                  on_preprocessed: Callable[[], None] | None = None,
                  on_epoch: Callable[[dict], None] | None = None) -> FitResult:
    """Train (or resume) a planner on the train split of the category folders; the run folder gets config.json,
    log.jsonl, last.pt and best.pt. Raises ValueError / FileNotFoundError naming the file on bad input."""
    dirs = [Path(d) for d in data_dirs]
    run_dir = Path(run_dir)
    config = run_config(dirs, run_dir, preset, category, settings, resume, epochs)
    scale_mm = float(read_checkpoint(run_dir / LAST)["scale_mm"]) if resume else dataset_scale_mm(dirs)
    refs = split_refs(dirs, "train")
    if len(refs) < 2:
        raise ValueError(f"{', '.join(map(str, dirs))}: the train split has {len(refs)} sample(s); at least 2 are "
                         f"needed")
    labels = [r.label for r in refs]
    train_labels, val_labels = carve_validation(labels, config.data.val_fraction, config.data.split_seed)
    by_label = dict(zip(labels, refs))
    cache = cache_dir or default_cache_dir()
    train_samples = preprocess_refs([by_label[x] for x in train_labels], config, scale_mm, cache)
    val_samples = preprocess_refs([by_label[x] for x in val_labels], config, scale_mm, cache)
    if on_preprocessed is not None:
        on_preprocessed()
    extra = {"data_dirs": [str(d.resolve()) for d in dirs], "train": train_labels, "validation": val_labels}
    return fit(config, train_samples, val_samples, scale_mm, dataset_fingerprint(dirs), run_dir, resume=resume,
               epochs=epochs if resume else None, encoder_weights=encoder_weights, device=device, console=console,
               progress=progress, extra=extra, on_epoch=on_epoch)
