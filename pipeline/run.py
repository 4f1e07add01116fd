"""`ocmg run`: every stage, part by part, over a batch of part files, resumable and without data loss.

Each part gets its own output folder, written whole and atomically (ocmg.write.write_folder) once every stage has
succeeded; `summary.json` inside it records the hash of everything that determined it. A later run skips a part whose
hash still matches, refuses to overwrite one that differs (unless forced), and redoes parts that never finished.
`manifest.json` lists every part of the batch with its status and is rewritten after each part.
"""
from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Callable

import numpy as np

from . import __version__
from .backends import Backend, Lost, run_calls
from .concatenate import concatenate
from .concatenate.snap import snap_to_surface
from .data.paintnet import read_trajectory
from ocmg.plugins import Program
from .export import export
from .ingest import IngestError, Part, ingest, safe_name
from .motion.clearance import Clearance
from .paths import Paths
from .raster import plan_raster, planning_surface
from .reach import Reach, reach
from .repair import repair
from .modulate import paint_speeds
from .motion import Trajectory, retime, verify
from .report import part_report, report_data, write_index
from .settings import RunSettings, file_sha256
from .simplify import simplify
from .simulate import Coverage, PaintSurface, coverage_floor, simulate_program
from .simulate.cavities import cavity_account, find_cavities
from .write import json_bytes, write_atomic, write_folder


@dataclass
class PartOutcome:
    """status: done | skipped (up to date) | failed | refused (existing output differs)."""

    name: str
    source: str
    status: str
    message: str = ""
    files: list[str] = field(default_factory=list)
    config_sha256: str = ""
    summary: dict = field(default_factory=dict)
    seconds: float = 0.0


@lru_cache(maxsize=2)
def _planner(checkpoint: str):
    """One loaded planner per process and checkpoint (worker processes load it once, not once per part)."""
    from .infer import load_planner

    return load_planner(checkpoint, device="cpu")


def plan_paths(part: Part, settings: RunSettings, surface: PaintSurface | None = None) -> tuple[Paths, dict]:
    """Part -> painting paths in the part frame (mm), from the planner or from ready-made paths. The raster planner
    plans on `surface`, the part's paintable exterior."""
    if settings.planner == "raster":
        if part.mesh is None:
            raise ValueError("the raster planner needs the part's surface: give a mesh, not a point cloud")
        sim = settings.sim
        if surface is None:  # too large to simulate: planned on a coarser subdivision
            surface = planning_surface(part.mesh, sim)
        return plan_raster(surface, sim.gun, sim.floor, sim.pose_spacing_mm, settings.raster,
                           settings.cell.motion.braking_mm)
    if settings.planner == "paths":
        file = Path(settings.paths_dir) / f"{Path(part.source).stem}.txt"
        if not file.is_file():
            raise FileNotFoundError(f"no ready-made paths for {part.source}: expected {file}")
        return read_trajectory(file), {"planner": f"paths from {file}"}
    from .infer import predict_part

    prediction = predict_part(_planner(settings.model), part, settings.seed)
    info: dict = {"planner": "model"}
    if settings.snap_mm is not None and part.mesh is not None:
        snapped = snap_to_surface(prediction, part.mesh, settings.snap_mm)
        if len(snapped.prediction.segments):
            prediction = snapped.prediction
        info["snap"] = {"max_mm": settings.snap_mm, "segments_dropped": snapped.n_dropped,
                        "mean_move_mm": round(snapped.mean_move_mm, 2),
                        "applied": bool(len(snapped.prediction.segments))}  # not when every segment was dropped
    result = concatenate(prediction, settings.concat)
    return result.paths, {**info, "concatenation": result.to_dict()}


def paint_surface(part: Part, settings: RunSettings) -> tuple[PaintSurface | None, str]:
    """The part's simulated surface, built once for the raster planner, the simulation and repair; None (and why)
    for a scanned cloud, a part too large to simulate, or when nothing needs it."""
    if part.mesh is None:
        return None, "coverage not simulated: a scanned point cloud has no surface to paint"
    if not settings.simulate and settings.planner != "raster":
        return None, "coverage not simulated (--no-simulate)"
    try:
        return PaintSurface(part.mesh, settings.sim), ""
    except ValueError as err:  # too large to simulate: the program is still worth having
        return None, f"coverage not simulated: {err}"


