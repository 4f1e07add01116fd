"""Evaluation metrics for predicted spray paths, all in normalized units (n.u.): poses [x, y, z, 0.25 * approach].

Point-set metrics follow the MaskPlanner reference section 6: PCD (6.1) and the number-of-paths figures Acc-NoP /
MAE-NoP (6.2). Path-level metrics judge ordered paths: a FoldPath-style average precision over per-path F-scores
(dynamic time warping, pose matches within a position and an angle tolerance), a smoothness figure (mean squared
jerk along the path) and the concatenation-failure rate (paths broken into pieces or folded back on themselves).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import Akima1DInterpolator
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_bipartite_matching
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from .normalization import ORIENT_WEIGHT

PCD_SCALE = 1e4  # the paper reports PCD x 10^4


def _check_poses(poses: np.ndarray, name: str, dims: int = 6) -> np.ndarray:
    arr = np.asarray(poses, float)
    if arr.ndim != 2 or arr.shape[1] != dims or len(arr) == 0:
        raise ValueError(f"{name} must be a non-empty (n, {dims}) array, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def _chamfer(pred: np.ndarray, gt: np.ndarray) -> float:
    to_gt = cKDTree(gt).query(pred)[0]
    to_pred = cKDTree(pred).query(gt)[0]
    return PCD_SCALE * float(np.mean(to_gt ** 2) + np.mean(to_pred ** 2))


def pcd(pred_poses: np.ndarray, gt_poses: np.ndarray) -> float:
    """Pose-wise Chamfer distance (reference 6.1): 10^4 x [mean over predicted poses of the squared distance to the
    nearest GT pose + mean over GT poses of the squared distance to the nearest predicted pose], in 6-D n.u. with
    orientation x0.25. pred_poses (n, 6): every raw predicted pose; gt_poses (m, 6): the down-sampled GT poses."""
    return _chamfer(_check_poses(pred_poses, "pred_poses"), _check_poses(gt_poses, "gt_poses"))


def pcd_xyz(pred_poses: np.ndarray, gt_poses: np.ndarray) -> float:
    """PCD on positions only (the first 3 columns), same scale: how far the poses sit, whatever their orientation."""
    pred = _check_poses(pred_poses, "pred_poses")[:, :3]
    gt = _check_poses(gt_poses, "gt_poses")[:, :3]
    return _chamfer(pred, gt)


def nop_metrics(n_pred, n_gt) -> tuple[float, float]:
    """(Acc-NoP, MAE-NoP) over samples (reference 6.2): the fraction of samples whose number of predicted paths equals
    the GT's (in [0, 1]; the paper prints it x100), and the mean absolute difference."""
    n_pred, n_gt = np.asarray(n_pred, int), np.asarray(n_gt, int)
    if n_pred.shape != n_gt.shape or n_pred.ndim != 1 or len(n_pred) == 0:
        raise ValueError(f"n_pred {n_pred.shape} and n_gt {n_gt.shape} must be equal-length non-empty 1-D")
    return float(np.mean(n_pred == n_gt)), float(np.mean(np.abs(n_pred - n_gt)))


# ---------------------------------------------------------------- ordered paths


@dataclass(frozen=True)
class PathMetricConfig:
    """Tolerances of the path-level metrics, in n.u. and degrees.

    position_tol_nu / angle_tol_deg: a predicted and a GT pose match when their positions are within position_tol_nu
    and their approach vectors within angle_tol_deg (FoldPath's 0.025 n.u. and 10 degrees).
    step_nu: paths are resampled at this arc length (xyz) before matching, so poses sampled at different places of
    the same line still match (0.02: poses on the same line are at most 0.01 apart along it).
    f_thresholds: the F-score thresholds AP averages over (0.5:0.05:0.95).
    jerk_step_nu: arc-length step of the smoothness resampling.
    fold_angle_deg / fold_window_nu: a path folds when its direction turns by more than fold_angle_deg within
    fold_window_nu of arc length and it then runs back over itself. found_fraction: a GT path counts as found when
    this fraction of its resampled poses is matched by some prediction; whole_fraction: it is whole (not broken)
    when its best predicted path matches at least this fraction of those.
    """

    position_tol_nu: float = 0.025
    angle_tol_deg: float = 10.0
    step_nu: float = 0.02
    f_thresholds: tuple[float, ...] = (0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95)
    jerk_step_nu: float = 0.01
    fold_angle_deg: float = 150.0
    fold_window_nu: float = 0.05
    found_fraction: float = 0.5
    whole_fraction: float = 0.8


