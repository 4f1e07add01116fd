"""`ocmg run PATH... --out DIR`: the main job, with progress, a line per part and a summary table."""
from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from .backends import KINDS, Backend, BackendError
from .ingest import MM_PER_UNIT, IngestConfig, find_part_files
from .repair import RepairConfig
from .simulate import SimConfig
from .run import PartOutcome, RunSettings, file_sha256, run_batch

STATUS_STYLE = {"done": "green", "skipped": "cyan", "failed": "red", "refused": "yellow"}


def _model_file(value):
    """--model (a file, a shipped model's name, or None for the default) -> the checkpoint file."""
    from .models import resolve_model

    try:
        return resolve_model(value)
    except FileNotFoundError as err:
        raise click.UsageError(f"{err}; or plan without a model: --planner raster, or --paths DIR")


def _load_cell(path):
    """(cell, its [exporters.NAME] option tables)."""
    from .robot.cell import default_cell, read_cell_file

    return read_cell_file(path) if path else (default_cell(), {})


@click.command("run")
@click.argument("inputs", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Output folder: one sub-folder per part, plus manifest.json.")
@click.option("--model", metavar="CKPT|NAME",
              help="Planner checkpoint from `ocmg train` (best.pt) or a shipped model's name (`ocmg models`); "
                   "default: the shipped default model.")
@click.option("--paths", "paths_dir", type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="Use ready-made paths instead of a planner: <part file stem>.txt in the PaintNet format.")
@click.option("--planner", type=click.Choice(["model", "raster", "paths"]), default=None,
              help="model: --model; raster: the geometric planner (no model needed); paths: --paths "
                   "[default: paths with --paths, else the shipped model, else raster while no model ships].")
@click.option("--repair/--no-repair", default=True, show_default=True,
              help="Coverage-driven repair: paint what the first plan leaves uncovered, a few rounds at most.")
@click.option("--coverage-target", type=click.FloatRange(0.0, 1.0, min_open=True), default=0.97, show_default=True,
              help="Absolute coverage of the paintable exterior at which repair stops.")
@click.option("--cell", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="Cell config (TOML); default: the built-in cell (ABB IRB 52 and a 4-index turntable).")
@click.option("--exporter", "exporters", multiple=True, metavar="NAME[:KEY=VALUE,...]",
              help="Extra exporter with options, e.g. rapid:zone=z10,speed=v250 (repeatable; see `ocmg exporters`); "
                   "waypoints-csv and paintnet-offline are always written.")
@click.option("--units", type=click.Choice(sorted(MM_PER_UNIT)), help="Unit of the part files (default: read "
              "from the file or inferred from its size).")
@click.option("--jobs", default=1, show_default=True, type=click.IntRange(1, 64),
              help="Parts processed at once by local worker processes (--backend local).")
@click.option("--backend", default="local", show_default=True, type=click.Choice(KINDS),
              help="local: --jobs worker processes on this machine; ray: Ray tasks (pip install 'ocmg[ray]').")
@click.option("--address", metavar="ADDR", help="With --backend ray: the Ray cluster to use (auto, HOST:6379, "
              "ray://HOST:10001); without it a local Ray uses this machine's cores.")
@click.option("--seed", default=0, show_default=True, help="Seed of the point sampling and the planner.")
@click.option("--no-simulate", is_flag=True, help="Skip the paint-coverage simulation.")
@click.option("--force", is_flag=True, help="Replace part folders that exist with other settings.")
def run(inputs, out_dir, model, paths_dir, planner, repair, coverage_target, cell, exporters, units, jobs, backend, address, seed, no_simulate,
        force):
    """Plan, check, time and export spray-painting programs for part files and folders of them."""
    console = Console()
    given_planner = planner
    if planner is None:  # the shipped model when there is one, else the geometric planner, which needs none
        from .models import default_installed

        planner = "paths" if paths_dir is not None else "model" if model or default_installed() else "raster"
    if planner == "model" and paths_dir is None:
        model = _model_file(model)
    given = {"model": model, "paths": paths_dir}
    if planner == "raster" and (model or paths_dir):
        raise click.UsageError("--planner raster plans from the part alone: drop --model and --paths")
    if planner != "raster" and (given[planner] is None or given[{"model": "paths", "paths": "model"}[planner]]):
        raise click.UsageError("give a planner with --model CKPT (train one with `ocmg train`), ready-made paths "
                               "with --paths DIR, or --planner raster")
    if backend == "ray" and jobs != 1:
        raise click.UsageError("--jobs is for --backend local; Ray uses the cluster's (or this machine's) CPUs")
    try:
        executor = Backend(backend, jobs=jobs, address=address)
    except BackendError as err:
        raise click.UsageError(str(err))
    if backend == "ray":
        from .backends.ray import import_ray

        try:
            import_ray()
        except BackendError as err:
            raise click.ClickException(str(err))
    files = find_part_files(inputs)
    if not files:
        raise click.UsageError(f"no part files found in {', '.join(map(str, inputs))}")
    try:
        cell_config, exporter_tables = _load_cell(cell)
        from ocmg.plugins import load_registry

        from .export import plan_exports

        registry = load_registry()
        for failure in registry.failures:
            console.print(f"[yellow]warning[/] {escape(str(failure))}")
        export_plan = plan_exports(exporters, exporter_tables, str(cell), registry)
    except Exception as err:
        raise click.ClickException(str(err))
    settings = RunSettings(
        cell=cell_config, model=str(model) if model else None, model_sha256=file_sha256(model) if model else None,
        paths_dir=str(paths_dir) if paths_dir else None, planner=planner,
        repair=RepairConfig(target=coverage_target) if repair else None, exporters=export_plan, seed=seed,
        simulate=not no_simulate, ingest=IngestConfig(units=units),
        # The cell's gun, and the underside left out unless the part hangs (CellConfig.sim_config).
        sim=cell_config.sim_config(SimConfig()))
    what = {"model": f"model {model}", "paths": f"paths from {paths_dir}", "raster": "raster (geometric)" + (
        "" if given_planner else "; no trained model ships yet (`ocmg models`), so the geometric planner plans")}[planner]
    what += f", repair to {100 * coverage_target:g} % coverage" if repair else ", no repair"
    console.print(f"ocmg run: {len(files)} part file(s) -> {escape(str(out_dir))}\n"
                  f"  planner: {escape(what)}\n  cell: {escape(cell_config.source)} "
                  f"(robot {escape(cell_config.robot.name)}, {cell_config.presentation.count} presentation(s))\n"
                  f"  exporters: {escape(', '.join(export_plan.names))}")

    console.print(f"  workers: {escape(executor.describe())}")
    progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                        console=console, transient=True)
    task = progress.add_task("parts", total=len(files))

    def on_part(o: PartOutcome):
        progress.advance(task)
        s = o.summary
        if o.status in ("done", "skipped") and s:
            cov = "-" if s.get("coverage") is None else f"{100 * s['coverage']:.1f}%"
            detail = (f"{s['n_paths']} paths, {s['path_length_mm'] / 1000:.1f} m, cycle {s['cycle_time_s']:.0f} s, "
                      f"coverage {cov}, unreachable poses {s['unreachable_poses']}")
            if s.get("unreached_length_mm"):
                detail += f" ({s['unreached_length_mm'] / 1000:.2f} m of path not reached)"
            if s.get("unpainted_pieces"):
                detail += f", {len(s['unpainted_pieces'])} reached piece(s) left unpainted (no clear air move)"
            pl = s.get("placement") or {}
            if pl.get("mode") == "auto":
                detail += (f"; placed {pl['distance_mm']:.0f} mm out, {pl['height_mm']:.0f} mm up, "
                           f"turned {pl['yaw_deg']:.0f} deg")
            if s.get("problems"):
                detail += f"; {len(s['problems'])} problem(s) listed in summary.json"
        else:
            detail = o.message
        style = STATUS_STYLE[o.status]
        progress.console.print(f"[{style}]{o.status:8s}[/] {escape(o.name)}  {escape(detail)}"
                               + (f"  ({o.seconds:.1f} s)" if o.status == "done" else ""))

    try:
        with progress:
            outcomes = run_batch(files, out_dir, settings, force=force, on_part=on_part, backend=executor)
    except BackendError as err:
        raise click.ClickException(str(err))
    except OSError as err:  # the output folder or the manifest cannot be written: stop, keeping what is written
        raise click.ClickException(f"cannot write to {err.filename or out_dir}: {err.strerror or err}; the part "
                                   "folders already written are whole, run again to resume")

    table = Table(title="ocmg run summary")
    for col in ("part", "status", "paths", "length m", "cycle s", "coverage", "unreachable"):
        table.add_column(col)
    for o in outcomes:
        s = o.summary or {}
        cov = s.get("coverage")
        table.add_row(escape(o.name), f"[{STATUS_STYLE[o.status]}]{o.status}[/]", str(s.get("n_paths", "")),
                      f"{s['path_length_mm'] / 1000:.1f}" if s else "", f"{s['cycle_time_s']:.0f}" if s else "",
                      "" if cov is None else f"{100 * cov:.1f}%",
                      str(s["unreachable_poses"]) if s else "")
    console.print(table)
    bad = [o for o in outcomes if o.status in ("failed", "refused")]
    console.print(f"{len(outcomes) - len(bad)} of {len(outcomes)} part(s) ok; manifest: "
                  f"{escape(str(out_dir / 'manifest.json'))}; reports: {escape(str(out_dir / 'index.html'))}")
    if bad:
        raise SystemExit(1)