def process_part(source: str, name: str, settings: RunSettings, config_sha256: str) -> tuple[dict, dict]:
    """Every stage for one part -> (summary, {file name: bytes}). Raises on any failure."""
    timings = {}
    clock = time.perf_counter()

    def lap(stage):
        nonlocal clock
        now = time.perf_counter()
        timings[stage] = round(now - clock, 3)
        clock = now

    part = ingest(source, settings.ingest)
    lap("ingest")
    surface, no_surface = paint_surface(part, settings)
    lap("surface")
    planned, plan_info = plan_paths(part, settings, surface)
    lap("plan")
    if planned.n_paths == 0:
        raise RuntimeError("the planner produced no paths")
    simple = simplify(planned, settings.rdp)
    lap("simplify")
    bounds = part.mesh.bounds if part.mesh is not None else np.stack([part.points_mm.min(0), part.points_mm.max(0)])
    reached = reach(simple, settings.cell, bounds, part.mesh)
    lap("reach")
    clear = Clearance(part.mesh, settings.cell, reached.part_to_base)  # its routes serve repair's programs too
    trajectory = retime(simple, reached, settings.cell, part.mesh, clear)
    problems = list(trajectory.problems) + verify(trajectory, settings.cell)
    lap("retime")
    coverage = repaired = None
    if settings.simulate and surface is None:
        problems.append(no_surface)
    elif settings.simulate:
        coverage = simulate_program(surface, trajectory, settings.sim)
        lap("simulate")
    if coverage is not None and settings.repair is not None:
        repaired = repair(surface, part.mesh, simple, reached, trajectory, tuple(problems), coverage, settings.cell,
                          bounds, settings.rdp, settings.repair, settings.raster, clear, settings.planner == "paths")
        simple, reached, trajectory, coverage = repaired.paths, repaired.reached, repaired.trajectory, repaired.coverage
        problems = list(repaired.problems)
        lap("repair")
    modulation = None
    if coverage is not None and settings.cell.paint.modulate:
        trajectory, coverage, problems, modulation = modulate(surface, simple, reached, trajectory, coverage,
                                                              problems, settings, part.mesh, clear)
        lap("modulate")
    files = export(Program(name, trajectory, settings.cell, reached.part_to_base, config_sha256), settings.exporters)
    lap("export")

    summary = {
        "part": name,
        "source": str(source),
        "units": part.units,
        "units_reason": part.units_reason,
        "ingest_log": list(part.log),
        **program_figures(planned, simple, reached, trajectory, coverage, settings),
        "problems": problems,
        "model": ({"checkpoint": Path(settings.model).name, "sha256": settings.model_sha256} if settings.model
                  else plan_info["planner"]),
        "plan": plan_info,
        "repair": None if repaired is None else repaired.log,
        "cavities": None if coverage is None else cavity_figures(surface, simple, reached, coverage, repaired),
        "modulation": modulation,
        "cell": settings.cell.source,
        "robot": settings.cell.robot.name,
        "simulation": settings.sim.to_dict(),  # the cell's gun, paint speed and floor rule, as planned and simulated
        "config_sha256": config_sha256,
        "ocmg_version": __version__,
        "seconds": timings,
    }
    try:
        data = report_data(part, simple, reached, trajectory, coverage, settings.cell)
        files["report.npz"] = data.to_bytes()
        files["report.html"] = part_report(summary, data).encode()
    except Exception as err:  # the program is worth having without its page
        problems.append(f"report not drawn: {type(err).__name__}: {err}")
    lap("report")
    files["summary.json"] = json_bytes(summary)
    return summary, files


def modulate(surface: PaintSurface, paths: Paths, reached: Reach, trajectory: Trajectory, coverage: Coverage,
             problems: list[str], settings: RunSettings, mesh, clear: Clearance):
    """The program timed again with modulated paint speeds (ocmg.modulate) and simulated; kept where it lays more
    film in spec without losing coverage below coverage_floor (of the program's and the repair target). Returns
    (trajectory, coverage, problems, the modulation's log with both programs' figures and which was kept)."""
    speeds = paint_speeds(surface, reached, trajectory, settings.cell)
    if not speeds.log["knots"]:
        return trajectory, coverage, problems, speeds.log
    timed = retime(paths, reached, settings.cell, mesh, clear, speeds.paint_speeds_mm_s)
    painted = simulate_program(surface, timed, settings.sim)
    floor = coverage_floor(coverage.absolute_coverage, settings.repair.target if settings.repair else 1.0)
    kept = painted.film.in_spec > coverage.film.in_spec and painted.absolute_coverage >= floor
    log = {**speeds.log, "kept": kept, **{name: {"film_in_spec": round(c.film.in_spec, 4),
                                                "coverage": round(c.absolute_coverage, 4),
                                                "spray_time_s": round(spray_time_s(t), 2),
                                                "cycle_time_s": round(t.duration_s, 2)}
                                         for name, c, t in (("at_paint_speed", coverage, trajectory),
                                                            ("modulated", painted, timed))}}
    if not kept:
        return trajectory, coverage, problems, log
    own = set(trajectory.problems) | set(verify(trajectory, settings.cell))
    problems = [p for p in problems if p not in own] + list(timed.problems) + verify(timed, settings.cell)
    return timed, painted, list(dict.fromkeys(problems)), log


