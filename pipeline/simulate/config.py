"""How a part is simulated and how its coverage is judged."""
from __future__ import annotations

from dataclasses import asdict, dataclass

from .gun import GunConfig, flat_film_um


@dataclass(frozen=True)
class SimConfig:
    """How a part is simulated and how coverage is judged. The painting cell owns the gun, the paint speed, the
    floor rule and the sampling step: build one with `CellConfig.sim_config`, so that the simulator paints with what
    the robot carries.

    gun, speed_mm_s:  the cell's gun and paint speed (the coat the coverage target follows is the one a pass at
                      speed_mm_s lays).
    floor:            the part rests on a floor at its lowest z: nothing reaches it from below that plane.
    floor_tilt_deg:   a tilting positioner leans the resting part up to this far (its faces that look down
                      become paintable down to that angle; see paintable_exterior).
    pose_spacing_mm:  the cell's sampling step along paths. Timed trajectories are sampled every time_step_s =
                      pose_spacing_mm / speed_mm_s at most (10 mm at 250 mm/s: 0.04 s; across a 150 mm footprint the
                      sum stays within about 1 % of the integral); untimed pose sets get dwell = spacing / speed per
                      pose, so that poses that far apart deposit as a timed pass would.
    max_edge_mm:      faces are subdivided until no edge is longer (per-centroid evaluation needs small faces).
    two_sided:        paint reaches both sides of every face; None: only for open (not watertight) meshes.
    exterior_directions: directions tried when deciding which faces are visible from outside (paintable exterior).
    target_um:        absolute coverage threshold; None: target_fraction x one coat, the film one straight pass at
                      speed_mm_s lays on its centre line (GunConfig.coat_um; 22.6 um for the default gun). A share of
                      the mean thickness instead would climb wherever passes overlap: on a small part painted ten
                      coats deep it would call a face with two full coats uncovered.
    film_um, film_tolerance: the paint specification (the cell's [paint]): the film one coat should lay and the
                      band around it that is in spec (+-20 %); film_um None: the mean film of passes at the gun's
                      even pitch on a flat face (flat_film_um; 20.8 um for the default gun at 250 mm/s).
    reference_percentile: the paper's relative threshold: this percentile of the reference's non-zero thickness.
    max_faces:        a part needing more faces than this after subdivision is refused with a clear message
                      (about 250 bytes per face; thin lattices subdivide into millions).
    chunk_poses:      poses handled per vectorised batch (memory vs. overhead).
    """

    gun: GunConfig
    speed_mm_s: float
    floor: bool
    pose_spacing_mm: float
    floor_tilt_deg: float = 0.0
    max_edge_mm: float = 25.0
    two_sided: bool | None = None
    exterior_directions: int = 64
    target_fraction: float = 0.3
    target_um: float | None = None
    film_um: float | None = None
    film_tolerance: float = 0.2
    reference_percentile: float = 10.0
    max_faces: int = 2_000_000
    chunk_poses: int = 1024

    def __post_init__(self):
        for name in ("max_edge_mm", "pose_spacing_mm", "speed_mm_s", "target_fraction"):
            if not getattr(self, name) > 0:
                raise ValueError(f"SimConfig.{name} must be positive, got {getattr(self, name)}")
        if self.film_um is not None and not self.film_um > 0:
            raise ValueError(f"SimConfig.film_um must be positive or None, got {self.film_um}")
        if not 0 < self.film_tolerance < 1:
            raise ValueError(f"SimConfig.film_tolerance must be in (0, 1), got {self.film_tolerance}")
        if self.exterior_directions < 6:
            raise ValueError(f"SimConfig.exterior_directions must be >= 6, got {self.exterior_directions}")
        if not 0 <= self.reference_percentile < 100:
            raise ValueError(f"SimConfig.reference_percentile must be in [0, 100), got {self.reference_percentile}")

    @property
    def time_step_s(self) -> float:
        """Longest step a timed trajectory is simulated in: one sampling step at paint speed."""
        return self.pose_spacing_mm / self.speed_mm_s

    @property
    def film_target_um(self) -> float:
        """The film one coat should lay (the paint specification's target)."""
        return self.film_um if self.film_um is not None else flat_film_um(self.gun, self.speed_mm_s)

    @property
    def pose_dwell_s(self) -> float:
        """Dwell given to each pose of an untimed pose set."""
        return self.pose_spacing_mm / self.speed_mm_s

    def to_dict(self) -> dict:
        return {**asdict(self), "time_step_s": self.time_step_s, "film_target_um": self.film_target_um}
