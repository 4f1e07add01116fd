"""The `concatenate` stage: from a planner Prediction (short segments + path masks) to ordered spray paths.

Per predicted path mask (MaskPlanner reference section 5): assign every segment to its most likely confident mask,
greedily drop redundant near-duplicate segments, link segment ends to segment starts in a sparse directed graph,
take a minimum branching of that graph and read chains off it, then trim the segment overlaps, resample and
smooth each chain. Unlike the official code, chains other than a mask's longest one are not silently dropped:
those with enough segments become their own paths and the rest are counted in the report.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import networkx as nx
from networkx.algorithms.tree.branchings import minimal_branching
import numpy as np
from scipy.interpolate import Akima1DInterpolator
from scipy.ndimage import gaussian_filter1d
from scipy.spatial import cKDTree
from scipy.special import expit

from .infer import Prediction
from .normalization import Normalization
from .paths import Paths

COSTS = ("paper", "official")
REFINEMENTS = ("smooth", "none")
SMOOTH_ENDS = ("fixed", "reflect")


@dataclass(frozen=True)
class ConcatConfig:
    """Every threshold of the concatenation, in normalized units (n.u.) of 6-D poses [xyz, 0.25 * approach].

    confidence_threshold:  masks whose sigmoid(confidence) is below this get no segments.
    filter_redundant:      greedily drop segments closer than `filter_distance_nu` (24-D L2) to another segment
                           of the same mask (the network predicts overlapping copies).
    knn:                   each segment end is linked to at most this many nearest segment starts.
    cost:                  "paper": the direction term compares the end direction of the earlier segment with the
                           start direction of the next; "official": bug-compatible, both segments' first steps.
    direction_weight:      weight on the xyz direction vector in the edge feature (its square multiplies the
                           squared direction difference in the cost).
    max_edge_cost:         links with squared cost at or above this are not made.
    min_leftover_segments: chains besides a mask's longest one become their own path when they have at least
                           this many segments, else they are discarded and counted. None: official behaviour,
                           one path per mask, every other chain discarded.
    overlap_distance_nu:   a segment is cut after its first pose this close to the next segment's first pose.
    refinement:            "smooth": Akima resampling, 5x upsampling and Gaussian smoothing (reference 5.4);
                           "none": overlap removal only (the official `fast_concat`).
    resample_distance_nu:  6-D spacing of the resampling walk.
    resample_step:         pose-index step at which the resampling walk evaluates the Akima interpolant.
    upsample_factor:       poses per resampled pose after upsampling.
    smooth_sigma:          Gaussian smoothing width, in upsampled poses.
    smooth_ends:           "fixed": path ends stay put under smoothing (point reflection; ours);
                           "reflect": scipy's mirror padding as the reference, which shortens each end by
                           about 2 cm on cuboids.
    splice_leftovers:      put leftover chains back into the path where both joints are links of the graph
                           (the branching cuts detours off at raster U-turns; see _splice_pieces).
    branching:             "fast": our vectorised Chu-Liu/Edmonds (same result as networkx, ~1 ms);
                           "networkx": networkx's minimal_branching (pure Python, 80 ms to 40 s per mask).
    """

    confidence_threshold: float = 0.5
    filter_redundant: bool = True
    filter_distance_nu: float = 0.1
    knn: int = 5
    cost: str = "paper"
    direction_weight: float = 1.5
    max_edge_cost: float = 0.2
    min_leftover_segments: int | None = 3
    overlap_distance_nu: float = 0.05
    refinement: str = "smooth"
    resample_distance_nu: float = 0.1
    resample_step: float = 0.1
    upsample_factor: int = 5
    smooth_sigma: float = 2.0
    smooth_ends: str = "fixed"
    splice_leftovers: bool = True
    branching: str = "fast"

    def __post_init__(self):
        if self.cost not in COSTS:
            raise ValueError(f"ConcatConfig.cost must be one of {COSTS}, got {self.cost!r}")
        if self.refinement not in REFINEMENTS:
            raise ValueError(f"ConcatConfig.refinement must be one of {REFINEMENTS}, got {self.refinement!r}")
        if self.branching not in ("fast", "networkx"):
            raise ValueError(f"ConcatConfig.branching must be 'fast' or 'networkx', got {self.branching!r}")
        if self.smooth_ends not in SMOOTH_ENDS:
            raise ValueError(f"ConcatConfig.smooth_ends must be one of {SMOOTH_ENDS}, got {self.smooth_ends!r}")
        if self.knn < 1 or self.upsample_factor < 1:
            raise ValueError(f"ConcatConfig.knn and upsample_factor must be >= 1, got {self.knn}, "
                             f"{self.upsample_factor}")
        if self.min_leftover_segments is not None and self.min_leftover_segments < 1:
            raise ValueError(f"ConcatConfig.min_leftover_segments must be >= 1 or None, "
                             f"got {self.min_leftover_segments}")
        if not 0 < self.resample_step <= 1:
            raise ValueError(f"ConcatConfig.resample_step must be in (0, 1], got {self.resample_step}")

    @classmethod
    def official(cls) -> "ConcatConfig":
        """The official code's behaviour, for comparisons: first-step direction term, one path per mask,
        mirror-padded smoothing."""
        return cls(cost="official", min_leftover_segments=None, smooth_ends="reflect")

    def to_dict(self) -> dict:
        return asdict(self)


PRESETS = {"default": ConcatConfig(), "official": ConcatConfig.official()}


@dataclass(frozen=True)
class MaskReport:
    """What happened to the segments of one confident path mask.

    mask_index:    the mask's row in Prediction.mask_logits.
    n_segments:    segments assigned to it.
    n_filtered:    dropped as redundant near-duplicates.
    n_used:        in its output paths.
    n_paths:       output paths (its longest chain plus promoted leftover chains).
    n_discarded:   in leftover chains too short to become a path.
    n_discarded_chains: how many such chains.
    """

    mask_index: int
    n_segments: int
    n_filtered: int
    n_used: int
    n_paths: int
    n_discarded: int
    n_discarded_chains: int

    @property
    def n_leftover_paths(self) -> int:
        """Paths made from chains other than the mask's longest one."""
        return max(self.n_paths - 1, 0)


