"""The `simulate` stage: an open paint-deposition model and the coverage figures of a painted part.

Model (robot-cell reference section 6). A conical spray gun sits `standoff_mm` behind the deposition point, pointing
along the approach vector. For every time step (a pose held for a dwell time) each face whose centroid lies inside the
cone, in front of the nozzle and within `max_range_mm`, not hidden by another part of the mesh and not facing away,
receives

    thickness += flow * profile(rho) * incidence * (h0 / h)^2 * dwell

where rho is the radial position inside the footprint (0 on the axis, 1 at its edge), h the distance from the nozzle
along the spray axis and h0 the standoff. `profile` is the film rate on a plane perpendicular to the spray axis at the
standoff, normalised so that it integrates to 1 over the footprint (mm^-2): flow is therefore the film volume laid per
second (um * mm^2 / s) whatever the footprint's size or shape. `incidence` = cos(ray, face normal) / cos(ray, axis) is
the projection from that reference plane onto the face: 1 for a face square to the axis, 0.5 for a face on the axis
tilted by 60 degrees. The cone widens with distance (radius R * h / h0), so (h0/h)^2 keeps the flow constant through
every cross-section.

Faces are evaluated at their centroids after subdividing the mesh (longest-edge bisection) to a maximum edge length,
so that long thin faces do not bias the result. Visibility is decided with one embree ray per (pose, face) pair, the
segment from the nozzle to the centroid; embree is required (embreex). All poses of a batch are handled at once: the
candidate faces come from k-d tree range queries around the cone, culled per patch of coplanar faces (behind the
nozzle, clearly off the cone) before the exact per-face tests, and the rays of the whole batch go to embree together.

Two inputs: timed trajectories (sample_timed: dwell from the time stamps, spraying while the gun is on) and untimed
pose sets such as raw predictions (paths_thickness: every pose held pose_spacing_mm / speed_mm_s, 0.04 s in the
default cell, so that poses 10 mm apart deposit what a timed pass at 250 mm/s does). The gun, the speed, the floor
rule and the spacing are the painting cell's (`CellConfig.sim_config`).
"""
from .config import SimConfig
from .coverage import (Coverage, coverage_figures, coverage_floor, path_films, relative_coverage, simulate_paths,
                       simulate_program, simulate_trajectory)
from .deposition import deposit, paths_thickness, sample_timed
from .gun import PROFILES, GunConfig
from .surface import PaintSurface, paintable_exterior, subdivide_triangles

__all__ = ["PROFILES", "Coverage", "GunConfig", "PaintSurface", "SimConfig", "coverage_figures", "coverage_floor",
           "deposit", "paintable_exterior", "path_films", "paths_thickness", "relative_coverage", "sample_timed",
           "simulate_paths", "simulate_program", "simulate_trajectory", "subdivide_triangles"]
