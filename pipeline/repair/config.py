"""What repair is asked to do (RepairConfig) and what it gives back (Repaired)."""
from __future__ import annotations

from dataclasses import asdict, dataclass

from ..motion import Trajectory
from ..paths import Paths
from ..reach import Reach
from ..simulate import Coverage


@dataclass(frozen=True)
class RepairConfig:
    """target: absolute coverage of the paintable exterior at which repair stops. rounds: at most this many per pass.
    max_paths: at most this many repair paths per round, for the largest patches first. min_visible: a direction is
    tried for a patch when the nozzle sees at least this fraction of the patch's area from it. passes: through the
    cell, at most this many times the rounds run and the program is reached, timed and simulated; a pass after the
    first starts from the paint the timed program lays, where that falls short of the target (the rounds paint
    untimed poses of what a coarse reach finds: an estimate). min_patch_share: a patch smaller than this share of the
    gun's footprint (or than 0.1 % of a small part's paintable area, rounds.PART_SHARE) is left to the neighbouring
    passes' fan, and a candidate is kept only where each of its paths covers that much more area (a short path costs
    an air move and overlap for a few square centimetres).
    path_budget: None, or at most path_budget x the plan's paths (and at least 10) are added over all passes, for
    the largest patches first. Off by default: at 6 x it cost the crate with its 11 taught paths 4 % of coverage
    (96.9 -> 92.6 %), while the two rules above already keep repair compact.
    prune: at the end, the paths whose going leaves at most a min_patch_share patch bare each (and an estimated
    0.2 % of the area in all) are dropped; the program timed again without them is kept where it still covers the
    target or what it covered, less 0.5 % (ocmg.repair.prune, simulate.coverage_floor)."""

    target: float = 0.97
    rounds: int = 5
    max_paths: int = 40
    min_visible: float = 0.5
    passes: int = 2
    min_patch_share: float = 0.1
    path_budget: float | None = None
    prune: bool = True

    def budget(self, plan_paths: int) -> int | None:
        """The repair paths allowed on top of a plan of plan_paths paths (None: no limit)."""
        return None if self.path_budget is None else max(10, int(round(self.path_budget * plan_paths)))

    def __post_init__(self):
        if not 0 < self.target <= 1:
            raise ValueError(f"RepairConfig.target must be in (0, 1], got {self.target}")
        if self.rounds < 1 or self.max_paths < 1 or self.passes < 1:
            raise ValueError("RepairConfig.rounds, max_paths and passes must be >= 1")
        if self.min_patch_share < 0 or (self.path_budget is not None and self.path_budget < 0):
            raise ValueError("RepairConfig.min_patch_share and path_budget must be >= 0")

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Repaired:
    """The plan after repair: paths (simplified, input paths first), their reach, trajectory, problems and
    coverage, and `log`, the JSON-able account (coverage before/after, paths added, rounds, patches left)."""

    paths: Paths
    reached: Reach
    trajectory: Trajectory
    problems: tuple[str, ...]
    coverage: Coverage
    log: dict