@dataclass(frozen=True)
class ConcatResult:
    """paths: ordered spray paths in mm with unit approach vectors.
    report: one MaskReport per mask that won at least one segment, in mask order.
    path_masks: (n_paths,) int, Prediction mask index each path came from.
    """

    paths: Paths
    report: tuple[MaskReport, ...]
    path_masks: np.ndarray

    @property
    def n_discarded(self) -> int:
        return sum(m.n_discarded for m in self.report)

    @property
    def n_filtered(self) -> int:
        return sum(m.n_filtered for m in self.report)

    @property
    def n_leftover_paths(self) -> int:
        return sum(m.n_leftover_paths for m in self.report)

    def to_dict(self) -> dict:
        """JSON-able summary (no arrays) for logs and reports."""
        return {
            "n_paths": self.paths.n_paths,
            "n_filtered": self.n_filtered,
            "n_leftover_paths": self.n_leftover_paths,
            "n_discarded": self.n_discarded,
            "masks": [asdict(m) | {"n_leftover_paths": m.n_leftover_paths} for m in self.report],
        }


def concatenate(prediction: Prediction, config: ConcatConfig = ConcatConfig()) -> ConcatResult:
    """Chain a Prediction's segments into ordered paths (mm, unit approach), with a per-mask report."""
    segments = _check_prediction(prediction)
    labels, mask_of_label = assign_masks(prediction.mask_logits, prediction.confidence_logits,
                                         config.confidence_threshold)
    path_list, path_masks, report = [], [], []
    for label, mask_index in enumerate(mask_of_label):
        members = np.flatnonzero(labels == label)
        segs = segments[members]
        n_filtered = 0
        if config.filter_redundant:
            keep = filter_redundant_segments(segs, config.filter_distance_nu)
            n_filtered = len(segs) - len(keep)
            segs = segs[keep]
        chains, discarded = chain_segments(segs, config)
        for chain in chains:
            poses_nu = refine_chain(segs[chain], config)
            path_list.append(prediction.normalization.poses_to_mm(poses_nu))
            path_masks.append(int(mask_index))
        report.append(MaskReport(
            mask_index=int(mask_index), n_segments=len(members), n_filtered=n_filtered,
            n_used=sum(len(c) for c in chains), n_paths=len(chains),
            n_discarded=sum(len(c) for c in discarded), n_discarded_chains=len(discarded)))
    return ConcatResult(Paths.from_list(path_list), tuple(report), np.array(path_masks, dtype=int))


