"""Film deposited by gun poses held for dwell times; timed trajectories and untimed pose sets as gun poses."""
from __future__ import annotations

import numpy as np

from ..paths import Paths
from .candidates import candidate_pairs, cone_sections
from .config import SimConfig
from .gun import GunConfig
from .surface import PaintSurface


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def _fan_axes(approach: np.ndarray, travel: np.ndarray | None) -> np.ndarray:
    """(T, 3) unit axis of the fan's 'across' radius: perpendicular to the approach and to the travel direction
    (any perpendicular where there is no travel)."""
    fallback = np.cross(approach, np.array([0.0, 0.0, 1.0]))
    weak = np.linalg.norm(fallback, axis=1) < 1e-6
    fallback[weak] = np.cross(approach[weak], np.array([1.0, 0.0, 0.0]))
    if travel is None:
        return _unit(fallback)
    across = np.cross(approach, travel)
    norm = np.linalg.norm(across, axis=1)
    across[norm < 1e-9] = fallback[norm < 1e-9]
    return _unit(across)


def deposit_with_rays(surface: PaintSurface, positions_mm: np.ndarray, approach: np.ndarray, dwell_s: np.ndarray,
                      gun: GunConfig, travel: np.ndarray | None, chunk_poses: int) -> tuple[np.ndarray, int]:
    """deposit() plus the number of visibility rays cast."""
    thickness = np.zeros(surface.n_faces)
    n_rays = 0
    for _, face, film, rays in deposits(surface, positions_mm, approach, dwell_s, gun, travel, chunk_poses):
        thickness += np.bincount(face, weights=film, minlength=surface.n_faces)
        n_rays += rays
    return thickness, n_rays


def deposits(surface: PaintSurface, positions_mm: np.ndarray, approach: np.ndarray, dwell_s: np.ndarray,
             gun: GunConfig, travel: np.ndarray | None, chunk_poses: int):
    """The film each pose lays on each face it reaches, chunk by chunk: yields (pose (n,), face (n,), film_um (n,),
    visibility rays cast) for the pairs that see each other (arguments as deposit())."""
    positions_mm = np.asarray(positions_mm, float)
    approach = _unit(np.asarray(approach, float))
    dwell_s = np.asarray(dwell_s, float)
    t = len(positions_mm)
    if positions_mm.shape != (t, 3) or approach.shape != (t, 3) or dwell_s.shape != (t,):
        raise ValueError(f"deposit: positions {positions_mm.shape}, approach {approach.shape} and dwell "
                         f"{dwell_s.shape} must be (T, 3), (T, 3), (T,)")
    if not (np.isfinite(positions_mm).all() and np.isfinite(approach).all() and np.isfinite(dwell_s).all()):
        raise ValueError("deposit: poses or dwell times contain NaN or infinite values")
    if (dwell_s < 0).any():
        raise ValueError("deposit: dwell times must be >= 0")
    if len(approach) and (np.linalg.norm(approach, axis=1) == 0).any():
        raise ValueError("deposit: an approach vector is zero; approach vectors must be unit")
    active = np.flatnonzero(dwell_s > 0)
    nozzles = positions_mm - gun.standoff_mm * approach
    ka, kb = (r / gun.standoff_mm for r in gun.radii_mm)
    elliptical = gun.radius_along_mm is not None and gun.radius_along_mm != gun.radius_mm
    across = _fan_axes(approach, travel) if elliptical else None
    sections = cone_sections(max(ka, kb), gun.standoff_mm, gun.max_range_mm)
    for s in range(0, len(active), chunk_poses):
        pose, face, d, h, dd = candidate_pairs(surface, nozzles, approach, active[s:s + chunk_poses], sections,
                                           max(ka, kb))
        if elliptical:  # normalised radius in the footprint ellipse: across, then along the travel
            u = np.einsum("ij,ij->i", d, across[pose])  # across is perpendicular to the axis
            rho2 = (u / (ka * h)) ** 2 + (dd - h ** 2 - u ** 2) / (kb * h) ** 2
        else:
            rho2 = (dd - h ** 2) / (ka * h) ** 2
        facing = -np.einsum("ij,ij->i", d, surface.normals[face])  # = distance * cos(incidence)
        if surface.two_sided:
            facing = np.abs(facing)
        keep = (rho2 < 1.0) & (facing > 0)
        face, pose, d, h, dd, rho2, facing = (x[keep] for x in (face, pose, d, h, dd, rho2, facing))
        if not len(face):
            continue
        dist = np.sqrt(dd)
        seen = surface.visible(nozzles[pose], d / dist[:, None], dist)
        # incidence = cos(ray, normal) / cos(ray, axis) = (facing / dist) / (h / dist)
        rate = gun.flow_um_mm2_s * gun.profile_value(rho2) * facing / h
        if gun.distance_falloff:
            rate = rate * (gun.standoff_mm / np.maximum(h, gun.near_mm)) ** 2
        yield pose[seen], face[seen], (rate * dwell_s[pose])[seen], len(face)


