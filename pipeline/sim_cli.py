"""`ocmg simulate` (paint coverage of one part) and `ocmg eval` (metrics of predictions on a PaintNet split)."""
from __future__ import annotations

from pathlib import Path

import click

from .simulate import PROFILES, GunConfig, SimConfig


def _table_value(value, percent: bool = False, digits: int = 2) -> str:
    if value is None:
        return "-"
    return f"{100 * value:.{digits}f} %" if percent else f"{value:.{digits}f}"


@click.command("simulate")
@click.argument("part", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.argument("paths", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--json", "json_out", type=click.Path(dir_okay=False, path_type=Path), help="Write the figures here.")
@click.option("--max-edge-mm", type=float, default=SimConfig().max_edge_mm, show_default=True,
              help="Faces are subdivided to this edge length before painting.")
@click.option("--radius-mm", type=float, default=GunConfig().radius_mm, show_default=True,
              help="Spray footprint radius at the standoff.")
@click.option("--standoff-mm", type=float, default=GunConfig().standoff_mm, show_default=True,
              help="Nozzle to deposition point.")
@click.option("--profile", type=click.Choice(PROFILES), default=GunConfig().profile, show_default=True)
@click.option("--pose-spacing-mm", type=float, default=SimConfig().pose_spacing_mm, show_default=True,
              help="Spacing the poses stand for: each is sprayed spacing / speed seconds.")
@click.option("--speed-mm-s", type=float, default=SimConfig().speed_mm_s, show_default=True)
@click.option("--target-um", type=float, default=None,
              help="Absolute coverage threshold [default: 0.3 x one coat, the film one pass at --speed-mm-s lays].")
@click.option("--floor", is_flag=True, help="The part rests on a floor at its lowest z (its bottom is not paintable).")
def simulate_cmd(part: Path, paths: Path, json_out: Path | None, max_edge_mm: float, radius_mm: float,
                 standoff_mm: float, profile: str, pose_spacing_mm: float, speed_mm_s: float,
                 target_um: float | None, floor: bool):
    """Paint PART (a mesh file) with the poses of PATHS (X;Y;Z;A;B;C;strokeId in mm and degrees, every pose held
    the same time, in any order) and print the coverage figures."""
    from rich.console import Console
    from rich.table import Table

    from .data.paintnet import read_trajectory
    from .ingest import IngestError, ingest
    from .simulate import PaintSurface, simulate_paths
    from .write import json_bytes, write_atomic

    try:
        config = SimConfig(gun=GunConfig(radius_mm=radius_mm, standoff_mm=standoff_mm, profile=profile),
                           max_edge_mm=max_edge_mm, pose_spacing_mm=pose_spacing_mm, speed_mm_s=speed_mm_s,
                           target_um=target_um, floor=floor)
        loaded = ingest(part)
        if loaded.mesh is None:
            raise click.ClickException(f"{part}: a point cloud has no faces to paint; give a mesh")
        poses = read_trajectory(paths, any_order=True)
        surface = PaintSurface(loaded.mesh, config)
        coverage = simulate_paths(surface, poses, config)
    except (IngestError, ValueError, FileNotFoundError, RuntimeError) as err:
        raise click.ClickException(str(err)) from None
    figures = coverage.figures()
    table = Table(title=f"paint on {part.name}: {poses.n_paths} paths, {len(poses.positions_mm)} poses")
    table.add_column("figure")
    table.add_column("value", justify="right")
    table.add_row("absolute coverage", _table_value(coverage.absolute_coverage, percent=True))
    table.add_row("film uniformity (within 20 % of the mean)", _table_value(coverage.uniformity, percent=True))
    table.add_row("target thickness", f"{coverage.target_um:.2f} um")
    for label, key in (("mean", "mean_um"), ("std", "std_um"), ("min", "min_um"), ("p5", "p5_um"),
                       ("p95", "p95_um")):
        table.add_row(f"thickness {label}", f"{getattr(coverage, key):.2f} um")
    table.add_row("paintable exterior", f"{figures['exterior_area_mm2'] / 1e6:.4f} m^2")
    table.add_row("uncovered", f"{figures['uncovered_area_mm2'] / 1e6:.4f} m^2 ({figures['n_uncovered_faces']} faces "
                               f"of {figures['n_faces']})")
    Console().print(table)
    if json_out is not None:
        write_atomic(json_out, json_bytes({"part": str(part), "paths": str(paths), "config": config.to_dict(),
                                           "log": list(loaded.log), **figures}))


@click.command("eval")
@click.option("--data", "data_dir", required=True, type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="A PaintNet category folder, or a folder of them.")
@click.option("--split", type=click.Choice(["train", "test"]), default="test", show_default=True)
@click.option("--pred", "pred_dir", required=True, type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="Predictions: <name>.txt per sample (or <category>/<name>.txt), stroke id = predicted path.")
@click.option("--out", "json_out", type=click.Path(dir_okay=False, path_type=Path), help="Write all metrics here.")
@click.option("--scale-mm", type=float, default=None,
              help="mm per normalized unit [default: the category's train-split scale, as ocmg train uses].")
@click.option("--no-coverage", is_flag=True, help="Skip the paint simulation (the slowest metric).")
def eval_cmd(data_dir: Path, split: str, pred_dir: Path, json_out: Path | None, scale_mm: float | None,
             no_coverage: bool):
    """Score predicted poses against a PaintNet split: PCD, PCD on positions, Acc-NoP, MAE-NoP, path AP, jerk,
    concatenation-failure rate and paint coverage relative to the GT, per category."""
    from rich.console import Console
    from rich.table import Table

    from .evaluate import EvalConfig, evaluate_dataset
    from .write import json_bytes, write_atomic

    console = Console()
    config = EvalConfig(scale_mm=scale_mm, coverage=not no_coverage)
    try:
        with console.status("evaluating") as status:
            results = evaluate_dataset(data_dir, pred_dir, split, config,
                                       progress=lambda cat, name: status.update(f"evaluating {cat}/{name}"))
    except (ValueError, FileNotFoundError, RuntimeError) as err:
        raise click.ClickException(str(err)) from None
    table = Table(title=f"{split} split of {data_dir}")
    for col in ("category", "n", "PCD", "PCD-xyz", "Acc-NoP", "MAE-NoP", "path AP", "jerk", "concat fail",
                "coverage"):
        table.add_column(col, justify="left" if col == "category" else "right")

    def mean_std(summary: dict, key: str, percent: bool = False) -> str:
        m = summary[key]
        if m["mean"] is None:
            return "-"
        if percent:
            return f"{100 * m['mean']:.2f} ± {100 * m['std']:.2f} %"
        return f"{m['mean']:.4g} ± {m['std']:.3g}"

    for cat, res in results.items():
        s = res["summary"]
        table.add_row(cat, str(len(res["samples"])), mean_std(s, "pcd"), mean_std(s, "pcd_xyz"),
                      _table_value(s["acc_nop"], percent=True), _table_value(s["mae_nop"]),
                      mean_std(s, "path_ap"), mean_std(s, "jerk"), mean_std(s, "concat_failure_rate", True),
                      mean_std(s, "coverage", True))
    console.print(table)
    if json_out is not None:
        write_atomic(json_out, json_bytes({"data": str(data_dir), "pred": str(pred_dir), "split": split,
                                           "categories": results}))
