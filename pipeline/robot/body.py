"""The robot's body against the part: the gun, wrist, forearm and upper arm as capsules along the kinematic chain,
tested against the part mesh with embree segment queries (ocmg.rays): a capsule touches the part when its axis or
one of four lines on its surface (at +-radius in two perpendicular directions) crosses a face. The nozzle and the
shoulder are outside the part, so a link lying wholly inside it would leave a crossing on the chain between them.
"""
from __future__ import annotations

import numpy as np

from ..rays import mesh_rays
from .model import RobotModel

# Link radii (mm): a slim painting arm of the IRB 52 class with a gun the size of an air-spray gun. The arm's real
# shells are not published; these are generous envelopes of the ROS-Industrial meshes.
LINKS = ("gun", "wrist", "forearm", "upper arm")
RADII_MM = np.array([35.0, 70.0, 90.0, 110.0])
# The body is checked at postures at most this far apart (largest joint step); a move's timing passes through the
# same postures, so that the robot does not swing between checked postures (see fill_steps).
CHECK_STEP_DEG = 2.0


def fill_steps(joints_deg: np.ndarray, track_mm: np.ndarray, max_step_deg: float = CHECK_STEP_DEG):
    """A move's postures (m, 6) deg and track positions (m,) mm with postures interpolated linearly (joints and
    track) wherever two neighbours differ by more than max_step_deg in some joint, e.g. where the wrist turns fast
    near its singularity. Returns (joints (m', 6), track (m',), at (m,) index of each given posture)."""
    q = np.asarray(joints_deg, float)
    track = np.asarray(track_mm, float)
    if len(q) < 2:
        return q, track, np.arange(len(q))
    parts = np.maximum(1, np.ceil(np.abs(np.diff(q, axis=0)).max(1) / max_step_deg - 1e-9)).astype(int)
    at = np.r_[0, np.cumsum(parts)]
    if at[-1] == len(q) - 1:
        return q, track, at
    k = np.repeat(np.arange(len(parts)), parts)                      # interval of each output posture but the last
    frac = (np.arange(len(k)) - at[k])[:, None] / parts[k, None]
    out_q = np.concatenate([q[k] + frac * (q[k + 1] - q[k]), q[-1:]])
    out_t = np.r_[track[k] + frac[:, 0] * (track[k + 1] - track[k]), track[-1]]
    return out_q, out_t, at


def link_segments(robot: RobotModel, joints_deg: np.ndarray, flange_to_nozzle: np.ndarray) -> np.ndarray:
    """(n, 6) joints -> (n, 4, 2, 3) segment end points of LINKS in the robot base frame (mm): nozzle-flange,
    flange-wrist centre, wrist centre-elbow, elbow-shoulder."""
    from .opw import forward

    q = np.radians(np.atleast_2d(np.asarray(joints_deg, float)))
    th = q * np.asarray(robot.sign_corrections, float) - np.asarray(robot.offsets_rad)
    c1, s1 = np.cos(th[:, 0]), np.sin(th[:, 0])

    def lift(x, z):  # point in the arm plane (x from the base axis, z up) -> base frame
        return np.stack([x * c1 - robot.b * s1, x * s1 + robot.b * c1, z], axis=1)

    shoulder = lift(np.full(len(q), robot.a1), np.full(len(q), robot.c1))
    elbow = lift(robot.a1 + robot.c2 * np.sin(th[:, 1]), robot.c1 + robot.c2 * np.cos(th[:, 1]))
    flange = forward(robot, q)
    wrist = flange[:, :3, 3] - robot.c4 * flange[:, :3, 2]
    nozzle = (flange @ flange_to_nozzle)[:, :3, 3]
    ends = [(nozzle, flange[:, :3, 3]), (flange[:, :3, 3], wrist), (wrist, elbow), (elbow, shoulder)]
    return np.stack([np.stack(e, axis=1) for e in ends], axis=1)


def capsule_hits(mesh, segments: np.ndarray, radii_mm: np.ndarray = RADII_MM) -> np.ndarray:
    """segments (n, L, 2, 3) in the mesh's frame -> (n, L) bool: capsule l of sample i touches the mesh."""
    n, L = segments.shape[:2]
    a, b = segments[:, :, 0].reshape(-1, 3), segments[:, :, 1].reshape(-1, 3)
    d = b - a
    length = np.linalg.norm(d, axis=1)
    use = length > 1e-6
    out = np.zeros(n * L, bool)
    if mesh is None or not use.any():
        return out.reshape(n, L)
    # A capsule whose bounding box misses the part's cannot touch it.
    r = np.tile(radii_mm, n)[:, None]
    lo, hi = np.minimum(a, b) - r, np.maximum(a, b) + r
    part_lo, part_hi = mesh.bounds
    use &= (lo <= part_hi).all(1) & (hi >= part_lo).all(1)
    if not use.any():
        return out.reshape(n, L)
    a, d, length, r = a[use], d[use] / length[use, None], length[use], r[use]
    helper = np.where(np.abs(d[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    u = np.cross(d, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(d, u)
    offsets = np.stack([np.zeros_like(u), r * u, -r * u, r * v, -r * v], axis=1)       # (m, 5, 3)
    org = (a[:, None] + offsets).reshape(-1, 3)
    hit = ~mesh_rays(mesh).clear(org, np.repeat(d, 5, axis=0), np.repeat(length, 5))
    out[np.flatnonzero(use)] = hit.reshape(-1, 5).any(1)
    return out.reshape(n, L)


def body_hits(robot: RobotModel, flange_to_nozzle: np.ndarray, mesh, joints_deg: np.ndarray,
              base_to_part: np.ndarray) -> np.ndarray:
    """(n, 6) joints, (n, 4, 4) or (4, 4) robot base -> part frame -> (n, 4) bool hits per link of LINKS."""
    seg = link_segments(robot, joints_deg, flange_to_nozzle)
    T = np.broadcast_to(base_to_part, (len(seg), 4, 4))
    n, L = seg.shape[:2]
    seg = (seg.reshape(n, 2 * L, 3) @ np.swapaxes(T[:, :3, :3], -1, -2)).reshape(seg.shape) + T[:, None, None, :3, 3]
    return capsule_hits(mesh, seg)
