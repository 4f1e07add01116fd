"""Batch throughput of `ocmg run`: parts per minute with --jobs 1, --jobs 2 and --backend ray, in one run.

Parts: `--parts` (default 20) synthetic boxes from the cuboid generator (1 m wide, 0.5-1.5 m deep and tall), each with
its expert's 6 raster paths given with `--paths`, no simulation (`--no-simulate`): every stage but the planner and the
coverage simulation (ingest, RDP, reach, retime, export, report). Each variant runs the real command line into a fresh
output folder, so the figures include start-up (imports, worker processes, a local Ray instance). The variants take
turns within each repeat, so that a change in the machine's load affects them alike; the load average is printed.

Run: python bench/bench_batch.py [--parts 20] [--repeats 1] [--variants jobs1,jobs2,ray]
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ocmg.data.paintnet import trajectory_bytes
from ocmg.data.synth.cuboids import generate_cuboids

RAY_CPU = ", without Ray's own processes"
VARIANTS = {"jobs1": ["--jobs", "1"], "jobs2": ["--jobs", "2"], "ray": ["--backend", "ray"]}


def make_parts(root: Path, count: int) -> tuple[Path, Path]:
    parts, paths = root / "parts", root / "paths"
    parts.mkdir(), paths.mkdir()
    for i in range(count):
        mesh, planned = generate_cuboids(np.random.default_rng(i))
        mesh.export(parts / f"box_{i:03d}.stl")
        (paths / f"box_{i:03d}.txt").write_bytes(trajectory_bytes(planned))
    return parts, paths


def run_once(parts: Path, paths: Path, out: Path, extra: list[str]) -> tuple[float, float]:
    """-> (wall seconds, CPU seconds of the command and the processes it waited for)."""
    cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "ocmg", "run", parts, "--paths", paths, "--out", out,
                           "--no-simulate", *extra], capture_output=True, text=True)
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"ocmg run {' '.join(extra)} failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}")
    return seconds, after.ru_utime + after.ru_stime - cpu.ru_utime - cpu.ru_stime


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--parts", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--variants", default="jobs1,jobs2,ray")
    args = parser.parse_args()
    variants = args.variants.split(",")
    seconds: dict[str, list[float]] = {v: [] for v in variants}
    cpu: dict[str, list[float]] = {v: [] for v in variants}
    with tempfile.TemporaryDirectory() as tmp:
        parts, paths = make_parts(Path(tmp), args.parts)
        load_before = os.getloadavg()
        for r in range(args.repeats):
            for v in variants:
                wall, used = run_once(parts, paths, Path(tmp) / f"out_{v}_{r}", VARIANTS[v])
                seconds[v].append(wall), cpu[v].append(used)
                print(f"  repeat {r + 1}, {v}: {wall:.1f} s wall, {used:.1f} CPU s", flush=True)
        load_after = os.getloadavg()
    print(f"ocmg run on {args.parts} box parts, --paths, --no-simulate; {os.cpu_count()} CPU cores; load average "
          f"{load_before[0]:.1f} before, {load_after[0]:.1f} after (median of {args.repeats}):")
    base = statistics.median(seconds[variants[0]])
    for v in variants:
        s = statistics.median(seconds[v])
        print(f"  {' '.join(VARIANTS[v]):16s} {s:7.1f} s  {60 * args.parts / s:6.1f} parts/min  "
              f"x{base / s:.2f} against {variants[0]}  ({statistics.median(cpu[v]):.0f} CPU s{RAY_CPU if v == 'ray' else ''})")


if __name__ == "__main__":
    main()
