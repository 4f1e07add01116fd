"""Coverage figures of a painted part (absolute, and relative to a reference), and the simulate entry points."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..paths import Paths
from .config import SimConfig
from .deposition import deposit_with_rays, paths_thickness, timed_steps

from .surface import PaintSurface

UNIFORMITY_BAND = 0.2  # film uniformity: the share of the exterior within +-20 % of the mean thickness
FILM_SHARE_OF = "paintable exterior area"   # what every film share is a share of
COVERAGE_SLACK = 0.005   # coverage a reworked program (modulated, pruned) may lose below the one it replaces


@dataclass(frozen=True)
class FilmSpec:
    """The film against the paint specification, as area shares of the paintable exterior: in spec (within
    target_um x (1 +- tolerance)), thin (below the band), heavy (above it) and over twice the target; max_um."""

    target_um: float
    tolerance: float
    in_spec: float
    thin: float
    heavy: float
    over_double: float
    max_um: float

    @property
    def band_um(self) -> tuple[float, float]:
        return self.target_um * (1 - self.tolerance), self.target_um * (1 + self.tolerance)

    def figures(self) -> dict:
        lo, hi = self.band_um
        return {"share_of": FILM_SHARE_OF, "target_um": self.target_um, "tolerance": self.tolerance,
                "band_um": [lo, hi], "in_spec": self.in_spec, "thin": self.thin, "heavy": self.heavy,
                "over_double_target": self.over_double, "max_um": self.max_um}


def coverage_floor(coverage: float, target: float) -> float:
    """The least coverage a reworked program (speeds modulated, paths pruned) may keep in place of one covering
    `coverage`, for a repair target `target` (1.0 without repair): COVERAGE_SLACK below the lesser of the two, so
    a program short of the target is not made shorter by more than that."""
    return min(coverage, target) - COVERAGE_SLACK


def film_spec(thickness_um: np.ndarray, areas_mm2: np.ndarray, target_um: float, tolerance: float) -> FilmSpec:
    """The film of faces (n,) with areas (n,) against target_um +- tolerance."""
    w = np.asarray(areas_mm2, float) / float(np.sum(areas_mm2))
    th = np.asarray(thickness_um, float)
    lo, hi = target_um * (1 - tolerance), target_um * (1 + tolerance)
    return FilmSpec(target_um=float(target_um), tolerance=float(tolerance),
                    in_spec=float(w[(th >= lo) & (th <= hi)].sum()), thin=float(w[th < lo].sum()),
                    heavy=float(w[th > hi].sum()), over_double=float(w[th > 2 * target_um].sum()),
                    max_um=float(th.max()))


def relative_coverage(thickness_um: np.ndarray, reference_thickness_um: np.ndarray,
                      percentile: float = 10.0) -> tuple[float, float]:
    """The paper's coverage (MaskPlanner reference 6.3) -> (coverage in [0, 1], threshold tau in um).

    tau = the `percentile` of the reference's non-zero face thicknesses; the reference set = faces where the reference
    is non-zero and >= tau; coverage = fraction of the reference set (by face count, as the paper) whose thickness
    is >= tau. Both arrays are per face of the same surface, (F,).
    """
    th = np.asarray(thickness_um, float)
    ref = np.asarray(reference_thickness_um, float)
    if th.shape != ref.shape:
        raise ValueError(f"thickness {th.shape} and reference {ref.shape} must be per face of the same surface")
    painted = ref[ref > 0]
    if not len(painted):
        raise ValueError("the reference deposits no paint: relative coverage is undefined")
    tau = float(np.percentile(painted, percentile))
    reference_set = (ref > 0) & (ref >= tau)
    return float(np.mean(th[reference_set] >= tau)), tau


def _weighted_quantile(values: np.ndarray, weights: np.ndarray, q: float) -> float:
    order = np.argsort(values)
    cum = np.cumsum(weights[order])
    return float(values[order][min(np.searchsorted(cum, q * cum[-1]), len(values) - 1)])


@dataclass(frozen=True)
class Coverage:
    """Paint on a part and how well it covers it. Arrays are per face of the simulated (subdivided) mesh.

    vertices_mm (V, 3), faces (F, 3): the simulated mesh, to draw the thickness on.
    source_face (F,): input-mesh face each face came from.
    thickness_um (F,), face_areas_mm2 (F,), exterior (F,) bool: the paintable exterior.
    target_um: absolute threshold used; absolute_coverage: area fraction of the paintable exterior with thickness
    >= target_um (and > 0). relative_coverage / reference_threshold_um: the paper's figure against a reference
    (None without one). mean/std/min/p5/p95: area-weighted statistics over the paintable exterior.
    uniformity: area fraction of the paintable exterior whose thickness is within +-UNIFORMITY_BAND of the mean
    (coverage cannot see a film that is uneven or far too thick).
    film: the film against the paint specification (FilmSpec: shares of the paintable exterior in, below and above
    the band).
    visible_surface: the same judged over the part's whole visible surface (see PaintSurface.visible_faces), beside the
    paintable exterior: its area, coverage and in-spec share, and what of it the cell cannot paint (and why).
    uncovered_faces (n,): exterior faces below target_um. n_rays: visibility rays cast for the deposition.
    coverage_by_group: ((group, coverage, cumulative coverage), ...) in group order, when the trajectory was split
    into groups (the presentations of the part): the absolute coverage, against the same target, of the paint laid
    in that group alone and in it and all earlier groups; () without groups.
    """

    vertices_mm: np.ndarray
    faces: np.ndarray
    source_face: np.ndarray
    thickness_um: np.ndarray
    face_areas_mm2: np.ndarray
    exterior: np.ndarray
    target_um: float
    absolute_coverage: float
    relative_coverage: float | None
    reference_threshold_um: float | None
    mean_um: float
    std_um: float
    min_um: float
    p5_um: float
    p95_um: float
    uniformity: float
    film: FilmSpec
    visible_surface: dict
    uncovered_faces: np.ndarray
    n_rays: int
    coverage_by_group: tuple[tuple[int, float, float], ...] = ()

    def figures(self) -> dict:
        """The scalar figures plus the uncovered faces, JSON-able."""
        return {
            "visible_surface": self.visible_surface,
            "absolute_coverage": self.absolute_coverage,
            "relative_coverage": self.relative_coverage,
            "target_um": self.target_um,
            "reference_threshold_um": self.reference_threshold_um,
            "thickness_mean_um": self.mean_um,
            "thickness_std_um": self.std_um,
            "thickness_min_um": self.min_um,
            "thickness_p5_um": self.p5_um,
            "thickness_p95_um": self.p95_um,
            "uniformity": self.uniformity,
            "film": self.film.figures(),
            "n_faces": int(len(self.faces)),
            "exterior_area_mm2": float(self.face_areas_mm2[self.exterior].sum()),
            "uncovered_area_mm2": float(self.face_areas_mm2[self.uncovered_faces].sum()),
            "n_uncovered_faces": int(len(self.uncovered_faces)),
            "uncovered_faces": self.uncovered_faces.tolist(),
            "n_rays": self.n_rays,
            "coverage_by_group": [{"group": g, "coverage": c, "cumulative_coverage": cum}
                                  for g, c, cum in self.coverage_by_group],
        }


def coverage_figures(surface: PaintSurface, thickness_um: np.ndarray, config: SimConfig,
                     reference_thickness_um: np.ndarray | None = None, n_rays: int = 0,
                     group_thickness_um: dict[int, np.ndarray] | None = None) -> Coverage:
    """Coverage of a thickness field (F,) on `surface`, absolute and (with a reference field) relative.

    group_thickness_um: {group: (F,) thickness laid by that group}, summing to thickness_um, for coverage_by_group.
    """
    th = np.asarray(thickness_um, float)
    if th.shape != (surface.n_faces,):
        raise ValueError(f"thickness has shape {th.shape}, expected ({surface.n_faces},)")
    ext = surface.exterior
    areas = surface.areas_mm2
    if not ext.any():
        raise ValueError("no face of the part is visible from outside: nothing is paintable")
    w, v = areas[ext], th[ext]
    target = float(config.target_um if config.target_um is not None
                   else config.target_fraction * config.gun.coat_um(config.speed_mm_s))
    reached = (th >= target) & (th > 0)
    mean = float(np.average(v, weights=w))
    by_group, cumulative = [], np.zeros_like(th)
    for g, th_g in sorted((group_thickness_um or {}).items()):
        cumulative = cumulative + th_g
        by_group.append((int(g), _area_share(th_g[ext], target, w), _area_share(cumulative[ext], target, w)))
    rel, tau = (None, None)
    if reference_thickness_um is not None:
        rel, tau = relative_coverage(th, reference_thickness_um, config.reference_percentile)
    return Coverage(
        vertices_mm=np.asarray(surface.mesh.vertices, float), faces=np.asarray(surface.mesh.faces),
        source_face=surface.source_face, thickness_um=th, face_areas_mm2=areas, exterior=ext,
        target_um=target, absolute_coverage=float(w[reached[ext]].sum() / w.sum()),
        relative_coverage=rel, reference_threshold_um=tau,
        mean_um=mean, std_um=float(np.sqrt(np.average((v - mean) ** 2, weights=w))), min_um=float(v.min()),
        p5_um=_weighted_quantile(v, w, 0.05), p95_um=_weighted_quantile(v, w, 0.95),
        uniformity=float(w[np.abs(v - mean) <= UNIFORMITY_BAND * mean].sum() / w.sum()) if mean > 0 else 0.0,
        film=film_spec(v, w, config.film_target_um, config.film_tolerance),
        visible_surface=_visible_figures(surface, th, target, config),
        uncovered_faces=np.flatnonzero(ext & ~reached), n_rays=int(n_rays), coverage_by_group=tuple(by_group))


def _visible_figures(surface: PaintSurface, thickness_um: np.ndarray, target_um: float, config: SimConfig) -> dict:
    """Coverage and film over the whole visible surface, and the part of it the cell cannot paint."""
    seen, areas = surface.visible_faces, surface.areas_mm2
    out_of_reach = seen & ~surface.exterior
    total = float(areas[seen].sum())
    return {
        "share_of": "visible surface area (seen from any side, less where the part rests on its support)",
        "area_mm2": total,
        "coverage": _area_share(thickness_um[seen], target_um, areas[seen]),
        "film_in_spec": film_spec(thickness_um[seen], areas[seen], config.film_target_um,
                                  config.film_tolerance).in_spec,
        "cannot_paint_area_mm2": float(areas[out_of_reach].sum()),
        "cannot_paint_share": float(areas[out_of_reach].sum() / total) if total else 0.0,
        "cannot_paint_why": (_cannot_paint_why(config) if out_of_reach.any() else ""),
    }


def _cannot_paint_why(config: SimConfig) -> str:
    """Why faces of the visible surface are outside the paintable area."""
    if config.floor_tilt_deg > 0:
        return (f"faces that look down more than {config.floor_tilt_deg:g} deg, the positioner's largest tilt: no "
                "presentation turns them toward a gun that sprays from above the part's base")
    return ("faces that look down above the floor: the cell sprays from above a standing part (hang the part, or "
            "use a tilt-rotate positioner such as examples/cells/tilt_rotate.toml)")


def _area_share(thickness_um: np.ndarray, target_um: float, weights: np.ndarray) -> float:
    """Area fraction (weights) of faces with thickness >= target_um and > 0."""
    return float(weights[(thickness_um >= target_um) & (thickness_um > 0)].sum() / weights.sum())


def path_films(surface: PaintSurface, positions_mm: np.ndarray, approach: np.ndarray, time_s: np.ndarray,
               spray: np.ndarray, groups: np.ndarray, config: SimConfig) -> tuple[dict[int, np.ndarray], int]:
    """The film each group of a timed trajectory lays (arrays as in sample_timed; groups (T,) int per sample, e.g.
    the path or the presentation): ({group: (F,) um}, summing to the trajectory's film; rays cast). Each painted
    interval belongs to the group of the sample that starts it; groups that paint nothing are absent."""
    pos, app, dwell, travel, interval = timed_steps(positions_mm, approach, time_s, spray, config.time_step_s)
    step_group = np.asarray(groups)[interval]
    films, rays = {}, 0
    for g in np.unique(step_group):
        sel = step_group == g
        films[int(g)], n = deposit_with_rays(surface, pos[sel], app[sel], dwell[sel], config.gun, travel[sel],
                                             config.chunk_poses)
        rays += n
    return films, rays


def simulate_trajectory(surface: PaintSurface, positions_mm: np.ndarray, approach: np.ndarray, time_s: np.ndarray,
                        spray: np.ndarray, config: SimConfig,
                        reference_thickness_um: np.ndarray | None = None, groups: np.ndarray | None = None) -> Coverage:
    """Paint a timed trajectory (arrays as in sample_timed) and judge the coverage.

    groups: (T,) int per sample (e.g. the part's presentation); Coverage.coverage_by_group says what each group
    alone (and cumulatively) covers (see path_films)."""
    if groups is None:
        pos, app, dwell, travel, _ = timed_steps(positions_mm, approach, time_s, spray, config.time_step_s)
        th, rays = deposit_with_rays(surface, pos, app, dwell, config.gun, travel, config.chunk_poses)
        return coverage_figures(surface, th, config, reference_thickness_um, rays)
    per_group, rays = path_films(surface, positions_mm, approach, time_s, spray, groups, config)
    th = sum(per_group.values()) if per_group else np.zeros(surface.n_faces)
    return coverage_figures(surface, th, config, reference_thickness_um, rays, per_group)


def simulate_program(surface: PaintSurface, trajectory, config: SimConfig) -> Coverage:
    """A timed program (a motion.Trajectory: positions_mm, approach, time_s, spray, presentation) painted and
    judged, with what each presentation of the part covers (Coverage.coverage_by_group)."""
    return simulate_trajectory(surface, trajectory.positions_mm, trajectory.approach, trajectory.time_s,
                               trajectory.spray, config, groups=trajectory.presentation)


def simulate_paths(surface: PaintSurface, paths: Paths, config: SimConfig,
                   reference_thickness_um: np.ndarray | None = None) -> Coverage:
    """Paint an untimed pose set (see paths_thickness) and judge the coverage."""
    th, rays = paths_thickness(surface, paths, config)
    return coverage_figures(surface, th, config, reference_thickness_um, rays)
