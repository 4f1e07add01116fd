"""`ocmg run PATH... --out DIR`: the main job, with progress, a line per part and a summary table. The settings
are built by ocmg.settings.run_settings; this module parses, calls and prints."""
from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from ..backends import KINDS, Backend, BackendError
from ..ingest import MM_PER_UNIT, find_part_files
from ..repair import RepairConfig
from ..run import PartOutcome, run_batch
from ..settings import PLANNERS, RunSettings, run_settings

STATUS_STYLE = {"done": "green", "skipped": "cyan", "failed": "red", "refused": "yellow"}


def _load_cell(path):
    """(cell, its [exporters.NAME] option tables)."""
    from ..robot.cell import default_cell, read_cell_file

    return read_cell_file(path) if path else (default_cell(), {})


def _backend(backend: str, jobs: int, address: str | None) -> Backend:
    if backend == "ray" and jobs != 1:
        raise click.UsageError("--jobs is for --backend local; Ray uses the cluster's (or this machine's) CPUs")
    try:
        executor = Backend(backend, jobs=jobs, address=address)
    except BackendError as err:
        raise click.UsageError(str(err))
    if backend == "ray":
        from ..backends.ray import import_ray

        try:
            import_ray()
        except BackendError as err:
            raise click.ClickException(str(err))
    return executor


def _settings(console: Console, cell, exporters, **options) -> RunSettings:
    """The cell file and the exporters (printing plugin warnings), then the run's settings (ocmg.settings)."""
    try:
        cell_config, exporter_tables = _load_cell(cell)
        from ocmg.plugins import load_registry

        from ..export import plan_exports

        registry = load_registry()
        for failure in registry.failures:
            console.print(f"[yellow]warning[/] {escape(str(failure))}")
        export_plan = plan_exports(exporters, exporter_tables, str(cell), registry)
        export_plan.check_robot(cell_config.robot)
    except Exception as err:
        raise click.ClickException(str(err))
    try:
        return run_settings(cell_config, exporters=export_plan, **options)
    except (ValueError, FileNotFoundError) as err:
        raise click.UsageError(str(err))


def _header(console: Console, settings: RunSettings, files, out_dir, planner_given: bool, executor: Backend):
    planner = settings.planner
    what = {"model": f"model {settings.model}", "paths": f"paths from {settings.paths_dir}",
            "raster": "raster (geometric)" + ("" if planner_given else "; no trained model ships yet (`ocmg models`), "
                                              "so the geometric planner plans")}[planner]
    what += f", repair to {100 * settings.repair.target:g} % coverage" if settings.repair else ", no repair"
    cell = settings.cell
    console.print(f"ocmg run: {len(files)} part file(s) -> {escape(str(out_dir))}\n"
                  f"  planner: {escape(what)}\n  cell: {escape(cell.source)} "
                  f"(robot {escape(cell.robot.name)}, {cell.presentation.count} presentation(s))\n"
                  f"  exporters: {escape(', '.join(settings.exporters.names))}")
    console.print(f"  workers: {escape(executor.describe())}")


def _part_line(o: PartOutcome) -> str:
    """One part's line: its figures when done or up to date, else why not."""
    s = o.summary
    if not (o.status in ("done", "skipped") and s):
        detail = o.message
    else:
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
        visible = (s.get("coverage_figures") or {}).get("visible_surface") or {}
        if visible.get("cannot_paint_share", 0) >= 0.01:
            detail += (f"; {100 * visible['cannot_paint_share']:.0f} % of the visible surface is outside what the "
                       f"cell can paint: {visible['cannot_paint_why']}")
        if s.get("problems"):
            detail += f"; {len(s['problems'])} problem(s) listed in summary.json"
    style = STATUS_STYLE[o.status]
    return (f"[{style}]{o.status:8s}[/] {escape(o.name)}  {escape(detail)}"
            + (f"  ({o.seconds:.1f} s)" if o.status == "done" else ""))


