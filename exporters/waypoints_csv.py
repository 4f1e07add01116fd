"""waypoints.csv: every trajectory sample, part frame, with joints and the positioner's axes (turntable angle, tilt,
lift: 0 where the cell has none); the neutral format any integrator can read."""
from __future__ import annotations

import numpy as np

from ocmg.plugins import Exporter

from .cycle import rows_text

COLUMNS = ("path_id,point_index,time_s,x_mm,y_mm,z_mm,ax,ay,az,speed_mm_s,spray,presentation,track_mm,"
           "j1_deg,j2_deg,j3_deg,j4_deg,j5_deg,j6_deg,turntable_deg,tilt_deg,lift_mm")


def point_indices(path_id: np.ndarray) -> np.ndarray:
    """(n,) index of each sample within its run of equal path_id (air moves count from 0 too)."""
    starts = np.r_[0, np.flatnonzero(np.diff(path_id)) + 1]
    run_start = np.repeat(starts, np.diff(np.r_[starts, len(path_id)]))
    return np.arange(len(path_id)) - run_start


def waypoints_csv(program, options=None) -> dict[str, bytes]:
    t = program.trajectory
    pres = program.cell.presentation
    axes = ([pres.turntable_deg(t.presentation), pres.tilt_deg(t.presentation), pres.lift_mm(t.presentation)]
            if pres.kind == "turntable" else [np.zeros(len(t.presentation))] * 3)
    table = np.column_stack([
        t.path_id, point_indices(t.path_id), t.time_s, t.positions_mm, t.approach, t.speed_mm_s,
        t.spray.astype(int), t.presentation, t.track_mm, t.joints_deg, *axes,
    ])
    fmt = ",".join(["%d", "%d", "%.6f", "%.3f", "%.3f", "%.3f", "%.6f", "%.6f", "%.6f", "%.2f", "%d", "%d", "%.3f"]
                   + ["%.4f"] * 6 + ["%.3f"] * 3)
    return {"waypoints.csv": ("\n".join([COLUMNS, *rows_text(fmt, table)]) + "\n").encode()}


exporter = Exporter("waypoints-csv", "all trajectory samples with joints (CSV)", waypoints_csv, (".csv",))
