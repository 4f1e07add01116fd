"""Analytic forward and inverse kinematics of OPW robots (ortho-parallel base, spherical wrist), vectorised in numpy.

Re-implemented from the OPW closed form (Brandstoetter, Angerer and Hofbaur; robot-cell reference section 3):
wrist centre = flange position - c4 * flange z axis; two base angles, two elbow solutions from the triangle
(c2, sqrt(a2^2 + c3^2)), and two wrist solutions (ZYZ Euler angles of the wrist rotation), 8 in all.

Solution order along the branch axis (size 8): index = 4 * base_back + 2 * elbow_down + wrist_flip, each 0 or 1.
All angles in radians, lengths in mm; joint angles come back wrapped to [-pi, pi] (callers add +-2 pi where the
joint limits allow it) and NaN where a branch cannot reach the pose. No joint limits are applied here.
"""
from __future__ import annotations

import math

import numpy as np

from .model import RobotModel

_ACOS_SLACK = 1e-10  # poses at full stretch round to |cos| = 1 + tiny; still reachable


def _rotation(a: np.ndarray, axis: int) -> np.ndarray:
    """(...) angles in rad -> (..., 3, 3) rotations about coordinate axis 1 (y) or 2 (z)."""
    a = np.asarray(a, float)
    c, s = np.cos(a), np.sin(a)
    i, j = (2, 0) if axis == 1 else (0, 1)            # the plane turned: z -> x about y, x -> y about z
    out = np.zeros(a.shape + (3, 3))
    out[..., axis, axis] = 1.0
    out[..., i, i] = out[..., j, j] = c
    out[..., j, i] = s
    out[..., i, j] = -s
    return out


def rot_z(a: np.ndarray) -> np.ndarray:
    """(...) angles in rad -> (..., 3, 3) rotations about z."""
    return _rotation(a, 2)


def _rot_y(a: np.ndarray) -> np.ndarray:
    return _rotation(a, 1)


def forward(robot: RobotModel, joints_rad: np.ndarray) -> np.ndarray:
    """(n, 6) controller joint angles -> (n, 4, 4) flange poses in the robot base frame (mm)."""
    q = np.atleast_2d(np.asarray(joints_rad, float))
    th = q * np.asarray(robot.sign_corrections, float) - np.asarray(robot.offsets_rad)
    k = np.hypot(robot.a2, robot.c3)
    psi3 = np.arctan2(robot.a2, robot.c3)
    reach_x = robot.c2 * np.sin(th[:, 1]) + k * np.sin(th[:, 1] + th[:, 2] + psi3) + robot.a1
    reach_z = robot.c2 * np.cos(th[:, 1]) + k * np.cos(th[:, 1] + th[:, 2] + psi3)
    c1, s1 = np.cos(th[:, 0]), np.sin(th[:, 0])
    centre = np.stack([reach_x * c1 - robot.b * s1, reach_x * s1 + robot.b * c1, reach_z + robot.c1], axis=1)
    rot = (rot_z(th[:, 0]) @ _rot_y(th[:, 1] + th[:, 2])) @ (rot_z(th[:, 3]) @ _rot_y(th[:, 4]) @ rot_z(th[:, 5]))
    out = np.zeros((len(q), 4, 4))
    out[:, :3, :3] = rot
    out[:, :3, 3] = centre + robot.c4 * rot[:, :, 2]
    out[:, 3, 3] = 1.0
    return out


def _safe_arccos(x: np.ndarray) -> np.ndarray:
    x = np.where(np.abs(x) <= 1 + _ACOS_SLACK, np.clip(x, -1.0, 1.0), np.nan)
    return np.arccos(x)


