"""Analytic forward and inverse kinematics of OPW robots (ortho-parallel base, spherical wrist), compiled with numba.

Re-implemented from the OPW closed form (Brandstoetter, Angerer and Hofbaur; robot-cell reference section 3):
wrist centre = flange position - c4 * flange z axis; two base angles, two elbow solutions from the triangle
(c2, sqrt(a2^2 + c3^2)), and two wrist solutions (ZYZ Euler angles of the wrist rotation), 8 in all.

Solution order along the branch axis (size 8): index = 4 * base_back + 2 * elbow_down + wrist_flip, each 0 or 1.
All angles in radians, lengths in mm; joint angles come back wrapped to [-pi, pi] (callers add +-2 pi where the
joint limits allow it) and NaN where a branch cannot reach the pose. Joint limits are applied only by
solve_within_limits, the search of robot.ik.candidates, which lives here so that numba's cache recompiles it whenever
the solver changes (a cached function is not recompiled when a function it calls in another file changes).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .model import RobotModel

_ACOS_SLACK = 1e-10  # poses at full stretch round to |cos| = 1 + tiny; still reachable
# Reason codes of solve_within_limits (robot.ik.candidates).
REACHABLE, OUT_OF_REACH, WRIST_SINGULAR = 0, 1, 8   # 2 + j: joint j limit


def rot_z(a: np.ndarray) -> np.ndarray:
    """(...) angles in rad -> (..., 3, 3) rotations about z."""
    a = np.asarray(a, float)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    out[..., 0, 0] = out[..., 1, 1] = c
    out[..., 1, 0], out[..., 0, 1] = s, -s
    out[..., 2, 2] = 1.0
    return out


def forward(robot: RobotModel, joints_rad: np.ndarray) -> np.ndarray:
    """(n, 6) controller joint angles -> (n, 4, 4) flange poses in the robot base frame (mm)."""
    q = np.ascontiguousarray(np.atleast_2d(np.asarray(joints_rad, np.float64)))
    return _forward(q, robot.opw_params)


@numba.njit(cache=True, nogil=True)
def _forward(q, prm):
    a1, a2, b, c1, c2, c3, c4 = prm[0], prm[1], prm[2], prm[3], prm[4], prm[5], prm[6]
    k = math.hypot(a2, c3)
    psi3 = math.atan2(a2, c3)
    out = np.zeros((len(q), 4, 4))
    th = np.empty(6)
    arm, wrist = np.empty((3, 3)), np.empty((3, 3))
    for n in range(len(q)):
        for j in range(6):
            th[j] = q[n, j] * prm[13 + j] - prm[7 + j]
        reach_x = c2 * math.sin(th[1]) + k * math.sin(th[1] + th[2] + psi3) + a1
        reach_z = c2 * math.cos(th[1]) + k * math.cos(th[1] + th[2] + psi3)
        co1, si1 = math.cos(th[0]), math.sin(th[0])
        co23, si23 = math.cos(th[1] + th[2]), math.sin(th[1] + th[2])
        arm[0, 0], arm[0, 1], arm[0, 2] = co1 * co23, -si1, co1 * si23               # Rz(th1) Ry(th2 + th3)
        arm[1, 0], arm[1, 1], arm[1, 2] = si1 * co23, co1, si1 * si23
        arm[2, 0], arm[2, 1], arm[2, 2] = -si23, 0.0, co23
        ca, sa, cb, sb, cc, sc = (math.cos(th[3]), math.sin(th[3]), math.cos(th[4]), math.sin(th[4]),
                                  math.cos(th[5]), math.sin(th[5]))
        wrist[0, 0], wrist[0, 1], wrist[0, 2] = ca * cb * cc - sa * sc, -ca * cb * sc - sa * cc, ca * sb  # Rz Ry Rz
        wrist[1, 0], wrist[1, 1], wrist[1, 2] = sa * cb * cc + ca * sc, -sa * cb * sc + ca * cc, sa * sb
        wrist[2, 0], wrist[2, 1], wrist[2, 2] = -sb * cc, sb * sc, cb
        for r in range(3):
            for c in range(3):
                out[n, r, c] = arm[r, 0] * wrist[0, c] + arm[r, 1] * wrist[1, c] + arm[r, 2] * wrist[2, c]
        out[n, 0, 3] = reach_x * co1 - b * si1 + c4 * out[n, 0, 2]
        out[n, 1, 3] = reach_x * si1 + b * co1 + c4 * out[n, 1, 2]
        out[n, 2, 3] = reach_z + c1 + c4 * out[n, 2, 2]
        out[n, 3, 3] = 1.0
    return out


@numba.njit(cache=True, nogil=True)
def _solve_pose(T, prm, out):
    """The 8 OPW solutions of one flange pose T (4, 4) into out (8, 6), rad in [-pi, pi], NaN rows where a branch
    cannot reach; prm: RobotModel.opw_params."""
    a1, a2, b, c1, c2, c3, c4 = prm[0], prm[1], prm[2], prm[3], prm[4], prm[5], prm[6]
    k = math.hypot(a2, c3)
    psi3 = math.atan2(a2, c3)
    wc0, wc1, wc2 = T[0, 3] - c4 * T[0, 2], T[1, 3] - c4 * T[1, 2], T[2, 3] - c4 * T[2, 2]   # wrist centre
    out[:] = np.nan
    planar2 = wc0 * wc0 + wc1 * wc1 - b * b
    if planar2 < 0.0:                                             # inside the b-cylinder
        return
    planar = math.sqrt(planar2)
    for base in range(2):
        x1 = planar if base == 0 else -planar
        th1 = math.atan2(wc1, wc0) - math.atan2(b, x1)
        dx, dz = x1 - a1, wc2 - c1
        cos_phi = (dx * dx + dz * dz - c2 * c2 - k * k) / (2.0 * c2 * k)
        if abs(cos_phi) > 1.0 + _ACOS_SLACK:
            continue
        phi0 = math.acos(min(1.0, max(-1.0, cos_phi)))
        co1, si1 = math.cos(th1), math.sin(th1)
        for elbow in range(2):
            phi = phi0 if elbow == 0 else -phi0
            th2 = math.atan2(dx, dz) - math.atan2(k * math.sin(phi), c2 + k * math.cos(phi))
            # wrist rotation M = (Rz(th1) Ry(th2 + th3))^T R = Rz(th4) Ry(th5) Rz(th6): columns 2 (w) and 0 (m)
            sigma = th2 + phi - psi3
            cs, ss = math.cos(sigma), math.sin(sigma)
            vx, wy = co1 * T[0, 2] + si1 * T[1, 2], -si1 * T[0, 2] + co1 * T[1, 2]
            wx, wz = cs * vx - ss * T[2, 2], ss * vx + cs * T[2, 2]
            vx, my = co1 * T[0, 0] + si1 * T[1, 0], -si1 * T[0, 0] + co1 * T[1, 0]
            mx, mz = cs * vx - ss * T[2, 0], ss * vx + cs * T[2, 0]
            h = math.sqrt(wx * wx + wy * wy)
            cos4, sin4 = (1.0, 0.0) if h < 1e-12 else (wx / h, wy / h)
            th5 = math.atan2(h, wz)
            # th6 from the residual rotation (Rz(th4) Ry(th5))^T M, so th4 and th6 stay consistent near the
            # singularity
            th6 = math.atan2(-sin4 * mx + cos4 * my, math.cos(th5) * (cos4 * mx + sin4 * my) - math.sin(th5) * mz)
            th4 = math.atan2(sin4, cos4)
            for wrist in range(2):                                # wrist flip: th4 + pi, -th5, th6 + pi
                row = 4 * base + 2 * elbow + wrist
                flip = math.pi * wrist
                th = (th1, th2, phi - psi3, th4 + flip, -th5 if wrist else th5, th6 + flip)
                for j in range(6):
                    q = (th[j] + prm[7 + j]) * prm[13 + j]
                    out[row, j] = q - 2.0 * math.pi * np.rint(q / (2.0 * math.pi))


@numba.njit(cache=True, nogil=True)
def _inverse(T, prm):
    out = np.empty((len(T), 8, 6))
    for i in range(len(T)):
        _solve_pose(T[i], prm, out[i])
    return out


def inverse(robot: RobotModel, flange_poses: np.ndarray) -> np.ndarray:
    """(n, 4, 4) flange poses in the base frame (mm) -> (n, 8, 6) joint angles (rad), NaN where unreachable."""
    T = np.ascontiguousarray(np.asarray(flange_poses, np.float64).reshape(-1, 4, 4))
    return _inverse(T, robot.opw_params)


@numba.njit(cache=True, nogil=True)
def solve_within_limits(tcp, to_flange, prm, lim, can_turn, singular_deg, todo, joints, reason):
    """For the TCP poses tcp[todo] (n, 4, 4), each turned to the flange by every to_flange (K, 4, 4): the solutions
    within the limits lim (6, 2) deg (joints with can_turn (6,) may take the angle +- 360 that fits) and with
    |J5| >= singular_deg, into joints (n, K * 8, 6) deg (rows left as they are elsewhere), and a reason code per
    pose into reason (n,): REACHABLE, OUT_OF_REACH, 2 + j (joint j's limit, the one most often violated) or
    WRIST_SINGULAR. prm: RobotModel.opw_params. Compiled with the solver it calls, so that they change together."""
    sols = np.empty((8, 6))
    q = np.empty(6)
    flange = np.empty((4, 4))
    for i in todo:
        exists = in_limits = False
        violated = np.zeros(6, np.int64)
        for k in range(len(to_flange)):
            for a in range(3):
                for b in range(4):
                    flange[a, b] = (tcp[i, a, 0] * to_flange[k, 0, b] + tcp[i, a, 1] * to_flange[k, 1, b]
                                    + tcp[i, a, 2] * to_flange[k, 2, b] + tcp[i, a, 3] * to_flange[k, 3, b])
            _solve_pose(flange, prm, sols)
            for r in range(8):
                if np.isnan(sols[r, 0]):
                    continue
                exists = fits = True
                for j in range(6):
                    d = math.degrees(sols[r, j])
                    for turn in (0.0, 360.0, -360.0):
                        if lim[j, 0] <= d + turn <= lim[j, 1] and (turn == 0.0 or can_turn[j]):
                            q[j] = d + turn
                            break
                    else:
                        violated[j] += 1
                        fits = False
                if not fits:
                    continue
                in_limits = True
                if abs(q[4]) >= singular_deg:
                    joints[i, 8 * k + r] = q
                    reason[i] = REACHABLE
        if reason[i] != REACHABLE:
            reason[i] = (OUT_OF_REACH if not exists else 2 + np.argmax(violated) if not in_limits
                         else WRIST_SINGULAR)
