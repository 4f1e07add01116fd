"""When the gun sprays within a timed painting move: over the piece, and only where the TCP is at the commanded speed.

A gun left on while the TCP slows (into a raster turn, at the end of a stroke, where the joints cannot keep up)
lays a heavy spot, so the gun is switched off wherever the speed falls below PAINT_SPEED_SHARE of the commanded
paint speed and on again once it is back. The commanded speed is the paint speed, or the modulated one
(ocmg.modulate), lowered on straight stretches where the joints hold the TCP slower (retime commands what they do
there, down to [paint] min_speed_mm_s, so the gun stays on). Where a piece's run-in or run-out is too short for
the TCP to reach paint speed (the part or the robot's limits cut it), the cell's paint.without_run_in may keep the
gun on there.
Every switch is a sample of its own (found to 0.1 ms), so the simulation and the exported programs switch exactly
there.
"""
from __future__ import annotations

import numpy as np

PAINT_SPEED_SHARE = 0.985   # sprayed samples are within 1.5 % of the paint speed
MIN_SPRAY_S = 0.1           # a burst shorter than this is not sprayed (a valve needs about that to open and close)
_FINE = 8                   # speed evaluated this many times per sample step to find where it crosses the floor
_BISECT = 12                # halvings of a fine step: 1/(8 * 4096) of a 0.04 s step is about 1 us
UNSPRAYED_MM = 2.0          # a piece's end left unsprayed by more than this is reported
CORNER_DEG = 20.0           # a gap in the spray where the path turns less than this is on a straight stretch


def spray_windows(speed_at, on_s: float, off_s: float, floor_mm_s: float, dt_s: float) -> list[tuple[float, float]]:
    """The time windows (start, end) within the piece [on_s, off_s] during which the TCP moves at floor_mm_s or
    faster, each at least MIN_SPRAY_S long. speed_at: t (n,) -> TCP speed (n,) mm/s."""
    if off_s <= on_s:
        return []
    fine = np.linspace(on_s, off_s, max(2, int(np.ceil((off_s - on_s) * _FINE / dt_s)) + 1))
    fast = speed_at(fine) >= floor_mm_s
    edges = np.flatnonzero(fast[1:] != fast[:-1])
    lo, hi = fine[edges], fine[edges + 1]
    rising = ~fast[edges]
    for _ in range(_BISECT):  # all crossings at once: keep the half in which the speed crosses the floor
        mid = (lo + hi) / 2
        above = speed_at(mid) >= floor_mm_s
        crossed = above == rising   # rising: the speed is up at mid, so the crossing lies before it
        hi, lo = np.where(crossed, mid, hi), np.where(crossed, lo, mid)
    cross = np.where(rising, hi, lo)   # the sample on the fast side of each crossing
    starts = np.r_[on_s if fast[0] else [], cross[rising]]
    ends = np.r_[cross[~rising], off_s if fast[-1] else []]
    return [(float(a), float(b)) for a, b in zip(starts, ends) if b - a >= MIN_SPRAY_S]


def open_ends(windows: list[tuple[float, float]], on_s: float, off_s: float, at_start: bool,
              at_end: bool) -> list[tuple[float, float]]:
    """The windows with the gun on from the piece's first sample (at_start) and to its last (at_end) whatever the
    speed there: a piece whose run-in or run-out had no room. A piece that never reaches paint speed is sprayed
    whole when either end had none. Windows shorter than MIN_SPRAY_S still drop."""
    if not (at_start or at_end):
        return windows
    out = list(windows) or [(on_s, off_s)]
    if at_start:
        out[0] = (on_s, out[0][1])
    if at_end:
        out[-1] = (out[-1][0], off_s)
    return [(a, b) for a, b in out if b - a >= MIN_SPRAY_S]


def travel_mm(xyz_at, a_s: float, b_s: float) -> float:
    """TCP travel (mm) between times a_s and b_s. xyz_at: t (n,) -> TCP positions (n, 3) mm."""
    return float(np.linalg.norm(np.diff(xyz_at(np.linspace(a_s, b_s, 21)), axis=0), axis=1).sum()) if b_s > a_s else 0.0