def inverse(robot: RobotModel, flange_poses: np.ndarray) -> np.ndarray:
    """(n, 4, 4) flange poses in the base frame (mm) -> (n, 8, 6) joint angles (rad), NaN where unreachable.

    float32 input is solved in float32 (about 3x faster; ~1e-5 rad, for searching), anything else in float64."""
    T = np.asarray(flange_poses)
    dtype = np.float32 if T.dtype == np.float32 else np.float64
    T = T.astype(dtype, copy=False).reshape(-1, 4, 4)
    n = len(T)
    rx, rz = T[:, :3, 0], T[:, :3, 2]
    wc = T[:, :3, 3] - robot.c4 * rz                                          # (n, 3) wrist centre
    k = math.hypot(robot.a2, robot.c3)
    psi3 = math.atan2(robot.a2, robot.c3)
    th = np.empty((n, 2, 2, 2, 6), dtype)                                     # base, elbow, wrist, joint
    with np.errstate(invalid="ignore"):
        planar = np.sqrt(wc[:, 0] ** 2 + wc[:, 1] ** 2 - robot.b ** 2)      # NaN inside the b-cylinder
        x1 = np.stack([planar, -planar], axis=1)                              # (n, 2) front, back
        th1 = np.arctan2(wc[:, 1], wc[:, 0])[:, None] - np.arctan2(robot.b, x1)
        dx, dz = x1 - robot.a1, (wc[:, 2] - robot.c1)[:, None]
        cos_phi = (dx ** 2 + dz ** 2 - robot.c2 ** 2 - k ** 2) / (2 * robot.c2 * k)
        phi = _safe_arccos(cos_phi)[:, :, None] * np.array([1.0, -1.0], dtype)  # (n, 2, 2) elbow branches
        th2 = np.arctan2(dx, dz)[:, :, None] - np.arctan2(k * np.sin(phi), robot.c2 + k * np.cos(phi))
    th1 = np.broadcast_to(th1[:, :, None], (n, 2, 2))
    # Wrist rotation M = (Rz(th1) Ry(th2 + th3))^T R = Rz(th4) Ry(th5) Rz(th6); only columns 0 and 2 are needed.
    c1, s1 = np.cos(th1), np.sin(th1)
    sigma = th2 + phi - psi3
    cs, ss = np.cos(sigma), np.sin(sigma)

    def to_arm(col):
        vx = c1 * col[:, 0, None, None] + s1 * col[:, 1, None, None]
        vy = -s1 * col[:, 0, None, None] + c1 * col[:, 1, None, None]
        vz = col[:, 2, None, None]
        return cs * vx - ss * vz, vy, ss * vx + cs * vz

    wx, wy, wz = to_arm(rz)
    mx, my, mz = to_arm(rx)
    h = np.sqrt(wx * wx + wy * wy)
    singular = h < 1e-12
    c4 = np.where(singular, 1.0, wx / np.where(singular, 1.0, h))
    s4 = np.where(singular, 0.0, wy / np.where(singular, 1.0, h))
    th5 = np.arctan2(h, wz)
    c5, s5 = np.cos(th5), np.sin(th5)
    # th6 from the residual rotation (Rz(th4) Ry(th5))^T M, so th4 and th6 stay consistent near the singularity.
    th6 = np.arctan2(-s4 * mx + c4 * my, c5 * (c4 * mx + s4 * my) - s5 * mz)
    th4 = np.arctan2(s4, c4)
    th[..., 0] = th1[..., None]
    th[..., 1] = th2[..., None]
    th[..., 2] = (phi - psi3)[..., None]
    th[..., 0, 3], th[..., 1, 3] = th4, th4 + np.pi                           # wrist flip: th4 + pi, -th5, th6 + pi
    th[..., 0, 4], th[..., 1, 4] = th5, -th5
    th[..., 0, 5], th[..., 1, 5] = th6, th6 + np.pi
    q = (th.reshape(n, 8, 6) + np.asarray(robot.offsets_rad, dtype)) * np.asarray(robot.sign_corrections, dtype)
    q[np.isnan(q).any(-1)] = np.nan                                          # a branch is all or nothing
    return q - 2 * np.pi * np.round(q / (2 * np.pi))


def inverse_about_axis(robot: RobotModel, tcp_poses: np.ndarray, flange_to_tcp: np.ndarray,
                       rolls_rad: np.ndarray, dtype=np.float64) -> np.ndarray:
    """IK for a rotation-symmetric tool: every TCP pose is tried with each roll about its own z axis.

    tcp_poses: (n, 4, 4) TCP in the base frame (z = spray direction); flange_to_tcp: (4, 4) tool transform;
    rolls_rad: (K,); dtype: float32 for a fast search (see `inverse`). Returns (n, K, 8, 6) joint angles (rad),
    NaN where unreachable.
    """
    tcp = np.asarray(tcp_poses, float).reshape(-1, 4, 4)
    rolls = np.asarray(rolls_rad, float)
    spin = np.zeros((len(rolls), 4, 4))
    spin[:, :3, :3] = rot_z(rolls)
    spin[:, 3, 3] = 1.0
    flange = tcp[:, None] @ spin[None] @ np.linalg.inv(flange_to_tcp)
    return inverse(robot, flange.reshape(-1, 4, 4).astype(dtype)).reshape(len(tcp), len(rolls), 8, 6)