def _summary(console: Console, outcomes: list[PartOutcome], out_dir: Path) -> None:
    table = Table(title="ocmg run summary")
    for col in ("part", "status", "paths", "length m", "cycle s", "coverage", "film in spec", "unreachable"):
        table.add_column(col)
    for o in outcomes:
        s = o.summary or {}
        cov = s.get("coverage")
        spec = ((s.get("coverage_figures") or {}).get("film") or {}).get("in_spec")
        table.add_row(escape(o.name), f"[{STATUS_STYLE[o.status]}]{o.status}[/]", str(s.get("n_paths", "")),
                      f"{s['path_length_mm'] / 1000:.1f}" if s else "", f"{s['cycle_time_s']:.0f}" if s else "",
                      "" if cov is None else f"{100 * cov:.1f}%", "" if spec is None else f"{100 * spec:.1f}%",
                      str(s["unreachable_poses"]) if s else "")
    console.print(table)
    bad = [o for o in outcomes if o.status in ("failed", "refused")]
    console.print(f"{len(outcomes) - len(bad)} of {len(outcomes)} part(s) ok; manifest: "
                  f"{escape(str(out_dir / 'manifest.json'))}; reports: {escape(str(out_dir / 'index.html'))}")
    if bad:
        raise SystemExit(1)


@click.command("run")
@click.argument("inputs", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Output folder: one sub-folder per part, plus manifest.json.")
@click.option("--model", metavar="CKPT|NAME",
              help="Planner checkpoint from `ocmg train` (best.pt) or a shipped model's name (`ocmg models`); "
                   "default: the shipped default model.")
@click.option("--paths", "paths_dir", type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="Use ready-made paths instead of a planner: <part file stem>.txt in the PaintNet format.")
@click.option("--planner", type=click.Choice(PLANNERS), default=None,
              help="model: --model; raster: the geometric planner (no model needed); paths: --paths "
                   "[default: paths with --paths, else the shipped model, else raster while no model ships].")
@click.option("--repair/--no-repair", default=True, show_default=True,
              help="Coverage-driven repair: paint what the first plan leaves uncovered, a few rounds at most.")
@click.option("--coverage-target", type=click.FloatRange(0.0, 1.0, min_open=True), default=RepairConfig().target,
              show_default=True, help="Absolute coverage of the paintable exterior at which repair stops.")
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
@click.option("--snap-mm", type=click.FloatRange(0.0, min_open=True), default=None,
              help="With the model planner: move predicted poses onto the part's surface before chaining them, "
                   "dropping segments further than this (mm) from it [default: off].")
@click.option("--no-simulate", is_flag=True, help="Skip the paint-coverage simulation.")
@click.option("--force", is_flag=True, help="Replace part folders that exist with other settings.")
def run(inputs, out_dir, model, paths_dir, planner, repair, coverage_target, cell, exporters, units, jobs, backend,
        address, seed, snap_mm, no_simulate, force):
    """Plan, check, time and export spray-painting programs for part files and folders of them."""
    console = Console()
    executor = _backend(backend, jobs, address)
    files = find_part_files(inputs)
    if not files:
        raise click.UsageError(f"no part files found in {', '.join(map(str, inputs))}")
    settings = _settings(console, cell, exporters, planner=planner, model=model, paths_dir=paths_dir, repair=repair,
                         coverage_target=coverage_target, seed=seed, simulate=not no_simulate, units=units,
                         snap_mm=snap_mm)
    _header(console, settings, files, out_dir, planner is not None, executor)
    progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                        console=console, transient=True)
    task = progress.add_task("parts", total=len(files))

    def on_part(o: PartOutcome):
        progress.advance(task)
        progress.console.print(_part_line(o))

    try:
        with progress:
            outcomes = run_batch(files, out_dir, settings, force=force, on_part=on_part, backend=executor)
    except BackendError as err:
        raise click.ClickException(str(err))
    except OSError as err:  # the output folder or the manifest cannot be written: stop, keeping what is written
        raise click.ClickException(f"cannot write to {err.filename or out_dir}: {err.strerror or err}; the part "
                                   "folders already written are whole, run again to resume")
    _summary(console, outcomes, out_dir)
