"""After-the-fact checks of a timed trajectory against the cell."""
from __future__ import annotations

import numpy as np

from ..robot.cell import CellConfig
from .trajectory import Trajectory

SPEED_TOLERANCE = 1.01     # verify(): allowed TCP overshoot of the cap on painting samples
JOINT_TOLERANCE = 1.01     # verify(): allowed joint velocity overshoot
ACCEL_TOLERANCE = 1.05     # verify(): allowed joint acceleration overshoot (finite differences of sampled data)


def verify(traj: Trajectory, cell: CellConfig) -> list[str]:
    """Check a trajectory against the cell: painting TCP speed within 1% of the commanded speed (reported speed and
    finite differences), and that within the cell's paint speed (or its [paint] max_speed_mm_s when modulated);
    joints (and the track) within limits, joint and track velocities (1%) and accelerations (5%, finite
    differences), time steps, and spray only on painting samples. Returns one line per problem; empty when all
    hold."""
    out = []
    t, q = traj.time_s, traj.joints_deg
    dt = np.diff(t)
    if len(dt) and (dt <= 0).any():
        out.append(f"time does not increase at {int((dt <= 0).sum())} samples")
    if len(dt) and dt.max() > cell.motion.sample_dt_s * (1 + 1e-9):
        out.append(f"a time step of {dt.max():.4f} s exceeds sample_dt_s {cell.motion.sample_dt_s}")
    if (traj.spray & (traj.path_id < 0)).any():
        out.append("the gun is on outside a painting path")
    paint = traj.spray
    cap = traj.commanded_mm_s(cell.motion.paint_speed_mm_s)     # per sample: modulated, held, or the cell's
    over = traj.speed_mm_s[paint] / cap[paint] if paint.any() else np.zeros(0)
    if len(over) and over.max() > SPEED_TOLERANCE:
        k = np.flatnonzero(paint)[int(np.argmax(over))]
        out.append(f"TCP speed {traj.speed_mm_s[k]:.1f} mm/s exceeds the commanded paint speed {cap[k]:g} mm/s "
                   f"by more than {100 * (SPEED_TOLERANCE - 1):.0f}%")
    top = max(cell.motion.paint_speed_mm_s, cell.paint.max_speed_mm_s if cell.paint.modulate else 0.0)
    if paint.any() and cap[paint].max() > SPEED_TOLERANCE * top:
        out.append(f"a commanded paint speed of {cap[paint].max():.1f} mm/s exceeds the cell's {top:g} mm/s")
    same = paint[1:] & paint[:-1] & (traj.path_id[1:] == traj.path_id[:-1])
    if same.any():
        fd = np.linalg.norm(np.diff(traj.positions_mm, axis=0), axis=1)[same] / dt[same]
        limit = np.maximum.reduce([cap[1:], cap[:-1], np.r_[cap[2:], 0.0], np.r_[0.0, cap[:-2]]])[same]
        if (fd > SPEED_TOLERANCE * limit).any():
            k = int(np.argmax(fd / limit))
            out.append(f"TCP moves {fd[k]:.1f} mm/s between painting samples, above the commanded paint speed "
                       f"{limit[k]:g}")
    lim = cell.robot.limits_deg
    for j in range(6):
        lo, hi = q[:, j].min(), q[:, j].max()
        if lo < lim[j, 0] - 1e-6 or hi > lim[j, 1] + 1e-6:
            out.append(f"J{j + 1} spans {lo:.2f}..{hi:.2f} deg, outside its limits {lim[j, 0]:g}..{lim[j, 1]:g}")
    if len(t) > 1:
        vel = np.diff(q, axis=0) / dt[:, None]
        vmax = np.asarray(cell.robot.velocity_deg_s)
        over = np.abs(vel).max(0) / vmax
        for j in np.flatnonzero(over > JOINT_TOLERANCE):
            out.append(f"J{j + 1} velocity reaches {over[j] * vmax[j]:.1f} deg/s, limit {vmax[j]:g}")
    if cell.track is not None and len(t) > 1:
        tr = cell.track
        if traj.track_mm.min() < tr.min_mm - 1e-6 or traj.track_mm.max() > tr.max_mm + 1e-6:
            out.append(f"track spans {traj.track_mm.min():.1f}..{traj.track_mm.max():.1f} mm, outside "
                       f"{tr.min_mm:g}..{tr.max_mm:g}")
        speed = np.abs(np.diff(traj.track_mm) / dt).max()
        if speed > JOINT_TOLERANCE * tr.velocity_mm_s:
            out.append(f"track speed reaches {speed:.1f} mm/s, limit {tr.velocity_mm_s:g}")
    if len(t) > 2:
        mid = (dt[1:] + dt[:-1]) / 2
        accel = np.diff(vel, axis=0) / mid[:, None]
        amax = np.asarray(cell.robot.acceleration_deg_s2)
        over = np.abs(accel).max(0) / amax
        for j in np.flatnonzero(over > ACCEL_TOLERANCE):
            out.append(f"J{j + 1} acceleration reaches {over[j] * amax[j]:.0f} deg/s^2, limit {amax[j]:g}")
    return out