def sample_times(duration_s: float, dt_s: float, windows: list[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """Sample times (k,) from 0 to duration_s at most dt_s apart, with a sample on every switch time and one inside
    every gap between windows, and the gun state per sample (k,) bool (on from a window's start to its end)."""
    n = max(1, int(np.ceil(duration_s / dt_s)))
    ts = np.linspace(0.0, duration_s, n + 1) if duration_s > 0 else np.zeros(1)
    switches = np.array([t for w in windows for t in w])
    gaps = [(b + a2) / 2 for (_, b), (a2, _) in zip(windows[:-1], windows[1:])]
    if len(switches):
        # a sample within 1 ms of a switch moves onto it where its steps stay <= dt, else the switch is added
        near = np.abs(ts[:, None] - switches[None, :]).argmin(axis=0)
        close = np.abs(ts[near] - switches) < 1e-3
        inner = (near > 0) & (near < len(ts) - 1)
        movable = close & ((~inner) | ((switches - ts[np.maximum(near - 1, 0)] <= dt_s)
                                       & (ts[np.minimum(near + 1, len(ts) - 1)] - switches <= dt_s)))
        movable &= inner & (np.bincount(near, minlength=len(ts))[near] == 1)  # one switch per moved sample
        ts[near[movable]] = switches[movable]
        ts = np.unique(np.r_[ts, switches[~movable], gaps])
    spray = np.zeros(len(ts), bool)
    for a, b in windows:
        spray |= (ts >= a - 1e-9) & (ts <= b + 1e-9)
    for g in gaps:   # the gap's own sample is off, so the steps around it are not sprayed
        spray[int(np.argmin(np.abs(ts - g)))] = False
    return ts, spray


def unsprayed_ends_mm(xyz_at, on_s: float, off_s: float, windows: list[tuple[float, float]]) -> tuple[float, float]:
    """TCP travel (mm) at the piece's start and end that the gun leaves unsprayed because the TCP is not yet (or no
    longer) at paint speed there: the run-in or run-out is too short. xyz_at: t (n,) -> TCP positions (n, 3) mm."""
    if not windows:
        return travel_mm(xyz_at, on_s, off_s), 0.0
    return travel_mm(xyz_at, on_s, windows[0][0]), travel_mm(xyz_at, windows[-1][1], off_s)


def speed_notes(moves, chunks: list[dict]) -> list[str]:
    """Problems where the paint-speed rule shows: pieces never sprayed, ends sprayed below paint speed (no room for
    a run-in; paint.without_run_in), ends left unsprayed (more than UNSPRAYED_MM), and gun-off gaps on straight
    stretches. moves: with .paint and .path_id; chunks: their timings (_timed)."""
    notes = []
    for mv, c in zip(moves, chunks):
        start, end = c.get("unsprayed_ends_mm", (0.0, 0.0))
        if mv.paint is not None and not c["spray"].any() and c["duration"] > 0:
            notes.append(f"path {mv.path_id}: a piece of {start:.0f} mm is not sprayed: the TCP never reaches paint "
                         "speed on it (too short, or the robot's joints hold it slower)")
            continue
        for where, run_mm in zip(("start", "end"), c.get("open_ends_mm", ())):
            if run_mm is not None:
                notes.append(f"path {mv.path_id}: the piece's {where} is sprayed while the TCP is below paint speed "
                             f"(a heavier film there): the part or the robot's limits leave {run_mm:.0f} mm of run-"
                             f"{'in' if where == 'start' else 'out'}")
        for where, mm in (("start", start), ("end", end)):
            if mm > UNSPRAYED_MM:
                notes.append(f"path {mv.path_id}: the piece's {where} ({mm:.0f} mm) is not sprayed: the TCP is not "
                             "at paint speed there (the run-in or run-out is too short)")
        if mv.paint is not None:
            notes += [f"path {mv.path_id}: the gun is off for {mm:.0f} mm on a straight stretch: the robot's joints "
                      "hold the TCP below paint speed there" for mm in straight_gaps_mm(c["xyz"], c["spray"])]
    return notes


def straight_gaps_mm(xyz: np.ndarray, spray: np.ndarray) -> list[float]:
    """TCP travel (mm) of each gap between two sprayed stretches of one move where the path runs on straight (turns
    less than CORNER_DEG across it): the gun went off for the robot, not for a corner. xyz: (k, 3) mm samples;
    spray: (k,) bool."""
    return [float(np.linalg.norm(np.diff(xyz[a - 1:b + 1], axis=0), axis=1).sum())
            for a, b in straight_runs(xyz, ~np.asarray(spray, bool))]


def straight_runs(xyz: np.ndarray, inside: np.ndarray) -> list[tuple[int, int]]:
    """The runs [a, b) of samples with inside (k,) bool, neither at an end of the samples xyz (k, 3), across which
    the path turns less than CORNER_DEG (the step into the run against the step out of it)."""
    inside = np.asarray(inside, bool)
    edges = np.flatnonzero(np.diff(np.r_[False, inside, False].astype(int)))
    out = []
    for a, b in zip(edges[::2], edges[1::2]):
        if a < 2 or b + 1 >= len(xyz):
            continue
        before, after = xyz[a - 1] - xyz[a - 2], xyz[b + 1] - xyz[b]
        norms = np.linalg.norm(before) * np.linalg.norm(after)
        if norms > 0 and np.dot(before, after) / norms >= np.cos(np.radians(CORNER_DEG)):
            out.append((int(a), int(b)))
    return out
