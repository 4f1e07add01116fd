"""The parts of a painting cell's description: the gun mount, the linear track, motion and reach settings, how the
part is presented, and where it is placed. Units are in the names; the defaults here are the built-in cell's."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...simulate import GunConfig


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
    # The gun's response time from output to paint: controller programs switch the output this long before the point
    # where the paint is to start or stop (path-synchronous triggers), so the film starts where it is simulated.
    valve_delay_s: float = 0.0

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
        along the axis, averaged with triangular weights over follow_window_mm within each group (a path; samples
        about spacing_mm apart) and clipped to the track's range. The weights make the track's speed change with
        no jump in acceleration where a pass turns, which the arm would otherwise have to take up at once."""
        s = np.asarray(positions_mm, float) @ self.axis
        out = np.empty_like(s)
        half = max(0, int(round(self.follow_window_mm / spacing_mm / 4)))
        box = np.ones(2 * half + 1) / (2 * half + 1)
        kernel = np.convolve(box, box)      # triangular: the track's speed changes without a jump in acceleration
        for g in np.unique(groups):
            idx = np.flatnonzero(groups == g)
            padded = np.pad(s[idx], 2 * half, mode="edge")
            out[idx] = np.convolve(padded, kernel, mode="valid")
        return np.clip(out, self.min_mm, self.max_mm)


@dataclass(frozen=True)
class MotionConfig:
    """Speeds, accelerations and distances of the generated motion. cartesian_accel_mm_s2 holds on linear moves
    (painting, approach, retract, lifts off the part); air moves are joint moves, at the robot's joint limits."""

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
    # The cell's sampling step along paths: Cartesian interpolation, the retiming grid, the simulator's step.
    grid_mm: float = 10.0
    home_deg: tuple[float, ...] | None = None

    @property
    def braking_mm(self) -> float:
        """TCP travel to brake from paint speed to rest (31 mm at 250 mm/s and 1000 mm/s^2): the gun is off by
        then, so raster passes run this much farther past an edge before they turn."""
        return self.paint_speed_mm_s ** 2 / (2 * self.cartesian_accel_mm_s2)

    @property
    def sample_dt_s(self) -> float:
        """Longest time step of the output trajectory: one grid step at painting speed (0.04 s = 10 mm at 250 mm/s)."""
        return self.grid_mm / self.paint_speed_mm_s


@dataclass(frozen=True)
class PaintConfig:
    """The paint specification: the film one coat should lay (um; None: the mean film the cell's gun lays on a flat
    face with passes at its even pitch and the paint speed, ocmg.simulate.gun.flat_film_um) and the band around it
    that is in spec (+- tolerance of the target). without_run_in: where the part or the robot's limits leave a
    stroke's end less run-in (or run-out) than the TCP needs to reach paint speed, "spray" keeps the gun on there
    while it accelerates (a heavier film over those millimetres, listed as a problem) and "leave" switches it on
    only at paint speed (that end unpainted, listed): an unpainted corner inside a shelf is a reject, a heavier one
    is usually not. modulate: see below."""

    target_um: float | None = None
    tolerance: float = 0.2
    without_run_in: str = "spray"
    # modulate: paint speeds along each stroke chosen to bring the film into the band (ocmg.modulate), between
    # min_speed_mm_s and max_speed_mm_s (the paint speed must lie between them); False paints at the paint speed.
    modulate: bool = True
    min_speed_mm_s: float = 150.0
    max_speed_mm_s: float = 400.0


@dataclass(frozen=True)
class ReachConfig:
    """How reach samples the gun's free roll about the spray axis, and the wrist angle it keeps clear of."""

    roll_samples: int = 12
    wrist_singularity_deg: float = 3.0


@dataclass(frozen=True)
class PresentationConfig:
    """kind "turntable": angles_deg about a vertical axis at axis_xy_mm (None: through the placed part's bounding-box
    centre), at each of lifts_mm (a lifting turntable raises the part by that much) and each of tilts_deg (a
    tilt-rotate positioner: the turntable leans about a horizontal axis through its centre at the part's lowest
    point, square to the line from the robot base; a positive tilt leans the part's top away from the robot, turning
    its front and the ceilings of its compartments toward the gun). Presentations run through the angles, then the
    lifts, then the tilts. kind "stations": one transform per station; kind "fixed": the part stays where it is
    placed. index_time_s: how long a re-presentation takes (the robot parked at home). index_by (turntable): "axis",
    the turntable and the tilt are controller axes (eax_a and eax_c, E1 and E3) that the programs move with the move
    to the next presentation, no fixed wait (a lift change still waits index_time_s: the lift is not in the
    programs); "wait", the positioner indexes on its own while the program waits index_time_s."""

    kind: str = "turntable"
    angles_deg: tuple[float, ...] = (0.0, 90.0, 180.0, 270.0)
    axis_xy_mm: tuple[float, float] | None = None
    lifts_mm: tuple[float, ...] = (0.0,)
    tilts_deg: tuple[float, ...] = (0.0,)
    stations: tuple[Station, ...] = ()
    index_time_s: float = 4.0
    index_by: str = "axis"

    @property
    def count(self) -> int:
        return {"turntable": len(self.angles_deg) * len(self.lifts_mm) * len(self.tilts_deg),
                "stations": len(self.stations), "fixed": 1}[self.kind]

    @property
    def tilting(self) -> bool:
        """A turntable that leans the part (some tilt is not 0)."""
        return self.kind == "turntable" and any(t != 0.0 for t in self.tilts_deg)

    @property
    def max_tilt_deg(self) -> float:
        """The farthest the positioner leans the part from upright (0 without a tilt axis)."""
        return max(abs(t) for t in self.tilts_deg) if self.kind == "turntable" else 0.0

    def turntable_deg(self, presentation) -> np.ndarray:
        """A turntable's angle (deg) at presentation indices (array)."""
        return np.asarray(self.angles_deg, float)[np.asarray(presentation) % len(self.angles_deg)]

    def lift_mm(self, presentation) -> np.ndarray:
        """A turntable's lift (mm) at presentation indices (array)."""
        lifts = np.asarray(self.lifts_mm, float)
        return lifts[(np.asarray(presentation) // len(self.angles_deg)) % len(lifts)]

    def tilt_deg(self, presentation) -> np.ndarray:
        """A tilt-rotate positioner's tilt (deg) at presentation indices (array)."""
        return np.asarray(self.tilts_deg, float)[np.asarray(presentation) // (len(self.angles_deg) *
                                                                             len(self.lifts_mm))]

    def label(self, presentation: int) -> str:
        """What presentation p is, for people: "turntable at 90.0 deg, tilted 45.0 deg, lifted 300 mm", "station 2"."""
        p = int(presentation)
        if self.kind == "stations":
            return f"station {p + 1}"
        if self.kind == "fixed":
            return "fixed"
        text = f"turntable at {float(self.turntable_deg(p)):.1f} deg"
        if self.tilting:
            text += f", tilted {float(self.tilt_deg(p)):.1f} deg"
        if len(self.lifts_mm) > 1:
            text += f", lifted {float(self.lift_mm(p)):.0f} mm"
        return text


@dataclass(frozen=True)
class Placement:
    """Where the part stands at presentation 0: its bounding-box centre at distance_mm from the robot base axis along
    base x (on the turntable axis when the cell names one), its lowest point height_mm above the floor, turned
    yaw_deg about the vertical through its centre."""

    distance_mm: float
    height_mm: float
    yaw_deg: float = 0.0
