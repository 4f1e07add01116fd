"""Parts with insides (issue 27): six generated cabinets and bookcases through `ocmg run` (the real CLI), one part at
a time: coverage of what the cell can paint and of the whole visible surface (downward faces included), paths,
cycle, film in spec and computing seconds per part.

    .venv/bin/python bench/bench_insides.py [--cell examples/cells/default.toml] [--out DIR] [--only NAME]

The shapes cover the issue's range: 2-6 compartments, 250-400 mm deep, openings 150-400 mm, backs closed
(cabinets) and open (bookcases), the deepest 400 mm with 200 mm openings.

Baseline, default cell (turntable only), 2-core Intel Xeon @ 2.60 GHz, nothing else running, 2026-12-22 (the table
in docs/real-parts.md, "parts with insides"): coverage 97.6 / 81.6 / 98.8 / 99.4 / 99.4 / 99.9 %, of the visible
surface 83.2 / 68.3 / 89.9 / 75.2 / 87.2 / 82.9 %, 79 / 158 / 42 / 37 / 21 / 33 paths, 26-80 s per part.
Through `--cell examples/cells/tilt_rotate.toml` (the same afternoon, with repair's facing split; the example parts
running on the other core): of the visible surface 99.7 / 96.7 / 99.7 / 99.4 / 99.4 / 99.8 % (= coverage: the cell
can paint all of it), 130 / 193 / 55 / 78 / 25 / 56 paths, 28-150 s per part. 2026-12-24, 2-core AMD EPYC, the
tests on the other core: 98.7 / 95.2 / 99.9 / 99.0 / 99.7 / 99.8 %, 110 / 162 / 46 / 54 / 25 / 56 painted paths,
78-283 s per part. 2026-12-25, the same machine alone, repair pruning its program: 98.6 / 95.1 / 99.9 / 99.0 /
99.7 / 99.8 %, 68 / 105 / 35 / 36 / 25 / 36 paths, 35-129 s per part (the first includes compiling the kinematics);
with the body's crossings as embree segment queries (ocmg.rays), the same programs in 26-84 s per part.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ocmg.data.synth.shelves import even_columns, shelf_mesh

BOARD_MM = 18.0
# name: (W, D, H) mm, columns, rows, back board
SHAPES = {
    "cabinet_2x3": ((800.0, 380.0, 1000.0), 2, 3, True),      # the example cabinet
    "cabinet_3x2_deep": ((672.0, 400.0, 554.0), 3, 2, True),  # 200 mm openings, 400 mm deep
    "cabinet_3x1": ((1000.0, 350.0, 500.0), 3, 1, True),
    "bookcase_1x4": ((900.0, 300.0, 1200.0), 1, 4, False),
    "bookcase_2x2": ((700.0, 250.0, 700.0), 2, 2, False),
    "bookcase_1x3_deep": ((400.0, 400.0, 900.0), 1, 3, False),
}


def write_parts(folder: Path, only: str | None = None) -> list[Path]:
    """The shapes as STL files (mm) in folder."""
    files = []
    for name, (size, cols, rows, back) in SHAPES.items():
        if only and name != only:
            continue
        mesh = shelf_mesh(size, BOARD_MM, even_columns(size, BOARD_MM, cols, rows), back=back)
        path = folder / f"{name}.stl"
        mesh.export(path)
        files.append(path)
    return files


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cell", default=None, help="cell file (default: the built-in cell)")
    ap.add_argument("--out", type=Path, default=None, help="keep the programs here (default: a temporary folder)")
    ap.add_argument("--only", default=None, help="one shape by name")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="insides-"))
    out = args.out or work / "out"
    parts = write_parts(work, args.only)
    rows = []
    for part in parts:           # one part per run: the seconds are the part's own
        cmd = [sys.executable, "-m", "ocmg", "run", str(part), "--out", str(out), "--jobs", "1"]
        cmd += ["--cell", args.cell] if args.cell else []
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if done.returncode != 0:
            rows.append((part.stem, f"failed: {done.stderr.strip().splitlines()[-1:]}"))
            continue
        s = json.loads((out / part.stem / "summary.json").read_text())
        fig = s["coverage_figures"]
        rows.append((part.stem, s["coverage"], fig["visible_surface"]["coverage"], s["n_paths"],
                     s["cycle_time_s"], fig["film"]["in_spec"], wall))
    print(f"{'part':20s} {'coverage':>9s} {'visible':>8s} {'paths':>6s} {'cycle s':>8s} {'in spec':>8s} "
          f"{'wall s':>7s}")
    for r in rows:
        if len(r) == 2:
            print(f"{r[0]:20s} {r[1]}")
            continue
        name, cov, vis, n, cycle, spec, wall = r
        print(f"{name:20s} {100 * cov:8.1f}% {100 * vis:7.1f}% {n:6d} {cycle:8.0f} {100 * spec:7.1f}% {wall:7.1f}")
    ok = [r for r in rows if len(r) > 2]
    if ok:
        print(f"medians: coverage {100 * statistics.median(r[1] for r in ok):.1f} %, visible "
              f"{100 * statistics.median(r[2] for r in ok):.1f} %, paths {statistics.median(r[3] for r in ok):.0f}, "
              f"wall {statistics.median(r[6] for r in ok):.0f} s per part")


if __name__ == "__main__":
    main()
