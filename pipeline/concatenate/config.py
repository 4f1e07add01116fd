"""The concatenation's settings: one frozen ConcatConfig, and the named presets that compare algorithms."""
from __future__ import annotations

from dataclasses import asdict, dataclass

COSTS = ("chord", "paper", "official")
CHAININGS = ("assignment", "branching")
REFINEMENTS = ("smooth", "none")
SMOOTH_ENDS = ("fixed", "reflect")


@dataclass(frozen=True)
class ConcatConfig:
    """Every threshold of the concatenation, in normalized units (n.u.) of 6-D poses [xyz, 0.25 * approach].

    The default is built to survive a network's noise; `PRESETS["official"]` is the MaskPlanner code's algorithm
    (reference section 5) and `PRESETS["branching"]` the earlier default (the reference's branching plus leftovers).

    confidence_threshold:  masks whose sigmoid(confidence) is below this get no segments.
    relabel:               a segment none of whose strong link neighbours (any mask) shares its mask is given
                           the mask most of them have (a segment whose mask disagrees with all its neighbours' is
                           more likely mislabelled than a path is broken).
    strong_link_floor / link_noise_factor: a link is strong when its squared cost is below
                           max(strong_link_floor, link_noise_factor * the expected cost of a true link at the
                           segments' estimated noise).
    filter_redundant:      greedily drop segments closer than the filter distance (24-D L2) to another segment
                           of the same mask (the network predicts overlapping copies).
    filter_distance_nu:    that distance (the reference's 0.1), or its floor when filter_noise_factor is set.
    filter_noise_factor:   None: the fixed distance. Else the distance is at least this many times the expected
                           distance of two noisy copies of one segment, sqrt(2 lam 6) * sigma, sigma estimated
                           from the segments' own straightness (noise_sigma_nu), capped at filter_max_nu; and the
                           pair's mean poses must also be within this many times their expected distance
                           sqrt(3 lam) * sigma (times 1 / sqrt(lam)), at least filter_mean_floor_nu (0.05: passes
                           0.05 n.u. apart, as a window frame's concentric loops, are 0.1 apart in 24-D and in
                           sqrt(lam) x mean pose, and must both stay).
    knn:                   each segment end is linked to at most this many nearest segment starts.
    cost:                  the direction term of a link: "chord": each segment's mean step (its chord over
                           lam - 1 steps, which averages the noise of single steps); "paper": the end step of the
                           earlier segment against the start step of the next; "official": bug-compatible, both
                           segments' first steps.
    direction_weight:      weight on the xyz direction vector in the edge feature (its square multiplies the
                           squared direction difference in the cost).
    max_edge_cost:         links with squared cost at or above this are not made.
    chaining:              "assignment": one-to-one assignments of segment ends to segment starts (each segment
                           gets at most one successor and one predecessor, minimum total cost, scipy's
                           linear_sum_assignment), first over the strong links, then joining those chains over
                           the others; a cycle is opened where a link joins it to another chain or cycle, else
                           cut at its dearest link. "branching": the reference's minimum branching, a forest cut
                           into chains longest first.
    branching:             for chaining "branching": "fast", our vectorised Chu-Liu/Edmonds (same result as
                           networkx, ~1 ms); "networkx", its minimal_branching (pure Python, 80 ms to 40 s a mask).
    min_leftover_segments: chains besides a mask's longest one become their own path when they have at least
                           this many segments (with the assignment: held together by strong links), else they are
                           discarded and counted. None: official behaviour, one path per mask, every other chain
                           discarded.
    splice_leftovers:      put leftover chains back into a kept path where both joints are links of the graph.
    overlap_distance_nu:   a segment is cut after its first pose this close to the next segment's first pose.
    refinement:            "smooth": Akima resampling, 5x upsampling and Gaussian smoothing (reference 5.4);
                           "none": overlap removal only (the official `fast_concat`).
    denoise_factor:        None, or smooth the chained poses over this many times the segments' estimated noise
                           sigma (n.u. of path) before resampling (see refine.refine_chain).
    resample_distance_nu:  6-D spacing of the resampling walk.
    resample_step:         pose-index step at which the resampling walk evaluates the Akima interpolant.
    upsample_factor:       poses per resampled pose after upsampling.
    smooth_sigma:          Gaussian smoothing width, in upsampled poses.
    smooth_ends:           "fixed": path ends stay put under smoothing (point reflection; ours);
                           "reflect": scipy's mirror padding as the reference, which shortens each end by
                           about 2 cm on cuboids.
    """

    confidence_threshold: float = 0.5
    relabel: bool = True
    link_noise_factor: float = 6.0
    filter_redundant: bool = True
    filter_distance_nu: float = 0.1
    filter_mean_floor_nu: float = 0.05
    filter_noise_factor: float | None = 1.6
    filter_max_nu: float = 0.25
    knn: int = 20
    cost: str = "chord"
    direction_weight: float = 1.5
    max_edge_cost: float = 0.2
    strong_link_floor: float = 0.025
    chaining: str = "assignment"
    branching: str = "fast"
    min_leftover_segments: int | None = 3
    splice_leftovers: bool = True
    overlap_distance_nu: float = 0.05
    refinement: str = "smooth"
    denoise_factor: float | None = 4.0
    resample_distance_nu: float = 0.1
    resample_step: float = 0.1
    upsample_factor: int = 5
    smooth_sigma: float = 2.0
    smooth_ends: str = "fixed"

    def __post_init__(self):
        for name, allowed in (("cost", COSTS), ("chaining", CHAININGS), ("refinement", REFINEMENTS),
                              ("smooth_ends", SMOOTH_ENDS), ("branching", ("fast", "networkx"))):
            if getattr(self, name) not in allowed:
                raise ValueError(f"ConcatConfig.{name} must be one of {allowed}, got {getattr(self, name)!r}")
        if self.knn < 1 or self.upsample_factor < 1:
            raise ValueError(f"ConcatConfig.knn and upsample_factor must be >= 1, got {self.knn}, "
                             f"{self.upsample_factor}")
        if self.min_leftover_segments is not None and self.min_leftover_segments < 1:
            raise ValueError(f"ConcatConfig.min_leftover_segments must be >= 1 or None, "
                             f"got {self.min_leftover_segments}")
        if not 0 < self.resample_step <= 1:
            raise ValueError(f"ConcatConfig.resample_step must be in (0, 1], got {self.resample_step}")
        if self.filter_noise_factor is not None and not self.filter_noise_factor > 0:
            raise ValueError(f"ConcatConfig.filter_noise_factor must be positive or None, "
                             f"got {self.filter_noise_factor}")

    @classmethod
    def official(cls) -> "ConcatConfig":
        """The official code's behaviour, for comparisons (PRESETS["official"])."""
        return PRESETS["official"]

    def to_dict(self) -> dict:
        return asdict(self)


_REFERENCE = dict(relabel=False, filter_noise_factor=None, knn=5, chaining="branching", denoise_factor=None)
PRESETS = {
    "default": ConcatConfig(),
    # the reference's graph (5.3) with the paper's cost equation, leftover chains spliced or kept (before issue 9)
    "branching": ConcatConfig(cost="paper", **_REFERENCE),
    # the official code: first-step direction term, one path per mask, mirror-padded smoothing
    "official": ConcatConfig(cost="official", min_leftover_segments=None, splice_leftovers=False,
                             smooth_ends="reflect", **_REFERENCE),
}
