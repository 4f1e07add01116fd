"""The painting cell as data: robot, where the part sits, the spray gun, motion settings and how the part is
presented to the robot (turntable indexes or several stations). Loaded from a TOML file a user edits;
examples/cells/default.toml documents every key and equals `default_cell()`.

Frames: everything is in the robot base frame (mm, z up). The part frame is the part file's own frame. Each
presentation p gives one rigid transform part -> base (`part_to_base`). The tool frame at the TCP has its z axis
along the spray direction (nozzle -> surface), which is the `approach` vector of ocmg.paths.Paths.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..simulate import GunConfig
from .model import RobotModel, load_robot, read_toml
from .opw import forward


def pose_matrix(position_mm, rotation_deg) -> np.ndarray:
    """(4, 4) rigid transform from a position (mm) and rotation angles [rx, ry, rz] (deg): about the fixed x, then
    y, then z axis (extrinsic x-y-z, scipy's "xyz")."""
    (cx, cy, cz), (sx, sy, sz) = np.cos(np.radians(rotation_deg)), np.sin(np.radians(rotation_deg))
    T = np.eye(4)
    T[:3, :3] = (np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])         # Rz Ry Rx
                 @ np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
                 @ np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]]))
    T[:3, 3] = position_mm
    return T


@dataclass(frozen=True)
class Station:
    """One presentation of the part: a rigid transform applied in the base frame to the placed part."""

    position_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ToolConfig:
    """The spray gun and how it is mounted. The nozzle frame sits at mount_position_mm/mount_rotation_deg in the flange
    frame, its z axis the spray axis; the TCP is the paint deposition point, gun.standoff_mm ahead of the nozzle along
    that axis. `gun` (stand-off, footprint, profile, flow) is the one description of the gun: reach, motion and the
    paint simulation all read it from here."""

    mount_position_mm: tuple[float, float, float] = (0.0, 0.0, 150.0)
    # Spray axis 45 deg off the flange axis, as robot spray guns are commonly angled: facing a surface squarely then
    # does not line the spray axis up with the forearm (the wrist singularity). On synthetic PaintNet-like cuboids
    # this raised the reachable share of poses from 0.32-0.69 to 0.57-0.77 and removed all wrist unwinds.
    mount_rotation_deg: tuple[float, float, float] = (0.0, 45.0, 0.0)
    gun: GunConfig = GunConfig()
    spray_output: int = 1

    @property
    def standoff_mm(self) -> float:
        return self.gun.standoff_mm


@dataclass(frozen=True)
class TrackConfig:
    """A linear track (7th axis): the robot base slides along the horizontal unit vector axis_xy (cell frame = the
    robot base frame at track position 0) between min_mm and max_mm. While painting, the robot keeps abreast of the
    gun: the track position follows the TCP's coordinate along the axis (smoothed over follow_window_mm of path)."""

    axis_xy: tuple[float, float] = (1.0, 0.0)
    min_mm: float = -2500.0
    max_mm: float = 2500.0
    velocity_mm_s: float = 1000.0
    acceleration_mm_s2: float = 1000.0
    follow_window_mm: float = 400.0

    @property
    def axis(self) -> np.ndarray:
        """(3,) unit track direction in the cell frame."""
        a = np.array([*self.axis_xy, 0.0])
        return a / np.linalg.norm(a)

    def follow(self, positions_mm: np.ndarray, groups: np.ndarray, spacing_mm: float) -> np.ndarray:
        """(n,) track positions that keep the robot abreast of TCP positions (n, 3) (cell frame): their coordinate
        along the axis, averaged over follow_window_mm within each group (a path; samples about spacing_mm apart)
        and clipped to the track's range."""
        s = np.asarray(positions_mm, float) @ self.axis
        out = np.empty_like(s)
        half = max(0, int(round(self.follow_window_mm / spacing_mm / 2)))
        for g in np.unique(groups):
            idx = np.flatnonzero(groups == g)
            padded = np.pad(s[idx], half, mode="edge")
            out[idx] = np.convolve(padded, np.ones(2 * half + 1) / (2 * half + 1), mode="valid")
        return np.clip(out, self.min_mm, self.max_mm)


