"""A third-party ocmg exporter: the job as JSON lines, one object per trajectory sample.

Each line: {"t": seconds, "path": id or -1, "xyz_mm": [x, y, z] (part frame), "dir": [ax, ay, az] (spray
direction), "spray": bool, "presentation": index, "joints_deg": [j1..j6]}. Options: `digits` (decimals of the
numbers) and `painting_only` (drop air moves). It only builds bytes: ocmg sanitises nothing for it but checks the
file name and writes the file atomically into the part's folder.
"""
from __future__ import annotations

import json

from ocmg.plugins import Exporter, Option, parse_bool


def _digits(value) -> int:
    v = int(value)
    if not 0 <= v <= 9:
        raise ValueError(f"digits is 0..9, got {value!r}")
    return v


def export_jsonl(program, options) -> dict[str, bytes]:
    t, d = program.trajectory, options["digits"]
    keep = t.spray if options["painting_only"] else slice(None)
    rows = zip(t.time_s[keep], t.path_id[keep], t.positions_mm[keep].round(d), t.approach[keep].round(6),
               t.spray[keep], t.presentation[keep], t.joints_deg[keep].round(d))
    lines = [json.dumps({"t": round(float(time), 4), "path": int(path), "xyz_mm": xyz.tolist(), "dir": a.tolist(),
                         "spray": bool(on), "presentation": int(p), "joints_deg": q.tolist()})
             for time, path, xyz, a, on, p, q in rows]
    return {f"{program.part_name}.jsonl": ("\n".join(lines) + "\n").encode()}


exporter = Exporter("jsonl", "every motion sample as JSON lines (example plugin)", export_jsonl, (".jsonl",),
                    (Option("digits", 3, "decimals of positions and joints", _digits),
                     Option("painting_only", False, "only the samples with the gun on", parse_bool)))
