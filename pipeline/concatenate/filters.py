"""Segment-level evidence before chaining: the noise of the predicted segments, redundant-copy filtering (reference
5.2) with a distance that follows that noise, and mask relabelling from the link neighbours."""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .config import ConcatConfig



def noise_sigma_nu(segments: np.ndarray) -> float:
    """Estimated per-coordinate noise sigma (n.u.) of segments (m, lam, 6), from how far each segment's poses lie
    from the straight line fitted to them (least squares over the pose index): true segments are nearly straight
    (lam poses 0.05 n.u. apart), so the residual is mostly noise. The median over segments ignores the ones that
    turn a corner. 0 for lam < 3 or no segments."""
    m, lam = segments.shape[:2]
    if m == 0 or lam < 3:
        return 0.0
    t = np.arange(lam) - (lam - 1) / 2
    centred = segments - segments.mean(axis=1, keepdims=True)
    slope = np.einsum("l,mlc->mc", t, centred) / (t @ t)
    residual = centred - t[None, :, None] * slope[:, None, :]
    dof = (lam - 2) * segments.shape[2]
    per_segment = (residual ** 2).sum(axis=(1, 2)) / dof
    chi2_median = (1.0 - 2.0 / (9.0 * dof)) ** 3  # median of chi-square(dof) / dof (Wilson-Hilferty)
    return float(np.sqrt(np.median(per_segment) / chi2_median))


def filter_distances_nu(config: ConcatConfig, sigma_nu: float, lam: int) -> tuple[float, float | None]:
    """The redundancy filter's (24-D distance, mean-pose distance or None), fixed or following the noise (see
    ConcatConfig.filter_noise_factor)."""
    if config.filter_noise_factor is None:
        return config.filter_distance_nu, None
    k = config.filter_noise_factor
    copies = np.sqrt(2 * lam * 6) * sigma_nu  # expected 24-D distance of two noisy copies of one segment
    means = np.sqrt(3 * lam) * sigma_nu  # expected sqrt(lam) x distance of their mean poses
    return (float(min(max(config.filter_distance_nu, k * copies), config.filter_max_nu)),
            float(max(config.filter_mean_floor_nu, k * means)))


def filter_redundant_segments(segments: np.ndarray, distance_nu: float = 0.1,
                              mean_distance_nu: float | None = None) -> np.ndarray:
    """Indices (sorted) of the segments kept after greedy redundancy filtering (reference 5.2).

    segments (m, lam, 6). The reference repeatedly recomputes all pairwise 24-D L2 distances and drops the
    segment whose nearest other segment is closest, while that distance is within `distance_nu`. The closest
    such segment is always the lower-index member of the closest pair still alive, so sweeping the close pairs
    once in distance order and dropping that member when both are alive gives the same removals.

    mean_distance_nu: pairs also need their mean poses within mean_distance_nu / sqrt(lam). Of the 24-D squared
    distance of two noisy copies only the mean-pose part tells a copy from a neighbouring pass (the rest is noise
    for both), so at sigma 0.02 this keeps passes 0.05 n.u. apart (a window frame's concentric loops) that the
    24-D distance alone cannot tell from copies.
    """
    m, lam = segments.shape[:2]
    flat = segments.reshape(m, -1)
    pairs = cKDTree(flat).query_pairs(distance_nu, output_type="ndarray") if m > 1 else np.zeros((0, 2), int)
    if mean_distance_nu is not None and len(pairs):
        means = segments.mean(axis=1)
        near = np.sqrt(lam) * np.linalg.norm(means[pairs[:, 0]] - means[pairs[:, 1]], axis=1) <= mean_distance_nu
        pairs = pairs[near]
    dist = np.linalg.norm(flat[pairs[:, 0]] - flat[pairs[:, 1]], axis=1)
    alive = [True] * m
    for i, j in pairs[np.lexsort((pairs[:, 1], pairs[:, 0], dist))].tolist():
        if alive[i] and alive[j]:
            alive[i] = False
    return np.flatnonzero(alive)


def relabel_by_neighbours(labels: np.ndarray, probs: np.ndarray, src: np.ndarray, dst: np.ndarray,
                          cost: np.ndarray, evidence: float, rounds: int = 2) -> np.ndarray:
    """labels (m,) with segments relabelled where their link neighbours disagree with them all.

    probs (n_labels, m): each segment's mask probabilities; src, dst, cost (E,): links of all segments (any
    mask). A segment's neighbours are the segments linked to or from it with cost below `evidence`. When it has
    some and none of them shares its label, it takes the label most of its other neighbours have (those that
    agree with one of their own neighbours: two mislabelled segments side by side do not vote for each other;
    ties: its own most likely of those), unless it is its mask's only segment (a confident mask of one segment is
    a short path of its own, e.g. a window bar). Repeated `rounds` times, so a run of mislabelled segments is
    fixed from the outside in.
    """
    close = cost < evidence
    a = np.concatenate([src[close], dst[close]])
    b = np.concatenate([dst[close], src[close]])
    labels = labels.copy()
    n_labels, m = probs.shape
    rows = np.arange(m)
    for _ in range(rounds):
        votes = np.zeros((m, n_labels))
        np.add.at(votes, (a, labels[b]), 1.0)
        crowded = np.bincount(labels, minlength=n_labels)[labels] > 1  # a confident mask's only segment stays
        alone = (votes.sum(axis=1) > 0) & (votes[rows, labels] == 0)
        trusted = np.zeros((m, n_labels))
        voters = ~alone[b]
        np.add.at(trusted, (a[voters], labels[b[voters]]), 1.0)
        move = alone & crowded & (trusted.sum(axis=1) > 0)
        if not move.any():
            break
        labels[move] = (trusted[move] + 1e-3 * probs[:, move].T).argmax(axis=1)
    return labels