@dataclass(frozen=True)
class MotionConfig:
    """Speeds, accelerations and distances of the generated motion."""

    paint_speed_mm_s: float = 250.0
    approach_speed_mm_s: float = 500.0
    air_speed_mm_s: float = 1000.0
    cartesian_accel_mm_s2: float = 1000.0
    approach_mm: float = 100.0
    retract_mm: float = 100.0
    clearance_mm: float = 100.0
    # A path cut across presentations: the pieces overlap by this much so the paint blends.
    overlap_mm: float = 40.0
    # Each piece starts and ends with this much of the stroke's own line with the gun off, so that the gun is on
    # only at painting speed (at 1000 mm/s^2 the robot reaches 250 mm/s within 31 mm).
    run_in_mm: float = 40.0
    sample_dt_s: float = 0.04
    grid_mm: float = 10.0
    home_deg: tuple[float, ...] | None = None


@dataclass(frozen=True)
class ReachConfig:
    roll_samples: int = 12
    wrist_singularity_deg: float = 3.0


@dataclass(frozen=True)
class PresentationConfig:
    """kind "turntable": angles_deg about a vertical axis at axis_xy_mm (None: through the placed part's bounding-box
    centre), at each of lifts_mm (a lifting turntable raises the part by that much; presentations run through the
    angles at the first lift, then at the next); kind "stations": one transform per station; kind "fixed": the part
    stays where it is placed."""

    kind: str = "turntable"
    angles_deg: tuple[float, ...] = (0.0, 90.0, 180.0, 270.0)
    axis_xy_mm: tuple[float, float] | None = None
    lifts_mm: tuple[float, ...] = (0.0,)
    stations: tuple[Station, ...] = ()
    index_time_s: float = 4.0

    @property
    def count(self) -> int:
        return {"turntable": len(self.angles_deg) * len(self.lifts_mm), "stations": len(self.stations),
                "fixed": 1}[self.kind]


@lru_cache(maxsize=32)
def _tool_frames(tool: ToolConfig) -> tuple[np.ndarray, np.ndarray]:
    """Flange -> nozzle and flange -> TCP of a tool, computed once (every IK and FK call asks for them)."""
    nozzle = pose_matrix(tool.mount_position_mm, tool.mount_rotation_deg)
    tcp = nozzle @ pose_matrix((0.0, 0.0, tool.standoff_mm), (0.0, 0.0, 0.0))
    nozzle.setflags(write=False)
    tcp.setflags(write=False)
    return nozzle, tcp


@dataclass(frozen=True)
class Placement:
    """Where the part stands at presentation 0: its bounding-box centre at distance_mm from the robot base axis along
    base x (on the turntable axis when the cell names one), its lowest point height_mm above the floor, turned
    yaw_deg about the vertical through its centre."""

    distance_mm: float
    height_mm: float
    yaw_deg: float = 0.0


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

    def sim_config(self, sim):
        """The simulator settings `sim` (ocmg.simulate.SimConfig) with this cell's gun and paint speed (which set the
        coat coverage is judged against), and the underside left out of the paintable area unless the part hangs."""
        return replace(sim, gun=self.tool.gun, floor=not self.hanging, speed_mm_s=self.motion.paint_speed_mm_s)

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
        return Placement(distance, float(np.clip(height, *self.height_range_mm)), 0.0)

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
        out = []
        for lift in pres.lifts_mm:
            for angle in pres.angles_deg:
                spin = pose_matrix(axis + [0.0, 0.0, lift], (0.0, 0.0, angle)) @ pose_matrix(-axis, (0.0, 0.0, 0.0))
                out.append(spin @ placed)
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


def default_cell() -> CellConfig:
    """ABB IRB 52 7/1.45, auto part placement, a 120 mm stand-off gun 150 mm off the flange angled 45 degrees, a
    turntable with four 90-degree indexes about the part's own vertical centre line. Same as
    examples/cells/default.toml."""
    from .model import ABB_IRB52_7_145

    return CellConfig(robot=ABB_IRB52_7_145, robot_ref=ABB_IRB52_7_145.name)


