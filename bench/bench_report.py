"""Report pages of finished `ocmg run` folders: size of each page, time to redraw it (`ocmg report`'s work, median
of --runs), and, with --browser, the time headless Chromium takes to open it and draw every plot.

Run: python bench/bench_report.py RUN_DIR... [--runs 3] [--browser]
"""
from __future__ import annotations

import argparse
import json
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from ocmg.report import ReportData, part_report, write_index
from ocmg.report.browser import headless_chromium, wait_plotted


def browser_seconds(page: Path) -> float:
    """Seconds from navigation until every plot of the page is drawn, in headless Chromium (SwiftShader WebGL)."""
    profile = tempfile.mkdtemp(prefix="ocmg-bench-")
    browser = headless_chromium(profile)
    try:
        start = time.perf_counter()
        browser.get(page.as_uri())
        if wait_plotted(browser) != "yes":
            raise RuntimeError(f"{page}: the plots were not drawn")
        return time.perf_counter() - start
    finally:
        browser.quit()
        shutil.rmtree(profile, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs_dirs", nargs="+", type=Path)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--browser", action="store_true")
    args = ap.parse_args()
    print("machine: 2 CPU cores, no GPU (shared with other jobs); times are medians")
    print(f"{'part':36s} {'faces sim':>9s} {'faces shown':>11s} {'samples':>7s} {'page MB':>7s} {'npz MB':>6s} "
          f"{'draw s':>6s}" + (f" {'browser s':>9s}" if args.browser else ""))
    for run_dir in args.runs_dirs:
        for folder in sorted(p for p in run_dir.iterdir() if (p / "report.npz").is_file()):
            summary = json.loads((folder / "summary.json").read_text())
            blob = (folder / "report.npz").read_bytes()
            times = []
            for _ in range(args.runs):
                start = time.perf_counter()
                html = part_report(summary, ReportData.from_bytes(blob))
                times.append(time.perf_counter() - start)
            data = ReportData.from_bytes(blob)
            sim_faces = (summary.get("coverage_figures") or {}).get("n_faces", 0)
            line = (f"{folder.name[:36]:36s} {sim_faces:9d} {len(data.mesh_faces):11d} {len(data.time_s):7d} "
                    f"{len(html.encode()) / 1e6:7.2f} {len(blob) / 1e6:6.2f} {statistics.median(times):6.2f}")
            if args.browser:
                line += f" {browser_seconds(folder / 'report.html'):9.1f}"
            print(line)
        start = time.perf_counter()
        write_index(run_dir)
        print(f"index of {run_dir}: {time.perf_counter() - start:.2f} s, "
              f"{(run_dir / 'index.html').stat().st_size / 1e3:.0f} kB")


if __name__ == "__main__":
    main()
