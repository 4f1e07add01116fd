"""The timed program of one part: the value the motion stage hands to the simulator and the exporters."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Samples whose gun orientations differ by less than this (rad) are on a linear move: the exporters program a move at
# a fixed orientation as a linear one (approach speed, or paint speed), and the plan times it so (a lift off the
# part under the Cartesian acceleration limit).
SAME_ORIENTATION_RAD = 1e-4


@dataclass(frozen=True)
class Trajectory:
    """A timed program for one part. All arrays run over the n samples.

    time_s:         (n,) increasing, steps <= the cell's sample_dt_s.
    path_id:        (n,) int path being painted, -1 on approach, retract, air moves and waits.
    positions_mm:   (n, 3) TCP (deposition point) in the part frame of the sample's presentation.
    approach:       (n, 3) unit spray direction in the same frame.
    speed_mm_s:     (n,) TCP speed.
    spray:          (n,) bool, gun on (only on painting samples).
    presentation:   (n,) int presentation of the part.
    presentation_change: (n,) bool, True where the part must be re-presented (turntable index, change of station):
                    the first sample and the first sample of each wait; the program prints the index there.
    joints_deg:     (n, 6) robot joints.
    tcp_pose_base:  (n, 4, 4) TCP pose in the robot base frame (z = spray direction), from the joints.
    problems:       what could not be done as asked (split strokes, shortened approaches, air moves through the part).
    track_mm:       (n,) position of the robot on its linear track (7th axis); zeros in a cell without a track.
    left_out:       (path, dense samples) of each reached piece left unpainted: no air move clear of the part
                    reaches it.
    command_mm_s:   (n,) the commanded TCP speed of the sample's move: the paint speed there (modulated, see
                    ocmg.modulate), the approach or the air speed; what the exporters program. None: timed
                    without one (see commanded_mm_s).
    """

    time_s: np.ndarray
    path_id: np.ndarray
    positions_mm: np.ndarray
    approach: np.ndarray
    speed_mm_s: np.ndarray
    spray: np.ndarray
    presentation: np.ndarray
    presentation_change: np.ndarray
    joints_deg: np.ndarray
    tcp_pose_base: np.ndarray
    problems: tuple[str, ...]
    track_mm: np.ndarray = None  # type: ignore[assignment]  # None -> zeros (no track)
    left_out: tuple[tuple[int, int], ...] = ()
    command_mm_s: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self):
        if self.track_mm is None:
            object.__setattr__(self, "track_mm", np.zeros(len(self.time_s)))


    def commanded_mm_s(self, paint_speed_mm_s: float) -> np.ndarray:
        """(n,) the commanded TCP speed per sample; paint_speed_mm_s everywhere for a trajectory without one."""
        if self.command_mm_s is None:
            return np.full(len(self.time_s), float(paint_speed_mm_s))
        return np.asarray(self.command_mm_s, float)

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1]) if len(self.time_s) else 0.0