def resample_path(path: np.ndarray, step_nu: float) -> np.ndarray:
    """(n, 6) ordered poses -> (m, 6) poses every step_nu of xyz arc length, both ends kept; positions and approach
    vectors are interpolated linearly and the approach rescaled to length ORIENT_WEIGHT. A path of zero length
    gives its first pose."""
    path = _check_poses(path, "path")
    seg = np.linalg.norm(np.diff(path[:, :3], axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return path[:1].copy()
    t = np.linspace(0.0, s[-1], max(2, int(np.ceil(s[-1] / step_nu)) + 1))
    out = np.stack([np.interp(t, s, path[:, k]) for k in range(6)], axis=1)
    norm = np.linalg.norm(out[:, 3:], axis=1, keepdims=True)
    out[:, 3:] = ORIENT_WEIGHT * out[:, 3:] / np.where(norm > 0, norm, 1.0)
    return out


def _pose_match(a: np.ndarray, b: np.ndarray, cfg: PathMetricConfig) -> np.ndarray:
    """(n,) bool: row-wise pose pairs within the position and angle tolerances."""
    close = np.linalg.norm(a[:, :3] - b[:, :3], axis=1) <= cfg.position_tol_nu
    cos = np.einsum("ij,ij->i", a[:, 3:], b[:, 3:]) / ORIENT_WEIGHT ** 2
    return close & (cos >= np.cos(np.radians(cfg.angle_tol_deg)) - 1e-12)


def dtw_path(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dynamic time warping of sequences a (n, d) and b (m, d) under the Euclidean cost: the index pairs (i, j) of
    the cheapest monotone alignment from (0, 0) to (n-1, m-1), steps (1,0), (0,1), (1,1). Returns (i (k,), j (k,))."""
    cost = cdist(a, b)
    n, m = cost.shape
    acc = np.empty((n, m))
    acc[0] = np.cumsum(cost[0])
    shifted = np.empty(m)
    shifted[0] = np.inf
    for i in range(1, n):
        shifted[1:] = acc[i - 1, :-1]
        step = cost[i] + np.minimum(shifted, acc[i - 1])  # arriving from the row above
        run = np.cumsum(cost[i])  # then along the row: acc[i, j] = min over k <= j of step[k] + cost[i, k+1..j]
        acc[i] = run + np.minimum.accumulate(step - run)
    item = acc.item
    i, j = n - 1, m - 1
    pairs = [(i, j)]
    while i > 0 and j > 0:
        diag, up, left = item(i - 1, j - 1), item(i - 1, j), item(i, j - 1)
        if diag <= up and diag <= left:
            i, j = i - 1, j - 1
        elif up <= left:
            i -= 1
        else:
            j -= 1
        pairs.append((i, j))
    pairs.extend((i, jj) for jj in range(j - 1, -1, -1))  # along the first row or column to the start
    pairs.extend((ii, j) for ii in range(i - 1, -1, -1))
    idx = np.array(pairs[::-1])
    return idx[:, 0], idx[:, 1]


def path_fscore(pred_path: np.ndarray, gt_path: np.ndarray,
                config: PathMetricConfig = PathMetricConfig()) -> tuple[float, float, float]:
    """(precision, recall, F) of one predicted path against one GT path, both (n, 6) ordered poses in n.u.

    Both are resampled every config.step_nu; the GT is aligned to the prediction by DTW in its own direction and
    reversed (a path painted backwards covers the same stroke) and the better alignment is kept. A GT that is a
    closed loop (is_loop) is first started at its pose nearest the prediction's first pose, so a loop chained
    from another start point scores as the same loop: loops are handled by the metric, the chaining may cut a
    cycle anywhere. Precision: the
    fraction of predicted poses aligned to at least one GT pose within the tolerances; recall: the fraction of GT
    poses aligned to at least one such predicted pose; F = 2PR / (P + R)."""
    return _fscore(resample_path(pred_path, config.step_nu), resample_path(gt_path, config.step_nu), config)


def is_loop(path: np.ndarray, config: PathMetricConfig = PathMetricConfig()) -> bool:
    """Whether an ordered path (n, 6) is a closed loop: it ends where it started (positions within position_tol_nu,
    approach within angle_tol_deg) after running at least 4 tolerances of arc length."""
    path = _check_poses(path, "path")
    length = np.linalg.norm(np.diff(path[:, :3], axis=0), axis=1).sum()
    return bool(length > 4 * config.position_tol_nu and _pose_match(path[:1], path[-1:], config)[0])


def _loop_from(gt: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """A closed loop gt (n, 6) (gt[-1] ~ gt[0]) started at its pose nearest to `pose` (6,), closed again there."""
    k = int(np.argmin(np.linalg.norm(gt[:-1] - pose, axis=1)))
    return np.concatenate([gt[k:-1], gt[:k + 1]])


def _fscore(pred: np.ndarray, gt: np.ndarray, cfg: PathMetricConfig) -> tuple[float, float, float]:
    best = (0.0, 0.0, 0.0)
    if is_loop(gt, cfg):  # a loop painted from another start is the same stroke: align from the prediction's start
        gt = _loop_from(gt, pred[0])
    for ref in (gt, gt[::-1]):
        i, j = dtw_path(pred, ref)
        ok = _pose_match(pred[i], ref[j], cfg)
        p = np.bincount(i[ok], minlength=len(pred)).astype(bool).mean()
        r = np.bincount(j[ok], minlength=len(ref)).astype(bool).mean()
        f = 2 * p * r / (p + r) if p + r > 0 else 0.0
        if f > best[2]:
            best = (float(p), float(r), float(f))
    return best


def _match_fractions(pred: list[np.ndarray], gt: list[np.ndarray], cfg: PathMetricConfig):
    """For resampled paths: (pred_frac (P, G), gt_frac (P, G), gt_union (G,)) = fraction of path i's poses with some
    pose of GT path j within tolerance, fraction of GT path j's poses with some pose of predicted path i within
    tolerance (upper bounds of the DTW precision and recall), and fraction of GT path j's poses with any predicted
    pose within tolerance."""
    p_pts, g_pts = np.concatenate(pred), np.concatenate(gt)
    p_id = np.repeat(np.arange(len(pred)), [len(x) for x in pred])
    g_id = np.repeat(np.arange(len(gt)), [len(x) for x in gt])
    pairs = cKDTree(p_pts[:, :3]).sparse_distance_matrix(cKDTree(g_pts[:, :3]), cfg.position_tol_nu,
                                                         output_type="ndarray")
    pi, gi = pairs["i"], pairs["j"]
    ok = _pose_match(p_pts[pi], g_pts[gi], cfg)
    pi, gi = pi[ok], gi[ok]
    n_p, n_g = len(pred), len(gt)
    p_hits = np.unique(pi * n_g + g_id[gi])  # (pred pose, GT path) with a match
    g_hits = np.unique(gi * n_p + p_id[pi])  # (GT pose, pred path) with a match
    pred_frac = np.zeros((n_p, n_g))
    np.add.at(pred_frac, (p_id[p_hits // n_g], p_hits % n_g), 1.0)
    gt_frac = np.zeros((n_p, n_g))
    np.add.at(gt_frac, (g_hits % n_p, g_id[g_hits // n_p]), 1.0)
    g_count = np.bincount(g_id, minlength=n_g)
    pred_frac /= np.bincount(p_id, minlength=n_p)[:, None]
    gt_frac /= g_count[None, :]
    gt_union = np.bincount(g_id[np.unique(gi)], minlength=n_g) / g_count
    return pred_frac, gt_frac, gt_union


@dataclass(frozen=True)
class PathAP:
    """ap: mean over F-score thresholds t of precision_t x recall_t. thresholds (T,), precision (T,), recall (T,):
    TP_t / n_pred and TP_t / n_gt, TP_t = the most one-to-one (predicted, GT) pairs with F >= t.
    fscores (n_pred, n_gt): F of every pair (0 where its nearest-pose bound is below the lowest threshold)."""

    ap: float
    thresholds: np.ndarray
    precision: np.ndarray
    recall: np.ndarray
    fscores: np.ndarray


def path_ap(pred_paths: list[np.ndarray], gt_paths: list[np.ndarray],
            config: PathMetricConfig = PathMetricConfig()) -> PathAP:
    """FoldPath-style average precision of ordered predicted paths against GT paths, each (n_i, 6) in n.u.

    Every (predicted, GT) pair gets the F-score of path_fscore (pairs whose nearest-pose bound already rules out the
    lowest threshold are not aligned). For each threshold t in config.f_thresholds, predicted and GT paths are
    matched one-to-one so that the number of pairs with F >= t is largest (maximum bipartite matching): TP_t. With no
    confidence to rank predictions by, the precision-recall curve is the single point (TP_t / n_pred, TP_t / n_gt),
    whose area -- the AP at t -- is their product. AP = mean over t. 1 for identical paths; a missing, extra, broken
    or shifted path lowers it."""
    thresholds = np.asarray(config.f_thresholds, float)
    if not len(gt_paths):
        raise ValueError("path_ap needs at least one GT path")
    if not len(pred_paths):
        zeros = np.zeros(len(thresholds))
        return PathAP(0.0, thresholds, zeros, zeros, np.zeros((0, len(gt_paths))))
    pred = [resample_path(p, config.step_nu) for p in pred_paths]
    gt = [resample_path(g, config.step_nu) for g in gt_paths]
    pred_frac, gt_frac, _ = _match_fractions(pred, gt, config)
    with np.errstate(invalid="ignore"):
        bound = np.nan_to_num(2 * pred_frac * gt_frac / (pred_frac + gt_frac))
    fscores = np.zeros_like(bound)
    for i, j in zip(*np.nonzero(bound >= thresholds.min())):
        fscores[i, j] = _fscore(pred[i], gt[j], config)[2]
    tp = np.array([_max_matching(fscores >= t) for t in thresholds], float)
    precision, recall = tp / len(pred), tp / len(gt)
    return PathAP(float(np.mean(precision * recall)), thresholds, precision, recall, fscores)


def _max_matching(adjacency: np.ndarray) -> int:
    if not adjacency.any():
        return 0
    match = maximum_bipartite_matching(csr_matrix(adjacency.astype(np.int8)), perm_type="column")
    return int((match >= 0).sum())


def mean_squared_jerk(path: np.ndarray, step_nu: float = 0.01) -> float | None:
    """Smoothness of one ordered path (n, 6): its poses are interpolated along xyz arc length (Akima, so corners are
    rounded the way a controller blends them, not infinitely sharp) and sampled every step_nu, i.e. travelled at
    constant unit speed; the third finite difference of all 6 coordinates divided by step^3 is the jerk. Returns the
    mean of its squared norm (n.u.^-4), or None for a path too short for one (under 4 samples). Lower is smoother;
    compare values computed with the same step only."""
    path = _check_poses(path, "path")
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path[:, :3], axis=0), axis=1))])
    moved = np.concatenate([[True], np.diff(s) > 1e-12])
    s, path = s[moved], path[moved]
    if len(s) < 2 or s[-1] < 3 * step_nu:
        return None
    t = np.arange(0.0, s[-1] + 1e-12, step_nu)
    samples = Akima1DInterpolator(s, path, axis=0)(t) if len(s) > 2 else \
        np.stack([np.interp(t, s, path[:, k]) for k in range(6)], axis=1)
    jerk = np.diff(samples, n=3, axis=0) / step_nu ** 3
    return float(np.mean(np.einsum("ij,ij->i", jerk, jerk)))


def fold_points(path: np.ndarray, config: PathMetricConfig = PathMetricConfig()) -> np.ndarray:
    """(k, 3) positions where the ordered path (n, 6) folds back on itself: resampled every config.step_nu, two travel
    directions at most config.fold_window_nu of arc length apart differ by more than config.fold_angle_deg, and the
    path then runs back over itself (the fold_window_nu after the turn stays, in median, within position_tol_nu of
    the fold_window_nu before it). A raster's U-turn between passes wider than the tolerance is no fold."""
    res = resample_path(path, config.step_nu)[:, :3]
    if len(res) < 3:
        return np.zeros((0, 3))
    u = np.diff(res, axis=0)
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-12)
    limit = np.cos(np.radians(config.fold_angle_deg))
    span = max(1, int(round(config.fold_window_nu / config.step_nu)))
    points = []
    for lag in range(1, min(span, len(u) - 1) + 1):
        for k in np.flatnonzero(np.einsum("ij,ij->i", u[:-lag], u[lag:]) < limit):
            before = res[max(0, k - span):k + 1]
            after = res[k + lag + 1:k + lag + 1 + span]
            if len(after) and np.median(cdist(after, before).min(axis=1)) <= config.position_tol_nu:
                points.append(res[k + 1])
    return np.array(points).reshape(-1, 3)


@dataclass(frozen=True)
class ConcatFailures:
    """rate: (broken + folded) / found, None when no GT path is found. found: GT paths with at least
    found_fraction of their poses matched by some predicted pose; broken: found GT paths whose best single
    predicted path matches less than whole_fraction of what all predictions together match; folded: found, not
    broken GT paths whose best predicted path folds back on itself (fold_points) along that GT path where the GT
    itself does not."""

    rate: float | None
    found: int
    broken: int
    folded: int


def concat_failures(pred_paths: list[np.ndarray], gt_paths: list[np.ndarray],
                    config: PathMetricConfig = PathMetricConfig()) -> ConcatFailures:
    """How often concatenation fails, for ordered predicted paths against GT paths (each (n_i, 6), n.u.).

    Poses match within the tolerances of PathMetricConfig, on paths resampled every step_nu. A GT path is found when
    found_fraction of its poses are matched by predicted poses; it is broken into pieces when its best predicted path
    matches less than whole_fraction of those (two halves: 0.5 of them); it is folded when that predicted path turns
    back on itself (fold_points) near the GT path, farther than fold_window_nu from any fold of the GT path (an
    expert's own reversals are not failures). rate = (broken + folded) / found."""
    if not len(gt_paths):
        raise ValueError("concat_failures needs at least one GT path")
    if not len(pred_paths):
        return ConcatFailures(None, 0, 0, 0)
    pred = [resample_path(p, config.step_nu) for p in pred_paths]
    gt = [resample_path(g, config.step_nu) for g in gt_paths]
    _, gt_frac, gt_union = _match_fractions(pred, gt, config)
    found = broken = folded = 0
    for j, g in enumerate(gt):
        if gt_union[j] < config.found_fraction:
            continue
        found += 1
        best = int(np.argmax(gt_frac[:, j]))
        if gt_frac[best, j] < config.whole_fraction * gt_union[j]:
            broken += 1
            continue
        folds = fold_points(pred[best], config)
        if not len(folds):
            continue
        on_path = cdist(folds, g[:, :3]).min(axis=1) <= config.position_tol_nu
        expected = fold_points(g, config)
        if len(expected):
            on_path &= cdist(folds, expected).min(axis=1) > config.fold_window_nu
        folded += bool(on_path.any())
    rate = (broken + folded) / found if found else None
    return ConcatFailures(rate, found, broken, folded)
