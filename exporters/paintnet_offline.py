"""paths.txt: the painting samples in the PaintNet / EFORT offline format `X;Y;Z;A;B;C;strokeId` (mm, degrees,
'yzx' Euler angles, approach = R e_x), the one format documented as read by the EFORT tool chain. The same
serializer writes a PaintNet dataset's `trajectory.txt` (ocmg.data.paintnet reads both)."""
from __future__ import annotations

import numpy as np

from ocmg.paths import Paths, approach_to_euler_deg
from ocmg.plugins import Exporter

HEADER = ("X", "Y", "Z", "A", "B", "C", "strokeId")
UNIT_TOL = 1e-5  # the official exporter's tolerance on |R e_x - a|


def trajectory_bytes(paths: Paths) -> bytes:
    """Paths -> the bytes of a `trajectory.txt` / `paths.txt` (positions to 1 um, angles to 1e-5 degree: the
    approach survives the round trip to ~2e-7)."""
    norms = np.linalg.norm(paths.approach, axis=1)
    if len(norms) and np.abs(norms - 1.0).max() > UNIT_TOL:
        i = int(np.argmax(np.abs(norms - 1.0)))
        raise ValueError(f"approach vector {i} has norm {norms[i]:.6f}; approach vectors must be unit")
    if not (np.isfinite(paths.positions_mm).all() and np.isfinite(paths.approach).all()):
        raise ValueError("paths contain NaN or infinite values")
    angles = approach_to_euler_deg(paths.approach)
    rows = np.column_stack([np.round(paths.positions_mm, 3), np.round(angles, 5)]) + 0.0  # + 0.0: no '-0.000'
    values = [v for row, sid in zip(rows.tolist(), paths.path_ids.tolist()) for v in (*row, sid)]
    body = ("%.3f;%.3f;%.3f;%.5f;%.5f;%.5f;%d\n" * len(rows)) % tuple(values)  # one C-level format: fast
    return (";".join(HEADER) + "\n" + body).encode()


def painted_paths(trajectory) -> Paths:
    """The spray-on samples of a trajectory, one path per stroke, numbered 0.. in program order."""
    on = np.flatnonzero(trajectory.spray)
    if len(on) == 0:
        return Paths.from_list([])
    # A new stroke starts where the path changes or the gun was off in between.
    new = np.r_[True, (np.diff(on) > 1) | (np.diff(trajectory.path_id[on]) != 0)]
    return Paths(trajectory.positions_mm[on], trajectory.approach[on], np.cumsum(new) - 1)


def paintnet_offline(program, options=None) -> dict[str, bytes]:
    return {"paths.txt": trajectory_bytes(painted_paths(program.trajectory))}


exporter = Exporter("paintnet-offline", "painting samples, PaintNet/EFORT offline X;Y;Z;A;B;C;strokeId",
                    paintnet_offline, (".txt",))
