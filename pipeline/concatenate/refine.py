"""Path refinement (reference 5.4): ordered segments -> the poses of one smooth path."""
from __future__ import annotations

import numpy as np
from scipy.interpolate import Akima1DInterpolator
from scipy.ndimage import gaussian_filter1d

from .config import ConcatConfig


def refine_chain(segments: np.ndarray, config: ConcatConfig = ConcatConfig(), sigma_nu: float = 0.0) -> np.ndarray:
    """Ordered segments (c, lam, 6) -> poses (n, 6) of one path, in n.u. (reference 5.4).

    Each segment but the last is cut after its first pose within `overlap_distance_nu` of the next segment's
    first pose; then (refinement "smooth") the poses are resampled at `resample_distance_nu` along an Akima
    interpolant, upsampled and Gaussian-smoothed. Exact consecutive repeats are dropped. With the segments'
    estimated noise sigma_nu > 0 and config.denoise_factor set, the poses are first Gaussian-smoothed over
    denoise_factor * sigma_nu of path (the reference's resampling keeps one noisy pose in two and its smoothing
    spans about one of those, so it averages almost no noise away).
    """
    lam = segments.shape[1]
    close = np.linalg.norm(segments[:-1] - segments[1:, :1], axis=2) < config.overlap_distance_nu
    n_keep = np.append(np.where(close.any(axis=1), close.argmax(axis=1) + 1, lam), lam)
    poses = _drop_repeats(segments[np.arange(lam)[None, :] < n_keep[:, None]])
    if config.refinement == "smooth" and len(poses) >= 2:
        if config.denoise_factor is not None and sigma_nu > 0:
            spacing = float(np.median(np.linalg.norm(np.diff(poses, axis=0), axis=1)))
            width = config.denoise_factor * sigma_nu / max(spacing, 1e-9)  # in poses
            if width > 0.1:
                poses = _smooth(poses, width, config.smooth_ends)
        poses = _resample(poses, config.resample_distance_nu, config.resample_step)
        if len(poses) >= 2:
            f = config.upsample_factor
            dense = np.arange((len(poses) - 1) * f + 1) / f
            poses = Akima1DInterpolator(np.arange(len(poses)), poses, axis=0)(dense)
            poses = poses[~np.isnan(poses).any(axis=1)]
            poses = _smooth(poses, config.smooth_sigma, config.smooth_ends)
    return _drop_repeats(poses)


def _resample(poses: np.ndarray, distance: float, step: float) -> np.ndarray:
    """Walk an Akima interpolant of poses (n, 6) over the pose index in `step`s; keep a sample when it is more
    than `distance` (6-D) from the last kept one; always end with the last pose."""
    n_steps = int(np.floor((len(poses) - 1) / step + 1e-9))
    samples = Akima1DInterpolator(np.arange(len(poses)), poses, axis=0)(np.arange(n_steps) * step)
    n, limit = len(samples), distance ** 2
    kept, last = [0], 0
    while last + 1 < n:
        start, width = last + 1, 32
        while True:
            far = ((samples[start:start + width] - samples[last]) ** 2).sum(axis=1) > limit
            first = int(far.argmax())
            if far[first] or start + width >= n:
                break
            width *= 4
        if not far[first]:
            break
        last = start + first
        kept.append(last)
    return np.concatenate([samples[kept], poses[-1:]])


def _smooth(poses: np.ndarray, sigma: float, ends: str) -> np.ndarray:
    """Gaussian smoothing of poses (n, 6) along the path. ends "fixed": the path is extended by point reflection
    through its end poses first, so the ends stay where they are; "reflect": scipy's default mirror, as the
    reference, which pulls each end inwards by about sigma poses."""
    if ends == "reflect":
        return gaussian_filter1d(poses, sigma, axis=0)
    radius = int(4.0 * sigma + 0.5)  # gaussian_filter1d's default kernel radius
    padded = np.pad(poses, ((radius, radius), (0, 0)), mode="reflect", reflect_type="odd")
    return gaussian_filter1d(padded, sigma, axis=0, radius=radius)[radius:len(padded) - radius]


def _drop_repeats(poses: np.ndarray) -> np.ndarray:
    """Remove poses identical to their predecessor (zero-length steps upset retiming)."""
    if len(poses) < 2:
        return poses
    same = np.all(np.abs(np.diff(poses, axis=0)) < 1e-12, axis=1)
    return poses[np.concatenate([[True], ~same])]
