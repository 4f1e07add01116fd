"""How a part is simulated and how its coverage is judged."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

from .gun import GunConfig


@dataclass(frozen=True)
class SimConfig:
    """How a part is simulated and how coverage is judged.

    max_edge_mm:      faces are subdivided until no edge is longer (per-centroid evaluation needs small faces).
    time_step_s:      timed trajectories are sampled at most this far apart in time (0.04 s = 10 mm at 250 mm/s;
                      across a 150 mm footprint the sum stays within about 1 % of the integral).
    pose_spacing_mm, speed_mm_s: untimed pose sets get dwell = spacing / speed per pose, so that poses 10 mm apart
                      deposit as a timed pass at 250 mm/s would.
    two_sided:        paint reaches both sides of every face; None: only for open (not watertight) meshes.
    exterior_directions: directions tried when deciding which faces are visible from outside (paintable exterior).
    floor:            the part rests on a floor at its lowest z: nothing reaches it from below that plane.
    target_um:        absolute coverage threshold; None: target_fraction x one coat, the film one straight pass at
                      speed_mm_s lays on its centre line (GunConfig.coat_um; 22.6 um for the default gun). A share of
                      the mean thickness instead would climb wherever passes overlap: on a small part painted ten
                      coats deep it would call a face with two full coats uncovered.
    reference_percentile: the paper's relative threshold: this percentile of the reference's non-zero thickness.
    max_faces:        a part needing more faces than this after subdivision is refused with a clear message
                      (about 250 bytes per face; thin lattices subdivide into millions).
    chunk_poses:      poses handled per vectorised batch (memory vs. overhead).
    """

    gun: GunConfig = field(default_factory=GunConfig)
    max_edge_mm: float = 25.0
    time_step_s: float = 0.04
    pose_spacing_mm: float = 10.0
    speed_mm_s: float = 250.0
    two_sided: bool | None = None
    exterior_directions: int = 64
    floor: bool = False
    target_fraction: float = 0.3
    target_um: float | None = None
    reference_percentile: float = 10.0
    max_faces: int = 2_000_000
    chunk_poses: int = 1024

    def __post_init__(self):
        for name in ("max_edge_mm", "time_step_s", "pose_spacing_mm", "speed_mm_s", "target_fraction"):
            if not getattr(self, name) > 0:
                raise ValueError(f"SimConfig.{name} must be positive, got {getattr(self, name)}")
        if self.exterior_directions < 6:
            raise ValueError(f"SimConfig.exterior_directions must be >= 6, got {self.exterior_directions}")
        if not 0 <= self.reference_percentile < 100:
            raise ValueError(f"SimConfig.reference_percentile must be in [0, 100), got {self.reference_percentile}")

    @property
    def pose_dwell_s(self) -> float:
        """Dwell given to each pose of an untimed pose set."""
        return self.pose_spacing_mm / self.speed_mm_s

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "SimConfig":
        d = dict(d)
        gun = GunConfig(**d.pop("gun", {}))
        return cls(gun=gun, **d)