def assign_masks(mask_logits: np.ndarray, confidence_logits: np.ndarray,
                 confidence_threshold: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Give each segment to its most likely mask among the confident ones (reference 5.1).

    mask_logits (N, K), confidence_logits (N,) -> labels (K,) contiguous 0..n-1 in mask order, and
    mask_of_label (n,) the mask index of each label. With no confident mask every segment goes to mask 0.
    """
    probs = expit(np.asarray(mask_logits, float))
    confident = expit(np.asarray(confidence_logits, float)) >= confidence_threshold
    probs[~confident] = 0.0
    winners = probs.argmax(axis=0)
    mask_of_label, labels = np.unique(winners, return_inverse=True)
    return labels.reshape(-1), mask_of_label


def filter_redundant_segments(segments: np.ndarray, distance_nu: float = 0.1) -> np.ndarray:
    """Indices (sorted) of the segments kept after greedy redundancy filtering (reference 5.2).

    segments (m, lam, 6). The reference repeatedly recomputes all pairwise 24-D L2 distances and drops the
    segment whose nearest other segment is closest, while that distance is within `distance_nu`. The closest
    such segment is always the lower-index member of the closest pair still alive, so sweeping the close pairs
    once in distance order and dropping that member when both are alive gives the same removals.
    """
    m = len(segments)
    flat = segments.reshape(m, -1)
    pairs = cKDTree(flat).query_pairs(distance_nu, output_type="ndarray") if m > 1 else np.zeros((0, 2), int)
    dist = np.linalg.norm(flat[pairs[:, 0]] - flat[pairs[:, 1]], axis=1)
    alive = [True] * m
    for i, j in pairs[np.lexsort((pairs[:, 1], pairs[:, 0], dist))].tolist():
        if alive[i] and alive[j]:
            alive[i] = False
    return np.flatnonzero(alive)


def link_costs(segments: np.ndarray, config: ConcatConfig = ConcatConfig()
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Directed links (src j (E,), dst k (E,), cost (E,)) from the end of segment j to the start of segment k
    (reference 5.3).

    segments (m, lam, 6). cost = |last pose of j - first pose of k|^2 + w^2 |direction_j - start direction_k|^2,
    kept for the `knn` nearest starts of each end when below `max_edge_cost` and j != k.
    """
    m = len(segments)
    w = config.direction_weight
    start_dir = segments[:, 1, :3] - segments[:, 0, :3]
    end_dir = segments[:, -1, :3] - segments[:, -2, :3] if config.cost == "paper" else start_dir
    start_feat = np.concatenate([segments[:, 0], w * start_dir], axis=1)
    end_feat = np.concatenate([segments[:, -1], w * end_dir], axis=1)
    k = min(m, config.knn)
    dist, idx = cKDTree(start_feat).query(end_feat, k=k)
    cost = np.asarray(dist).reshape(m, k) ** 2
    idx = np.asarray(idx).reshape(m, k)
    src = np.repeat(np.arange(m), k)
    ok = (idx.ravel() != src) & (cost.ravel() < config.max_edge_cost)
    return src[ok], idx.ravel()[ok], cost.ravel()[ok]


def chain_segments(segments: np.ndarray, config: ConcatConfig = ConcatConfig()
                   ) -> tuple[list[list[int]], list[list[int]]]:
    """Order one mask's segments into chains: (kept chains, discarded pieces), lists of segment indices.

    segments (m, lam, 6). The minimum branching of the link graph is a forest, cut into chains longest first
    (most segments). The first is the mask's path; the others are spliced into it where the link graph allows
    (`splice_leftovers`), and what fits nowhere becomes its own path when it has at least `min_leftover_segments`
    segments, else it is discarded (all of them when that is None, as the official code does).
    """
    m = len(segments)
    if m == 0:
        return [], []
    src, dst, cost = link_costs(segments, config)
    forest = nx.DiGraph()
    forest.add_nodes_from(range(m))
    if config.branching == "networkx":
        graph = nx.DiGraph()
        graph.add_nodes_from(range(m))
        graph.add_weighted_edges_from(zip(src.tolist(), dst.tolist(), cost.tolist()))
        forest.add_edges_from(minimal_branching(graph).edges())
    else:
        chosen = minimal_branching_edges(m, src, dst, cost)
        forest.add_edges_from(zip(src[chosen].tolist(), dst[chosen].tolist()))
    pieces = []  # the forest cut into chains, longest first
    while forest.number_of_nodes():
        chain = nx.dag_longest_path(forest, weight=None)
        pieces.append(chain)
        forest.remove_nodes_from(chain)
    kept, rest = pieces[:1], pieces[1:]
    minimum = config.min_leftover_segments
    if minimum is None:  # official: one chain per mask
        return kept, [sorted(c) for c in rest]
    if config.splice_leftovers:
        links = dict(zip(zip(src.tolist(), dst.tolist()), cost.tolist()))
        rest = _splice_pieces(kept, rest, links)
    kept += [c for c in rest if len(c) >= minimum]
    return kept, [sorted(c) for c in rest if len(c) < minimum]


def _splice_pieces(kept: list[list[int]], pieces: list[list[int]], links: dict) -> list[list[int]]:
    """Insert pieces into kept chains (in place) wherever both joints are links of the graph; returns the pieces that
    fit nowhere.

    The minimum branching lets a segment feed two successors, e.g. at a raster U-turn, where the next line's start
    can be cheaper to reach than the true successor; the longest chain then skips the detour and the detour is left
    over. Where the chain has u -> v with links u -> piece start and piece end -> v (or the piece fits before the
    chain's start or after its end), the piece goes there, at the least added cost.
    """
    left = list(pieces)
    changed = True
    while changed and left:
        changed = False
        for piece in list(left):
            a, b = piece[0], piece[-1]
            best = None  # (added cost, chain index, insert position)
            for ci, chain in enumerate(kept):
                if (b, chain[0]) in links:
                    best = min(best or (np.inf,), (links[b, chain[0]], ci, 0))
                if (chain[-1], a) in links:
                    best = min(best or (np.inf,), (links[chain[-1], a], ci, len(chain)))
                for i in range(len(chain) - 1):
                    u, v = chain[i], chain[i + 1]
                    if (u, a) in links and (b, v) in links:
                        added = links[u, a] + links[b, v] - links.get((u, v), 0.0)
                        best = min(best or (np.inf,), (added, ci, i + 1))
            if best is not None:
                _, ci, at = best
                kept[ci][at:at] = piece
                left.remove(piece)
                changed = True
    return left


def minimal_branching_edges(n_nodes: int, src: np.ndarray, dst: np.ndarray, cost: np.ndarray) -> np.ndarray:
    """(E,) bool: the edges of the branching that networkx's `minimal_branching` returns, computed fast.

    Same objective as networkx 3.x: weights become w' = 2 max(w) - min(w) + 1 - w (all positive) and the
    branching of largest total w' is taken, so it has as many edges as it can, then low cost. Solved with
    Chu-Liu/Edmonds: a virtual root with a zero-cost edge into every node; every node takes its cheapest
    in-edge; all cycles among those are contracted at once (costs into a cycle reduced by the in-edge they
    would replace) until none is left, then expanded. networkx's pure-Python version takes ~80 ms on a
    60-segment mask and ~37 s on 1266 segments; this takes about a millisecond (tests check both agree).
    """
    src, dst, cost = (np.asarray(x) for x in (src, dst, cost))
    n_edges = len(src)
    if n_edges == 0:
        return np.zeros(0, bool)
    root = n_nodes
    s = np.concatenate([src, np.full(n_nodes, root)]).astype(int)
    d = np.concatenate([dst, np.arange(n_nodes)]).astype(int)
    c = np.concatenate([cost - (2 * cost.max() - cost.min() + 1.0), np.zeros(n_nodes)])
    levels = []
    n = n_nodes + 1
    while True:
        order = np.lexsort((c, d))
        d_sorted = d[order]
        first = np.concatenate([[True], d_sorted[1:] != d_sorted[:-1]])
        best = np.full(n, -1)
        best[d_sorted[first]] = order[first]
        best_edge = np.maximum(best, 0)
        parent = np.where(best >= 0, s[best_edge], np.arange(n))  # the root (last node) points to itself
        label, in_cycle = _contract_cycles(parent)
        in_cycle[n - 1] = False
        if not in_cycle.any():
            chosen = best[best >= 0]
            break
        keep = label[s] != label[d]
        levels.append((d, best, in_cycle, keep))
        c = np.where(in_cycle[d], c - c[best_edge[d]], c)[keep]
        s, d, n = label[s][keep], label[d][keep], int(label.max()) + 1
    for d, best, in_cycle, keep in reversed(levels):
        chosen = np.flatnonzero(keep)[chosen]
        entered = np.zeros(len(in_cycle), bool)
        entered[d[chosen]] = True
        chosen = np.concatenate([chosen, best[in_cycle & ~entered]])
    mask = np.zeros(n_edges + n_nodes, bool)
    mask[chosen] = True
    return mask[:n_edges]


def _contract_cycles(parent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For a graph where node i points to parent[i]: (label (n,) contiguous, one per cycle and per node not on
    a cycle; on_cycle (n,) bool). Pointer doubling: after >= n steps every walk sits on a cycle, and the
    running minimum along the walk names the cycle."""
    n = len(parent)
    jump, smallest, steps = parent.copy(), np.arange(n), 1
    while steps < n:
        smallest = np.minimum(smallest, smallest[jump])
        jump = jump[jump]
        steps *= 2
    on_cycle = np.zeros(n, bool)
    on_cycle[jump] = True
    _, label = np.unique(np.where(on_cycle, smallest, np.arange(n)), return_inverse=True)
    return label.reshape(-1), on_cycle


def refine_chain(segments: np.ndarray, config: ConcatConfig = ConcatConfig()) -> np.ndarray:
    """Ordered segments (c, lam, 6) -> poses (n, 6) of one path, in n.u. (reference 5.4).

    Each segment but the last is cut after its first pose within `overlap_distance_nu` of the next segment's
    first pose; then (refinement "smooth") the poses are resampled at `resample_distance_nu` along an Akima
    interpolant, upsampled and Gaussian-smoothed. Exact consecutive repeats are dropped.
    """
    lam = segments.shape[1]
    close = np.linalg.norm(segments[:-1] - segments[1:, :1], axis=2) < config.overlap_distance_nu
    n_keep = np.append(np.where(close.any(axis=1), close.argmax(axis=1) + 1, lam), lam)
    poses = _drop_repeats(segments[np.arange(lam)[None, :] < n_keep[:, None]])
    if config.refinement == "smooth" and len(poses) >= 2:
        poses = _resample(poses, config.resample_distance_nu, config.resample_step)
        if len(poses) >= 2:
            f = config.upsample_factor
            dense = np.arange((len(poses) - 1) * f + 1) / f
            poses = Akima1DInterpolator(np.arange(len(poses)), poses, axis=0)(dense)
            poses = poses[~np.isnan(poses).any(axis=1)]
            poses = _smooth(poses, config.smooth_sigma, config.smooth_ends)
    return _drop_repeats(poses)


def prediction_from_segments(segments: np.ndarray, segment_path_ids: np.ndarray, normalization: Normalization,
                             n_masks: int | None = None) -> Prediction:
    """A Prediction that is certain of the given segments' grouping, e.g. to concatenate ground truth.

    segments (S, lam, 6) n.u. with 0.25 * approach; segment_path_ids (S,) contiguous 0..n_paths-1.
    Mask logits are +10 for a segment's own path and -10 elsewhere; masks beyond n_paths (up to n_masks)
    get confidence -10.
    """
    segments = np.asarray(segments, float)
    ids = np.asarray(segment_path_ids).astype(int)
    if segments.ndim != 3 or segments.shape[2] != 6 or ids.shape != (len(segments),):
        raise ValueError(f"prediction_from_segments: need segments (S, lam, 6) and ids (S,), got "
                         f"{segments.shape} and {ids.shape}")
    n_paths = len(np.unique(ids))
    if len(ids) and (ids.min() != 0 or ids.max() != n_paths - 1):
        raise ValueError(f"prediction_from_segments: path ids must be contiguous 0..n-1, got {np.unique(ids)}")
    n_masks = n_paths if n_masks is None else n_masks
    if n_masks < n_paths:
        raise ValueError(f"prediction_from_segments: n_masks={n_masks} < {n_paths} paths")
    logits = np.where(np.arange(n_masks)[:, None] == ids[None, :], 10.0, -10.0)
    confidence = np.where(np.arange(n_masks) < n_paths, 10.0, -10.0)
    return Prediction(segments, logits, confidence, normalization)


def _check_prediction(prediction: Prediction) -> np.ndarray:
    segments = np.asarray(prediction.segments, float)
    n, k = np.shape(prediction.mask_logits)
    if segments.ndim != 3 or segments.shape[1] < 2 or segments.shape[2] != 6:
        raise ValueError(f"Prediction.segments must be (K, lam >= 2, 6), got {segments.shape}")
    if k != len(segments) or np.shape(prediction.confidence_logits) != (n,):
        raise ValueError(f"Prediction shapes disagree: segments {segments.shape}, mask_logits {(n, k)}, "
                         f"confidence_logits {np.shape(prediction.confidence_logits)}")
    if n == 0 and k:
        raise ValueError("Prediction has segments but no masks")
    if not np.isfinite(segments).all():
        raise ValueError("Prediction.segments contains NaN or infinite values")
    return segments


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
