"""Film, duty and cycle of finished `ocmg run` outputs, before and after speed modulation (the same run: summary.json's
`modulation` holds the program at one paint speed beside the modulated one), with medians over the parts.

    ocmg run examples/parts --out programs/ && python bench/bench_film.py programs/
    python bench/bench_raster.py realparts --out real/ && python bench/bench_film.py real/

Every summary.json below the folders given is one row. State the machine when quoting the seconds.
"""
from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path


def _row(summary: dict) -> dict:
    mod = summary.get("modulation") or {}
    film = (summary.get("coverage_figures") or {}).get("film") or {}
    cycle = summary["cycle_time_s"] or 0.0
    one = mod.get("at_paint_speed") or {}
    seconds = summary["seconds"]
    return {"part": summary["part"], "paths": summary["n_paths"], "coverage": summary["coverage"],
            "in_spec_one_speed": one.get("film_in_spec", film.get("in_spec")), "in_spec": film.get("in_spec"),
            "duty_one_speed": one["spray_time_s"] / one["cycle_time_s"] if "spray_time_s" in one else None,
            "duty": summary["spray_time_s"] / cycle if cycle else None, "cycle_one_speed_s": one.get("cycle_time_s"),
            "cycle_s": cycle, "kept": mod.get("kept"), "seconds": sum(seconds.values()),
            "modulate_s": seconds.get("modulate", 0.0)}


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.1f} %"


def _num(x, digits=0) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folders", nargs="+", type=Path)
    args = ap.parse_args()
    rows = [_row(json.loads(f.read_text())) for d in args.folders for f in sorted(d.rglob("summary.json"))]
    if not rows:
        raise SystemExit(f"no summary.json below {', '.join(map(str, args.folders))}")
    print("| part | paths | coverage | film in spec: one speed -> modulated | duty | cycle s | kept | seconds "
          "(modulate) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['part']} | {r['paths']} | {_pct(r['coverage'])} | {_pct(r['in_spec_one_speed'])} -> "
              f"{_pct(r['in_spec'])} | {_pct(r['duty_one_speed'])} -> {_pct(r['duty'])} | "
              f"{_num(r['cycle_one_speed_s'])} -> {_num(r['cycle_s'])} | {r['kept']} | {r['seconds']:.1f} "
              f"({r['modulate_s']:.1f}) |")

    def median(key):
        values = [r[key] for r in rows if r[key] is not None]
        return statistics.median(values) if values else None
    print(f"\n{len(rows)} parts; medians: paths {_num(median('paths'))}, coverage {_pct(median('coverage'))}, film in "
          f"spec {_pct(median('in_spec_one_speed'))} -> {_pct(median('in_spec'))}, duty "
          f"{_pct(median('duty_one_speed'))} -> {_pct(median('duty'))}, cycle {_num(median('cycle_one_speed_s'))} -> "
          f"{_num(median('cycle_s'))} s, seconds {_num(median('seconds'), 1)} (modulate "
          f"{_num(median('modulate_s'), 1)}); over 150 paths: "
          f"{', '.join(r['part'] for r in rows if r['paths'] > 150) or 'none'}")


if __name__ == "__main__":
    main()