# ---- TOML loading with strict validation -------------------------------------------------------------------------

def _fail(source: str, key: str, problem: str):
    raise ValueError(f"{source}: key '{key}': {problem}")


def _number(source, key, v, positive=False, nonneg=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        _fail(source, key, f"must be a number, got {v!r}")
    if positive and v <= 0:
        _fail(source, key, f"must be > 0, got {v!r}")
    if nonneg and v < 0:
        _fail(source, key, f"must be >= 0, got {v!r}")
    return float(v)


def _vector(source, key, v, n):
    if not isinstance(v, list) or len(v) != n:
        _fail(source, key, f"must be a list of {n} numbers, got {v!r}")
    return tuple(_number(source, key, x) for x in v)


def _only(source, table: dict, prefix: str, allowed: set[str]):
    for k in table:
        if k not in allowed:
            _fail(source, prefix + k, f"unknown key (allowed here: {', '.join(sorted(allowed))})")


def _table(source, data, name) -> dict:
    t = data.get(name, {})
    if not isinstance(t, dict):
        _fail(source, name, "must be a table")
    return t


def _gun(source, table: dict) -> GunConfig:
    """[tool.gun]: any GunConfig field (see ocmg.simulate.GunConfig), checked by GunConfig itself."""
    fields = GunConfig.__dataclass_fields__
    _only(source, table, "tool.gun.", set(fields))
    values = {}
    for key, v in table.items():
        if key == "profile":
            if not isinstance(v, str):
                _fail(source, "tool.gun.profile", f"must be a string, got {v!r}")
            values[key] = v
        elif key == "distance_falloff":
            if not isinstance(v, bool):
                _fail(source, "tool.gun.distance_falloff", f"must be true or false, got {v!r}")
            values[key] = v
        else:
            values[key] = _number(source, f"tool.gun.{key}", v)
    try:
        return GunConfig(**values)
    except ValueError as err:
        _fail(source, "tool.gun", str(err))


def cell_from_dict(data: dict, source: str = "<cell>", relative_to: Path | None = None) -> CellConfig:
    """Build a CellConfig from the TOML layout of examples/cells/default.toml; unknown keys or bad values raise
    ValueError naming the source and the key."""
    _only(source, data, "", {"robot", "robot_base", "track", "part", "tool", "motion", "reach", "presentation"})
    robot_ref = data.get("robot", default_cell().robot_ref)
    if not isinstance(robot_ref, str):
        _fail(source, "robot", f"must be a built-in robot name or a path to a robot .toml, got {robot_ref!r}")
    try:
        robot = load_robot(robot_ref, relative_to)
    except (ValueError, FileNotFoundError) as err:
        _fail(source, "robot", str(err))

    part = _table(source, data, "part")
    _only(source, part, "part.", {"placement", "position_mm", "rotation_deg", "height_range_mm", "distance_range_mm",
                                  "hanging"})
    placement = part.get("placement", "auto")
    if placement not in ("auto", "fixed"):
        _fail(source, "part.placement", f"must be \"auto\" or \"fixed\", got {placement!r}")
    if placement == "auto" and ("position_mm" in part or "rotation_deg" in part):
        _fail(source, "part.position_mm" if "position_mm" in part else "part.rotation_deg",
              "only used with placement = \"fixed\"")
    if placement == "fixed" and "position_mm" not in part:
        _fail(source, "part.position_mm", "required with placement = \"fixed\"")
    kw = dict(placement=placement)
    for key in ("height_range_mm", "distance_range_mm"):        # ranges the automatic placement searches
        if key not in part:
            continue
        if placement != "auto":
            _fail(source, f"part.{key}", "only used with placement = \"auto\"")
        lo_hi = _vector(source, f"part.{key}", part[key], 2)
        if not 0 <= lo_hi[0] <= lo_hi[1]:
            _fail(source, f"part.{key}", f"must be [min, max] with 0 <= min <= max, got {list(lo_hi)}")
        kw[key] = lo_hi
    if "hanging" in part:
        if not isinstance(part["hanging"], bool):
            _fail(source, "part.hanging", f"must be true or false, got {part['hanging']!r}")
        kw["hanging"] = part["hanging"]
    base_t = _table(source, data, "robot_base")
    _only(source, base_t, "robot_base.", {"height_mm"})
    if "height_mm" in base_t:
        kw["base_height_mm"] = _number(source, "robot_base.height_mm", base_t["height_mm"], nonneg=True)
    if "track" in data:
        track_t = _table(source, data, "track")
        _only(source, track_t, "track.", set(TrackConfig.__dataclass_fields__))
        track = {}
        if "axis_xy" in track_t:
            track["axis_xy"] = _vector(source, "track.axis_xy", track_t["axis_xy"], 2)
            if math.hypot(*track["axis_xy"]) < 1e-9:
                _fail(source, "track.axis_xy", "must not be the zero vector")
        for key in ("min_mm", "max_mm"):
            if key in track_t:
                track[key] = _number(source, f"track.{key}", track_t[key])
        for key in ("velocity_mm_s", "acceleration_mm_s2", "follow_window_mm"):
            if key in track_t:
                track[key] = _number(source, f"track.{key}", track_t[key], positive=True)
        kw["track"] = TrackConfig(**track)
        if not kw["track"].min_mm <= kw["track"].max_mm:
            _fail(source, "track.min_mm", "must not exceed track.max_mm")
    if placement == "fixed":
        kw["part_position_mm"] = _vector(source, "part.position_mm", part["position_mm"], 3)
        kw["part_rotation_deg"] = _vector(source, "part.rotation_deg", part.get("rotation_deg", [0, 0, 0]), 3)

    tool_t = _table(source, data, "tool")
    if "standoff_mm" in tool_t:
        _fail(source, "tool.standoff_mm", "the stand-off belongs to the gun now: put it in [tool.gun] standoff_mm")
    _only(source, tool_t, "tool.", set(ToolConfig.__dataclass_fields__))
    tool = {}
    for key in ("mount_position_mm", "mount_rotation_deg"):
        if key in tool_t:
            tool[key] = _vector(source, f"tool.{key}", tool_t[key], 3)
    if "gun" in tool_t:
        tool["gun"] = _gun(source, _table(source, tool_t, "gun"))
    if "spray_output" in tool_t:
        v = tool_t["spray_output"]
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            _fail(source, "tool.spray_output", f"must be a non-negative integer, got {v!r}")
        tool["spray_output"] = v

    motion_t = _table(source, data, "motion")
    _only(source, motion_t, "motion.", set(MotionConfig.__dataclass_fields__))
    motion = {}
    for key in ("paint_speed_mm_s", "approach_speed_mm_s", "air_speed_mm_s", "cartesian_accel_mm_s2",
                "sample_dt_s", "grid_mm"):
        if key in motion_t:
            motion[key] = _number(source, f"motion.{key}", motion_t[key], positive=True)
    for key in ("approach_mm", "retract_mm", "clearance_mm", "overlap_mm", "run_in_mm"):
        if key in motion_t:
            motion[key] = _number(source, f"motion.{key}", motion_t[key], nonneg=True)
    if "home_deg" in motion_t:
        home = _vector(source, "motion.home_deg", motion_t["home_deg"], 6)
        lim = robot.limits_deg
        for i, h in enumerate(home):
            if not lim[i, 0] <= h <= lim[i, 1]:
                _fail(source, "motion.home_deg", f"joint {i + 1} = {h} is outside the robot's limits {lim[i]}")
        motion["home_deg"] = home

    reach_t = _table(source, data, "reach")
    _only(source, reach_t, "reach.", set(ReachConfig.__dataclass_fields__))
    reach = {}
    if "roll_samples" in reach_t:
        v = reach_t["roll_samples"]
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 72:
            _fail(source, "reach.roll_samples", f"must be an integer from 1 to 72, got {v!r}")
        reach["roll_samples"] = v
    if "wrist_singularity_deg" in reach_t:
        reach["wrist_singularity_deg"] = _number(source, "reach.wrist_singularity_deg",
                                                 reach_t["wrist_singularity_deg"], nonneg=True)

    pres_t = _table(source, data, "presentation")
    _only(source, pres_t, "presentation.", {"kind", "angles_deg", "axis_xy_mm", "lifts_mm", "stations",
                                            "index_time_s"})
    kind = pres_t.get("kind", "turntable")
    if kind not in ("turntable", "stations", "fixed"):
        _fail(source, "presentation.kind", f"must be \"turntable\", \"stations\" or \"fixed\", got {kind!r}")
    pres = dict(kind=kind)
    own = {"turntable": {"angles_deg", "axis_xy_mm", "lifts_mm"}, "stations": {"stations"}, "fixed": set()}[kind]
    for key in ("angles_deg", "axis_xy_mm", "lifts_mm", "stations"):
        if key in pres_t and key not in own:
            _fail(source, f"presentation.{key}", f"not used with kind = \"{kind}\"")
    if "angles_deg" in pres_t:
        angles = pres_t["angles_deg"]
        if not isinstance(angles, list) or not angles:
            _fail(source, "presentation.angles_deg", f"must be a non-empty list of numbers, got {angles!r}")
        pres["angles_deg"] = tuple(_number(source, "presentation.angles_deg", a) for a in angles)
    if "axis_xy_mm" in pres_t:
        pres["axis_xy_mm"] = _vector(source, "presentation.axis_xy_mm", pres_t["axis_xy_mm"], 2)
    if "lifts_mm" in pres_t:
        lifts = pres_t["lifts_mm"]
        if not isinstance(lifts, list) or not lifts:
            _fail(source, "presentation.lifts_mm", f"must be a non-empty list of numbers, got {lifts!r}")
        pres["lifts_mm"] = tuple(_number(source, "presentation.lifts_mm", h, nonneg=True) for h in lifts)
    if kind == "stations":
        stations = pres_t.get("stations")
        if not isinstance(stations, list) or not stations:
            _fail(source, "presentation.stations", "kind = \"stations\" needs at least one [[presentation.stations]]")
        parsed = []
        for i, st in enumerate(stations):
            where = f"presentation.stations[{i}]."
            if not isinstance(st, dict):
                _fail(source, where[:-1], "must be a table")
            _only(source, st, where, {"position_mm", "rotation_deg"})
            parsed.append(Station(_vector(source, where + "position_mm", st.get("position_mm", [0, 0, 0]), 3),
                                  _vector(source, where + "rotation_deg", st.get("rotation_deg", [0, 0, 0]), 3)))
        pres["stations"] = tuple(parsed)
    if "index_time_s" in pres_t:
        pres["index_time_s"] = _number(source, "presentation.index_time_s", pres_t["index_time_s"], nonneg=True)
    if "distance_range_mm" in part and "axis_xy_mm" in pres:
        _fail(source, "part.distance_range_mm", "not used with presentation.axis_xy_mm (the turntable axis fixes the "
              "part's distance from the robot)")

    return CellConfig(robot=robot, robot_ref=robot_ref, tool=ToolConfig(**tool), motion=MotionConfig(**motion),
                      reach=ReachConfig(**reach), presentation=PresentationConfig(**pres), source=source, **kw)


def read_cell_file(path: str | Path) -> tuple[CellConfig, dict]:
    """A cell TOML file -> (the cell, its `[exporters.NAME]` option tables, which belong to the export stage).
    Robot paths inside the file are relative to the file's folder."""
    path = Path(path)
    data = read_toml(path, "cell")
    tables = data.pop("exporters", {})
    if not isinstance(tables, dict):
        raise ValueError(f"{path}: key 'exporters': must be a table of [exporters.NAME] tables")
    return cell_from_dict(data, str(path), path.parent), tables


def load_cell(path: str | Path) -> CellConfig:
    """Read a cell TOML file; its exporter tables are valid there and left to `read_cell_file`'s callers."""
    return read_cell_file(path)[0]
