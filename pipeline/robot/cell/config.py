"""The painting cell as one value: robot, where the part sits, the spray gun, motion settings and how the part is
presented to the robot. The cell owns the gun, the paint speed and the floor rule; the simulator gets them from it
(`CellConfig.sim_config`).

Frames: everything is in the robot base frame (mm, z up). The part frame is the part file's own frame. Each
presentation p gives one rigid transform part -> base (`part_to_base`). The tool frame at the TCP has its z axis
along the spray direction (nozzle -> surface), which is the `approach` vector of ocmg.paths.Paths.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from ...simulate import SimConfig
from ..model import RobotModel
from ..opw import forward
from .parts import (MotionConfig, PaintConfig, Placement, PresentationConfig, ReachConfig, ToolConfig, TrackConfig,
                    pose_matrix)


@lru_cache(maxsize=32)
def _tool_frames(tool: ToolConfig) -> tuple[np.ndarray, np.ndarray]:
    """Flange -> nozzle and flange -> TCP of a tool, computed once (every IK and FK call asks for them)."""
    nozzle = pose_matrix(tool.mount_position_mm, tool.mount_rotation_deg)
    tcp = nozzle @ pose_matrix((0.0, 0.0, tool.standoff_mm), (0.0, 0.0, 0.0))
    nozzle.setflags(write=False)
    tcp.setflags(write=False)
    return nozzle, tcp


@dataclass(frozen=True)
class CellConfig:
    """A robot painting cell. placement "auto": ocmg chooses a Placement per part (see robot.placement) with the
    part's lowest point height_range_mm above the floor and its nearest point distance_range_mm out from the robot
    base axis (at every turntable index; unused with a fixed turntable axis); "fixed": part_position_mm and
    part_rotation_deg (part frame -> base frame). base_height_mm: the robot base (its pedestal's top) above the
    floor. track: a linear 7th axis, or None. hanging: the part hangs (its underside is paintable); else it stands on
    the turntable or fixture."""

    robot: RobotModel
    robot_ref: str
    placement: str = "auto"
    part_position_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    part_rotation_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    height_range_mm: tuple[float, float] = (0.0, 1000.0)
    distance_range_mm: tuple[float, float] = (350.0, 1100.0)
    hanging: bool = False
    base_height_mm: float = 0.0
    track: TrackConfig | None = None
    tool: ToolConfig = ToolConfig()
    motion: MotionConfig = MotionConfig()
    paint: PaintConfig = PaintConfig()
    reach: ReachConfig = ReachConfig()
    presentation: PresentationConfig = PresentationConfig()
    source: str = field(default="<built-in>", compare=False)

    @property
    def home_deg(self) -> tuple[float, ...]:
        return self.motion.home_deg if self.motion.home_deg is not None else self.robot.home_deg

    @property
    def floor_z_mm(self) -> float:
        """Height of the floor in the robot base frame."""
        return -self.base_height_mm

    def sim_config(self, **settings) -> SimConfig:
        """The simulator's settings for this cell: its gun, paint speed (which sets the coat coverage is judged
        against), paint specification and sampling step, and the underside left out of the paintable area unless
        the part hangs (or, as far as it leans, a tilting positioner shows it). `settings`: the simulator's own
        (max_edge_mm, target_um, ...; see ocmg.simulate.SimConfig)."""
        return SimConfig(gun=self.tool.gun, speed_mm_s=self.motion.paint_speed_mm_s, floor=not self.hanging,
                         floor_tilt_deg=self.presentation.max_tilt_deg,
                         pose_spacing_mm=self.motion.grid_mm, film_um=self.paint.target_um,
                         film_tolerance=self.paint.tolerance, **settings)

    def flange_to_nozzle(self) -> np.ndarray:
        """(4, 4) nozzle frame in the flange frame (read-only)."""
        return _tool_frames(self.tool)[0]

    def flange_to_tcp(self) -> np.ndarray:
        """(4, 4) TCP (deposition point, z = spray direction) in the flange frame (read-only)."""
        return _tool_frames(self.tool)[1]

    def tcp_poses(self, joints_deg: np.ndarray, track_mm=None) -> np.ndarray:
        """(n, 6) joints [and (n,) track positions] -> (n, 4, 4) TCP poses in the cell frame (the base frame at
        track position 0)."""
        T = forward(self.robot, np.radians(np.atleast_2d(joints_deg))) @ self.flange_to_tcp()
        return self._shift(T, track_mm)

    def nozzle_positions(self, joints_deg: np.ndarray, track_mm=None) -> np.ndarray:
        """(n, 6) joints [and (n,) track positions] -> (n, 3) nozzle positions in the cell frame."""
        T = forward(self.robot, np.radians(np.atleast_2d(joints_deg))) @ self.flange_to_nozzle()
        return self._shift(T, track_mm)[:, :3, 3]

    def _shift(self, T: np.ndarray, track_mm) -> np.ndarray:
        if track_mm is None or self.track is None:
            return T
        T = T.copy()
        T[:, :3, 3] += np.asarray(track_mm, float).reshape(-1, 1) * self.track.axis
        return T

    def auto_near_mm(self) -> float:
        """Distance from the robot's base axis of the part face nearest the robot under the default placement: where
        the wrist centre sits at 45% of the arm's reach beyond the shoulder with the gun pointing horizontally at it."""
        tool_length = float(np.linalg.norm(self.flange_to_tcp()[:3, 3]))
        return self.robot.a1 + 0.45 * self.robot.reach_mm + self.robot.c4 + tool_length

    def default_placement(self, bounds_mm: np.ndarray) -> Placement:
        """The placement before any search: centre on the turntable axis (or on the base x axis far enough out that
        every turntable angle keeps the near face at `auto_near_mm`), centre at height c1 + c2/2 above the base
        (within height_range_mm), no turn."""
        lo, hi = np.asarray(bounds_mm, float)
        ext = hi - lo
        pres = self.presentation
        if pres.kind == "turntable" and pres.axis_xy_mm is not None:
            distance = float(np.hypot(*pres.axis_xy_mm))
        else:
            half = 0.5 * math.hypot(ext[0], ext[1]) if pres.kind == "turntable" else 0.5 * ext[0]
            distance = self.auto_near_mm() + half
        height = self.robot.c1 + 0.5 * self.robot.c2 + self.base_height_mm - 0.5 * ext[2]
        return Placement(distance, float(np.clip(height, *self.heights_mm(bounds_mm))), 0.0)

    def heights_mm(self, bounds_mm: np.ndarray) -> tuple[float, float]:
        """The range of heights auto placement may give the part's lowest point: height_range_mm, raised (above its
        top if need be: a part leant into the floor makes no program) where a tilting positioner would lean the
        part into the floor (the pivot is at its lowest point: a part leant t dips up to its largest distance from
        the turntable axis x sin t below it)."""
        lo, hi = self.height_range_mm
        ext = np.asarray(bounds_mm[1], float) - np.asarray(bounds_mm[0], float)
        dip = 0.5 * math.hypot(ext[0], ext[1]) * math.sin(math.radians(self.presentation.max_tilt_deg))
        return max(lo, dip), max(hi, dip)

    def placed_part_pose(self, bounds_mm: np.ndarray, placement: Placement | None = None) -> np.ndarray:
        """(4, 4) part -> base at presentation 0, before any turntable or station transform.

        bounds_mm: (2, 3) part bounding box in its own frame. "fixed": the configured pose; "auto": `placement`
        (default: `default_placement`)."""
        if self.placement == "fixed":
            return pose_matrix(self.part_position_mm, self.part_rotation_deg)
        pl = placement if placement is not None else self.default_placement(bounds_mm)
        lo, hi = np.asarray(bounds_mm, float)
        centre = (lo + hi) / 2
        pres = self.presentation
        if pres.kind == "turntable" and pres.axis_xy_mm is not None:
            x, y = pres.axis_xy_mm
        else:
            x, y = pl.distance_mm, 0.0
        turn = pose_matrix((0.0, 0.0, 0.0), (0.0, 0.0, pl.yaw_deg))
        T = turn @ pose_matrix(-centre, (0.0, 0.0, 0.0))
        T[:3, 3] += [x, y, self.floor_z_mm + pl.height_mm + centre[2] - lo[2]]
        return T

    def part_to_base(self, bounds_mm: np.ndarray, placement: Placement | None = None) -> np.ndarray:
        """(P, 4, 4) part -> cell frame transform of each presentation (P = presentation.count)."""
        placed = self.placed_part_pose(bounds_mm, placement)
        pres = self.presentation
        if pres.kind == "fixed":
            return placed[None]
        if pres.kind == "stations":
            return np.stack([pose_matrix(s.position_mm, s.rotation_deg) @ placed for s in pres.stations])
        if pres.axis_xy_mm is not None:
            axis = np.array([*pres.axis_xy_mm, 0.0])
        else:
            axis = placed[:3, :3] @ ((np.asarray(bounds_mm[0]) + np.asarray(bounds_mm[1])) / 2) + placed[:3, 3]
            axis[2] = 0.0
        corners = trimesh.bounds.corners(np.asarray(bounds_mm, float))
        lowest = float((corners @ placed[:3, :3].T + placed[:3, 3])[:, 2].min())
        out = []
        for tilt in pres.tilts_deg:
            for lift in pres.lifts_mm:
                pivot = axis + [0.0, 0.0, lowest + lift]
                lean = _about(pivot, _tilt_axis(axis), tilt) @ pose_matrix([0.0, 0.0, lift], (0.0, 0.0, 0.0))
                for angle in pres.angles_deg:
                    spin = _about(axis, np.array([0.0, 0.0, 1.0]), angle)
                    out.append(lean @ spin @ placed)
        return np.stack(out)

    def base_to_part(self, part_to_base: np.ndarray, track_mm) -> np.ndarray:
        """(..., 4, 4) robot base -> part frame for part -> base transforms (..., 4, 4) and track positions (...)
        (broadcast): the inverse, with the base moved along the track."""
        return self.along_track(np.linalg.inv(part_to_base), track_mm)

    def along_track(self, base_to_part: np.ndarray, track_mm) -> np.ndarray:
        """(..., 4, 4) robot base -> part frame transforms of the base at track position 0, and track positions (...)
        (broadcast) -> the transforms with the base moved to those positions along the track."""
        track = np.asarray(track_mm, float)
        shape = np.broadcast_shapes(base_to_part.shape[:-2], track.shape)
        out = np.broadcast_to(base_to_part, (*shape, 4, 4)).copy()
        if self.track is not None:
            out[..., :3, 3] += (out[..., :3, :3] @ self.track.axis) * track[..., None]
        return out

    def to_dict(self) -> dict:
        d = asdict(self)
        d["robot"] = self.robot.to_dict()
        return d

    def with_robot(self, robot: RobotModel) -> "CellConfig":
        return replace(self, robot=robot, robot_ref=robot.name)


