"""Exporting one part to every built-in format: median seconds over repeats, for a synthetic 30-path job.

The job is built without the planner (so the figure is the exporters' alone): 30 strokes of 1 m, each home ->
air move -> approach -> stroke sampled every 10 mm (250 mm/s, 40 ms) -> retract -> home, on one presentation,
joints from the OPW IK. Run: .venv/bin/python bench/bench_export.py [--repeats 7]
"""
from __future__ import annotations

import argparse
import os
import statistics
import time
from dataclasses import replace

import numpy as np

from ocmg.export import Program, export, plan_exports
from ocmg.retime import Trajectory
from ocmg.robot.cell import PresentationConfig, default_cell
from ocmg.robot.opw import inverse


def job(n_paths: int = 30, stroke_mm: float = 1000.0, step_mm: float = 10.0) -> Program:
    cell = default_cell()
    cell = type(cell)(**{**cell.__dict__, "presentation": PresentationConfig(kind="fixed")})
    bounds = np.array([[-200.0, -600.0, -400.0], [200.0, 600.0, 400.0]])
    frame = cell.part_to_base(bounds)
    tool_inv = np.linalg.inv(cell.flange_to_tcp())
    home = np.asarray(cell.home_deg, float)
    R = np.stack([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]], axis=1)    # spray along +x
    q_rows, spray, path_id, speed = [], [], [], []
    for k in range(n_paths):
        z = -375.0 + 750.0 * k / max(1, n_paths - 1)
        line = np.linspace([-200.0, -stroke_mm / 2, z], [-200.0, stroke_mm / 2, z], int(stroke_mm / step_mm) + 1)
        approach = np.linspace(line[0] - [100.0, 0, 0], line[0], 6)[:-1]
        retract = np.linspace(line[-1], line[-1] - [100.0, 0, 0], 6)[1:]
        pts = np.concatenate([approach, line, retract])
        T = np.repeat(np.eye(4)[None], len(pts), 0)
        T[:, :3, :3], T[:, :3, 3] = R, pts
        cands = np.degrees(inverse(cell.robot, frame[0] @ T @ tool_inv))
        q = home
        stroke = []
        for c in cands:
            d = c - q
            d -= 360.0 * np.round(d / 360.0)
            q = q + d[np.nanargmin(np.where(np.isnan(d).any(1), np.inf, np.abs(d).max(1)))]
            stroke.append(q)
        air = [home + f * (stroke[0] - home) for f in np.linspace(0, 1, 25)[:-1]]
        back = [stroke[-1] + f * (home - stroke[-1]) for f in np.linspace(0, 1, 25)[1:]]
        rows = air + stroke + back
        on = np.zeros(len(rows), bool)
        on[len(air) + len(approach): len(air) + len(approach) + len(line)] = True
        q_rows += rows
        spray += list(on)
        path_id += [k if s else -1 for s in on]
        speed += [250.0 if s else 500.0 for s in on]
    joints = np.array(q_rows)
    n = len(joints)
    tcp = cell.tcp_poses(joints)
    to_part = np.linalg.inv(frame[0])
    positions = tcp[:, :3, 3] @ to_part[:3, :3].T + to_part[:3, 3]
    change = np.zeros(n, bool)
    change[0] = True
    traj = Trajectory(time_s=np.arange(n) * 0.04, path_id=np.array(path_id), positions_mm=positions,
                      approach=tcp[:, :3, 2] @ to_part[:3, :3].T, speed_mm_s=np.array(speed),
                      spray=np.array(spray), presentation=np.zeros(n, int), presentation_change=change,
                      joints_deg=joints, tcp_pose_base=tcp, problems=())
    return Program("bench_part", traj, cell, frame)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    program = job()
    names = ["rapid", "krl", "fanuc-ls", "urscript"]
    plan = plan_exports(names)
    per = {}
    for exporter, options in plan.chosen:
        times = []
        for _ in range(args.repeats):
            fresh = replace(program)        # a new Program: its shared targets are built again
            t0 = time.perf_counter()
            exporter.export(fresh, dict(options))
            times.append(time.perf_counter() - t0)
        per[exporter.name] = statistics.median(times)
    total, cpu = [], []
    for _ in range(args.repeats):
        fresh = replace(program)
        t0, c0 = time.perf_counter(), time.process_time()
        files = export(fresh, plan)
        total.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    print(f"30-path job: {len(program.trajectory.time_s)} samples, {int(program.trajectory.spray.sum())} painting; "
          f"{len(files)} files, {sum(map(len, files.values())) / 1e6:.1f} MB")
    for name, s in per.items():
        print(f"  {name:17s} {1000 * s:7.1f} ms (median of {args.repeats})")
    print(f"  all formats (plan: {', '.join(plan.names)}): {1000 * statistics.median(total):.1f} ms median "
          f"wall, {1000 * statistics.median(cpu):.1f} ms CPU, "
          f"target < 200 ms; {os.cpu_count()} CPU cores, load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