def program_figures(planned: Paths, simple: Paths, reached: Reach, trajectory: Trajectory, coverage: Coverage | None,
                    settings: RunSettings) -> dict:
    """The summary's account of a part's program: paths, times, coverage, what the robot does not reach, placement."""
    unreachable = unreachable_runs(reached.unreachable)
    return {
        "n_paths": int(len(np.unique(trajectory.path_id[trajectory.spray]))),   # the program's: paths it paints
        "n_paths_planned": int(simple.n_paths),   # planned and repair's; those the robot paints none of are problems
        "n_poses": int(len(simple.path_ids)),
        "n_poses_before_rdp": int(len(planned.path_ids)),
        "path_length_mm": round(float(simple.lengths_mm().sum()), 1),
        "spray_time_s": round(spray_time_s(trajectory), 2),
        "cycle_time_s": round(trajectory.duration_s, 2),
        "coverage": None if coverage is None else round(coverage.absolute_coverage, 4),
        "coverage_figures": None if coverage is None else
        {k: v for k, v in coverage.figures().items() if k != "uncovered_faces"},
        "reachable": not unreachable and not reached.unreached_stretches and not trajectory.left_out,
        "unreachable_poses": len(reached.unreachable),
        "unreachable": unreachable,
        "unreached_length_mm": round(sum(length for _, _, length, _ in reached.unreached_stretches), 1),
        "unreached_stretches": [{"path": int(path), "after_index": int(i), "length_mm": length, "reason": why}
                                for path, i, length, why in reached.unreached_stretches],
        "unpainted_pieces": [{"path": int(path), "samples": int(n), "reason": "no air move clear of the part "
                              "reaches it"} for path, n in trajectory.left_out],
        "presentations_used": sorted({int(p) for p in reached.presentation if p >= 0}),
        "placement": reached.placement_dict(settings.cell),
    }


def cavity_figures(surface: PaintSurface, paths: Paths, reached: Reach, coverage: Coverage, repaired) -> list[dict]:
    """The summary's account per cavity (ocmg.simulate.cavities): painted share and why the rest is bare (a
    fraction of a second, counted with the report's stage time)."""
    starts = paths.starts
    poses = sorted(reached.unreachable)
    points = np.array([paths.positions_mm[starts[p] + i] for p, i, _ in poses]).reshape(-1, 3)
    left = repaired.log["patches_left"]["largest"] if repaired is not None else []
    return cavity_account(find_cavities(surface), surface, coverage.uncovered_faces, points,
                          [str(r) for _, _, r in poses], left)


def spray_time_s(trajectory: Trajectory) -> float:
    """Seconds the gun is on."""
    return float(np.diff(trajectory.time_s, prepend=trajectory.time_s[:1])[trajectory.spray].sum())


def unreachable_runs(unreachable) -> list[dict]:
    """Unreachable poses ((path, index, reason), ...) as runs of consecutive indices with the same reason."""
    runs: list[dict] = []
    for path, index, reason in sorted(unreachable):
        last = runs[-1] if runs else None
        if last and last["path"] == path and last["reason"] == reason and last["last_index"] == index - 1:
            last["last_index"] = int(index)
        else:
            runs.append({"path": int(path), "first_index": int(index), "last_index": int(index), "reason": reason})
    return runs


def compute_part(source: str, name: str, settings: RunSettings,
                 config_sha256: str) -> tuple[PartOutcome, dict[str, bytes]]:
    """A worker's job: every stage for one part -> (outcome, {file name: bytes}); writes nothing and never raises (a
    bad part must not stop the batch). The driver writes the folder."""
    start = time.perf_counter()
    try:
        summary, files = process_part(source, name, settings, config_sha256)
        return PartOutcome(name, source, "done", files=sorted(files), config_sha256=config_sha256,
                           summary=summary, seconds=time.perf_counter() - start), files
    except Exception as err:  # reported per part; the batch goes on
        message = str(err) if isinstance(err, IngestError) else f"{source}: {type(err).__name__}: {err}"
        return PartOutcome(name, source, "failed", message=message, config_sha256=config_sha256,
                           seconds=time.perf_counter() - start), {}