def _tilt_axis(axis_mm: np.ndarray) -> np.ndarray:
    """(3,) unit horizontal axis square to the line from the robot base to the turntable's centre axis_mm (3,),
    oriented so that a positive turn about it leans the part's top away from the robot."""
    radial = np.array([axis_mm[0], axis_mm[1], 0.0])
    radial = radial / np.linalg.norm(radial) if np.linalg.norm(radial) > 1e-9 else np.array([1.0, 0.0, 0.0])
    return np.cross([0.0, 0.0, 1.0], radial)


def _about(point_mm: np.ndarray, axis: np.ndarray, angle_deg: float) -> np.ndarray:
    """(4, 4) rotation by angle_deg about the line through point_mm (3,) along the unit axis (3,)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(math.radians(angle_deg) * np.asarray(axis, float)).as_matrix()
    T[:3, 3] = point_mm - T[:3, :3] @ point_mm
    return T


def default_cell() -> CellConfig:
    """ABB IRB 52 7/1.45, auto part placement, a 120 mm stand-off gun 150 mm off the flange angled 45 degrees, a
    turntable with four 90-degree indexes about the part's own vertical centre line. Same as
    examples/cells/default.toml."""
    from ..model import ABB_IRB52_7_145

    return CellConfig(robot=ABB_IRB52_7_145, robot_ref=ABB_IRB52_7_145.name)