def deposit(surface: PaintSurface, positions_mm: np.ndarray, approach: np.ndarray, dwell_s: np.ndarray,
            gun: GunConfig, travel: np.ndarray | None = None, chunk_poses: int = 1024) -> np.ndarray:
    """Film thickness (F,) in um on the faces of `surface` after holding each pose for its dwell time.

    positions_mm: (T, 3) deposition points (the nozzle is standoff_mm behind, against the approach vector).
    approach:     (T, 3) unit vectors from the nozzle towards the surface.
    dwell_s:      (T,) seconds the gun sprays at each pose (0 = off).
    travel:       (T, 3) direction of motion, orients an elliptical fan (across = approach x travel); unused for a cone.
    """
    return deposit_with_rays(surface, positions_mm, approach, dwell_s, gun, travel, chunk_poses)[0]


def sample_timed(positions_mm: np.ndarray, approach: np.ndarray, time_s: np.ndarray, spray: np.ndarray,
                 time_step_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A timed trajectory -> gun poses with dwell times, for deposit().

    positions_mm (T, 3) deposition points, approach (T, 3), time_s (T,) non-decreasing, spray (T,) bool.
    The gun paints over the interval between samples k and k+1 when spray is on at both; each such interval is cut
    into ceil(duration / time_step_s) equal steps evaluated at their mid-times (positions interpolated linearly,
    approach vectors linearly then renormalised). Returns (positions_mm, approach, dwell_s, travel) per step.
    """
    return timed_steps(positions_mm, approach, time_s, spray, time_step_s)[:4]


def timed_steps(positions_mm: np.ndarray, approach: np.ndarray, time_s: np.ndarray, spray: np.ndarray,
                time_step_s: float) -> tuple[np.ndarray, ...]:
    """sample_timed() plus, per step, the index k of the trajectory sample that starts its interval (S,)."""
    p = np.asarray(positions_mm, float)
    a = _unit(np.asarray(approach, float))
    t = np.asarray(time_s, float)
    on = np.asarray(spray, bool)
    n = len(p)
    if p.shape != (n, 3) or a.shape != (n, 3) or t.shape != (n,) or on.shape != (n,):
        raise ValueError(f"timed trajectory arrays disagree: positions {p.shape}, approach {a.shape}, "
                         f"time {t.shape}, spray {on.shape}")
    if not (np.isfinite(p).all() and np.isfinite(a).all() and np.isfinite(t).all()):
        raise ValueError("timed trajectory contains NaN or infinite values")
    dt = np.diff(t)
    if (dt < 0).any():
        k = int(np.flatnonzero(dt < 0)[0])
        raise ValueError(f"time stamps must not decrease: sample {k + 1} ({t[k + 1]} s) is before sample {k} "
                         f"({t[k]} s)")
    painted = np.flatnonzero(on[:-1] & on[1:] & (dt > 0))
    steps = np.ceil(dt[painted] / time_step_s - 1e-9).astype(np.int64)
    interval = np.repeat(painted, steps)
    first = np.repeat(np.cumsum(steps) - steps, steps)
    frac = (np.arange(len(interval)) - first + 0.5) / np.repeat(steps, steps)
    delta = p[interval + 1] - p[interval]
    pos = p[interval] + frac[:, None] * delta
    app = a[interval] + frac[:, None] * (a[interval + 1] - a[interval])
    flipped = np.linalg.norm(app, axis=1) < 1e-9
    app[flipped] = a[interval[flipped]]
    dwell = np.repeat(dt[painted] / steps, steps)
    return pos, _unit(app), dwell, delta, interval


def _path_travel(paths: Paths) -> np.ndarray:
    """(P, 3) direction of motion at each pose, from its neighbours in the same path."""
    travel = np.zeros_like(paths.positions_mm)
    start = 0
    for pos, _ in paths:
        if len(pos) > 1:
            travel[start:start + len(pos)] = np.gradient(pos, axis=0)
        start += len(pos)
    return travel


def paths_thickness(surface: PaintSurface, paths: Paths, config: SimConfig) -> tuple[np.ndarray, int]:
    """(F,) thickness of an untimed pose set, each pose held config.pose_dwell_s, and the rays cast.

    This is how the paper evaluates raw predictions: every pose weighs the same, order does not matter (except to
    orient an elliptical fan along each path)."""
    dwell = np.full(len(paths.positions_mm), config.pose_dwell_s)
    travel = _path_travel(paths) if config.gun.radius_along_mm is not None else None
    return deposit_with_rays(surface, paths.positions_mm, paths.approach, dwell, config.gun, travel, config.chunk_poses)