def _store(out_dir: Path, outcome: PartOutcome, files: dict[str, bytes], force: bool) -> PartOutcome:
    """The driver moves a computed part's folder into place, whole; a folder it cannot write fails that part."""
    if outcome.status != "done":
        return outcome
    try:
        write_folder(out_dir / outcome.name, files, replace=force)
    except OSError as err:
        outcome = replace(outcome, status="failed", files=[], summary={},
                          message=f"cannot write {out_dir / outcome.name}: {err.strerror or err}")
    return outcome


def _remove_stale_staging(out_dir: Path, names: list[str]) -> None:
    """What a killed run left behind: staging folders of parts and a temporary manifest (never a part folder: those
    are renamed into place whole)."""
    for name in names:
        for stale in out_dir.glob(f".{name}.*.partial"):
            shutil.rmtree(stale, ignore_errors=True)
    for stale in out_dir.glob(".manifest.json.*.tmp"):
        stale.unlink(missing_ok=True)


def assign_names(files: list[Path]) -> list[str]:
    """Safe, unique output folder names: the file stem, with _2, _3 ... for repeats."""
    seen: dict[str, int] = {}
    names = []
    for f in files:
        base = safe_name(f.stem)
        seen[base] = seen.get(base, 0) + 1
        names.append(base if seen[base] == 1 else f"{base}_{seen[base]}")
    return names


def _existing(folder: Path, config_sha256: str) -> str | None:
    """'skipped' when folder holds this very output, 'refused' when it holds something else, None when absent."""
    if not folder.exists():
        return None
    try:
        previous = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return "refused"
    return "skipped" if previous.get("config_sha256") == config_sha256 else "refused"


def run_batch(files: list[Path], out_dir: Path, settings: RunSettings, jobs: int = 1, force: bool = False,
              on_start: Callable[[int], None] | None = None,
              on_part: Callable[[PartOutcome], None] | None = None,
              backend: Backend | None = None) -> list[PartOutcome]:
    """Run every part on the backend (default: `jobs` local worker processes), calling on_part as each finishes;
    returns the outcomes in file order. Raises OSError when the output folder or the manifest cannot be written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = assign_names(files)
    outcomes: dict[int, PartOutcome] = {}
    todo = []
    for i, (f, name) in enumerate(zip(files, names)):
        if not f.is_file():
            outcomes[i] = PartOutcome(name, str(f), "failed", message=f"{f}: no such file")
            continue
        sha = settings.part_sha256(file_sha256(f))
        state = _existing(out_dir / name, sha)
        if state == "skipped":
            previous = json.loads((out_dir / name / "summary.json").read_text())
            outcomes[i] = PartOutcome(name, str(f), "skipped", "up to date", sorted(p.name for p in
                                      (out_dir / name).iterdir()), sha, previous)
        elif state == "refused" and not force:
            outcomes[i] = PartOutcome(name, str(f), "refused", f"{out_dir / name} exists with other settings or "
                                      "was not written by ocmg; use --force to replace it", config_sha256=sha)
        else:
            todo.append((i, str(f), name, sha))
    if on_start:
        on_start(len(todo))
    for i in sorted(outcomes):
        if on_part:
            on_part(outcomes[i])
    _write_manifest(out_dir, names, files, outcomes)

    def finished(i, outcome):
        outcomes[i] = outcome
        _write_manifest(out_dir, names, files, outcomes)
        if on_part:
            on_part(outcome)

    _remove_stale_staging(out_dir, [name for _, _, name, _ in todo])
    calls = [(f, name, settings, sha) for _, f, name, sha in todo]
    for k, result in run_calls(backend or Backend(jobs=jobs), compute_part, calls):
        i, f, name, sha = todo[k]
        if isinstance(result, Lost):
            finished(i, PartOutcome(name, f, "failed", message=f"{f}: not computed: {result.message}",
                                    config_sha256=sha))
        else:
            finished(i, _store(out_dir, *result, force))
    write_index(out_dir)
    return [outcomes[i] for i in range(len(files))]


def _write_manifest(out_dir: Path, names, files, outcomes: dict[int, PartOutcome]) -> None:
    parts = []
    for i, (f, name) in enumerate(zip(files, names)):
        o = outcomes.get(i)
        parts.append({"part": name, "source": str(f), "status": o.status if o else "pending",
                      "message": o.message if o else "", "folder": name,
                      "files": o.files if o else [], "config_sha256": o.config_sha256 if o else ""})
    write_atomic(out_dir / "manifest.json", json_bytes({"ocmg_version": __version__, "parts": parts}))
