"""A Program as the controller exporters see it: the motion targets a controller is given, with the move type,
speed, stop point, blend radius, gun switching, presentation and configuration data of each, plus the helpers every
controller format needs (arm configuration from the IK branch, identifier sanitising, splitting between strokes).

Targets are trajectory samples, thinned (thin.py): every sample where the gun switches, the robot stops, the
presentation or the move kind changes, where the programmed paint speed changes (at most every SPEED_SPACING_MM
along the path), and as few others as keep the dropped samples within the stated tolerances of the exported motion
(painting and approach lines: 0.5 mm, 0.5 deg; air moves: 1 deg per joint), with no move shorter than
thin.MIN_SPACING_MM unless the path needs it. Repeats of one posture (the robot standing still while the part is
re-presented) collapse into one target with a dwell (none where the turntable is a controller axis that the move to
the target turns: [presentation] index_by = "axis"). The move arriving at a target is
  paint     (linear, the commanded paint speed there) between two painting samples, and on linear moves at a
            fixed orientation that are no faster than the paint speed (run-in and run-out on the stroke's line),
  approach  (linear, approach speed) other linear moves at a fixed orientation (approach and retract lines),
  air       (joint move, air speed) everywhere else (joint-space air moves, the way home).
The gun switches on when the robot reaches the first sample of a stroke and off when it reaches its last, on the
fly where the motion has a run-in: the formats with path-synchronous triggers switch there without stopping.
Configuration data comes from one posture and IK branch per stroke (stroke_configuration): it changes only at
joint moves.
"""
from __future__ import annotations

import re
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ocmg.motion.trajectory import SAME_ORIENTATION_RAD

from .thin import thin


PAINT, APPROACH, AIR = 0, 1, 2
_AT_REST_MM_S = 1e-3
CONFIG_ROUND_DIGITS = 2         # configuration joints to 0.01 deg
SPEED_STEP_MM_S = 5.0           # modulated paint speeds are programmed to this step (2 % of 250 mm/s)
SPEED_SPACING_MM = 10.0         # ... and change no closer than this along the path (the sampling grid's step)
# The controller's external axis each cell axis is: 0 = the first (RAPID eax_a, KRL and Fanuc E1), 1 the second...
EXTERNAL_AXIS = {"turntable_deg": 0, "track_mm": 1, "tilt_deg": 2}


@dataclass(frozen=True)
class Cycle:
    """m targets of one program (arrays over targets) and the frames they are given in.

    sample:       (m,) index of the trajectory sample each target is (the first of a run of repeats).
    positions_mm: (m, 3) TCP in the part frame of the target's presentation.
    rotations:    (m, 3, 3) TCP orientation (z = spray direction) in that frame.
    joints_deg:   (m, 6) the IK solution (for configuration data), to 1e-6 deg: a joint at 0 or a multiple of 90
                  deg gives the same quadrant, sign and turn whatever the rounding noise of the IK.
    presentation: (m,) int.
    move:         (m,) PAINT / APPROACH / AIR: the move arriving at the target (target 0: AIR, from anywhere).
    speed_mm_s:   (m,) TCP speed of that move: the commanded paint speed at the target (modulated along a stroke,
                  to SPEED_STEP_MM_S), the cell's approach or air speed.
    stop:         (m,) bool: the robot is at rest at the target (exact stop); else it blends through.
    gun_on:       (m,) bool: the gun switches on on arrival; gun_off: switches off on arrival.
    change:       (m,) bool: the part is re-presented here (robot at home), the presentation of the target.
    dwell_s:      (m,) time the robot stands at the target (the presentation's index time).
    extax:        (m, k) external axis values: turntable degrees and/or linear track mm, per extax_names.
    part_to_base: (P, 4, 4) frame of each presentation in the robot base frame.
    tool:         (4, 4) TCP in the flange frame.
    blend_mm:     (m,) largest blend radius at the target: half its shorter move, 0 at stops (exporters take the
                  smaller of this and their zone option).
    branch:       (m, 3) int IK branch (arm_branch) of the target's stroke, constant within a stroke.
    config_joints_deg: (m, 6) the joints configuration data (quadrants, turns, signs) is read from: one posture per
                  stroke (each joint's mid-range over the stroke, to 0.01 deg), so it never changes inside one.
    """

    sample: np.ndarray
    positions_mm: np.ndarray
    rotations: np.ndarray
    joints_deg: np.ndarray
    presentation: np.ndarray
    move: np.ndarray
    speed_mm_s: np.ndarray
    stop: np.ndarray
    gun_on: np.ndarray
    gun_off: np.ndarray
    change: np.ndarray
    dwell_s: np.ndarray
    extax: np.ndarray
    extax_names: tuple[str, ...]
    part_to_base: np.ndarray
    tool: np.ndarray
    blend_mm: np.ndarray
    branch: np.ndarray
    config_joints_deg: np.ndarray

    def __len__(self) -> int:
        return len(self.sample)

    @property
    def stroke_start(self) -> np.ndarray:
        """(m,) bool: a stroke starts here (a joint move arrives, the gun is off): the only places where a program
        may be split and where configuration data may change."""
        return self.move == AIR


def cycle_of(program) -> Cycle:
    """Program -> Cycle (see the module docstring): the candidate targets (distinct samples), thinned (thin.py),
    with blend radii sized to the spacing and configuration data per stroke."""
    t, cell = program.trajectory, program.cell
    frames = np.asarray(program.part_to_base, float)
    keep, rot, move, stop, gun_on, gun_off, change, dwell = _candidates(t, cell, frames)
    extax, names = _extax(t, cell, keep)
    pres = t.presentation[keep]
    level = np.round(t.commanded_mm_s(cell.motion.paint_speed_mm_s)[keep] / SPEED_STEP_MM_S)  # programmed speeds
    fixed = gun_on | gun_off | stop | change | (dwell > 0)
    fixed[:-1] |= pres[:-1] != pres[1:]
    fixed[1:] |= pres[1:] != pres[:-1]
    fixed |= _speed_changes(t.positions_mm[keep], move, level, fixed)  # a modulated speed changes here
    sel = thin(move, move == AIR, fixed, t.positions_mm[keep], rot, np.c_[t.joints_deg[keep], extax])
    keep, rot, move, stop, gun_on, gun_off, change, dwell, extax, pres, level = (
        x[sel] for x in (keep, rot, move, stop, gun_on, gun_off, change, dwell, extax, pres, level))
    m = cell.motion
    speed = np.array([m.paint_speed_mm_s, m.approach_speed_mm_s, m.air_speed_mm_s])[move]
    speed[move == PAINT] = level[move == PAINT] * SPEED_STEP_MM_S
    pos = t.positions_mm[keep]
    joints = np.round(t.joints_deg[keep], 6) + 0.0                     # (+ 0.0: no negative zeros)
    branch, config = stroke_configuration(cell.robot, joints, move)
    return Cycle(keep, pos, rot, joints, pres, move, speed, stop, gun_on, gun_off, change, dwell, extax, names,
                 frames, cell.flange_to_tcp(), _blend(pos, pres, stop), branch, config)


def _speed_changes(pos_mm: np.ndarray, move: np.ndarray, level: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """(n,) bool: the targets where a painting move's programmed speed level (n,) changes, no closer than
    SPEED_SPACING_MM along the path (pos_mm (n, 3)) to each other or to a fixed (n,) target: a staircase of speeds a
    controller follows, not a target at every 5 mm/s step of an acceleration-limited ramp."""
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pos_mm, axis=0), axis=1))]
    steps = np.flatnonzero(np.r_[False, (move[1:] == PAINT) & (move[:-1] == PAINT) & (level[1:] != level[:-1])])
    fixed_arc = arc[fixed]
    out = np.zeros(len(move), bool)
    last = -np.inf
    for i in steps:
        k = np.searchsorted(fixed_arc, arc[i])
        before = max(last, fixed_arc[k - 1] if k > 0 else -np.inf)
        after = fixed_arc[k] if k < len(fixed_arc) else np.inf
        if arc[i] - before >= SPEED_SPACING_MM and after - arc[i] >= SPEED_SPACING_MM:
            out[i] = True
            last = arc[i]
    return out


def _candidates(t, cell, frames: np.ndarray) -> tuple:
    """The distinct samples (index (m,)) with their orientation in the part frame (m, 3, 3), move kind, stop, gun
    switches, presentation change and dwell (m,) each (the targets before thinning)."""
    n = len(t.time_s)
    base_to_part = np.linalg.inv(frames)[t.presentation]
    rot_part = base_to_part[:, :3, :3] @ t.tcp_pose_base[:, :3, :3]
    # Runs of repeats: same joints, presentation and gun state as the sample before.
    still = np.r_[False, np.abs(np.diff(t.joints_deg, axis=0)).max(1) < 1e-6]
    same = still & np.r_[False, (np.diff(t.presentation) == 0) & (t.spray[1:] == t.spray[:-1])]
    keep = np.flatnonzero(~same)
    last = np.r_[keep[1:] - 1, n - 1]
    # Standing still from the sample before when only the presentation changed there (the wait of an index).
    first = np.where(still[keep], np.maximum(keep - 1, 0), keep)
    dwell = np.round(t.time_s[last] - t.time_s[first], 3)
    change = np.zeros(len(keep), bool)
    change[np.searchsorted(keep, np.flatnonzero(t.presentation_change), side="right") - 1] = True
    pres = cell.presentation
    if pres.kind == "turntable" and pres.index_by == "axis":
        # the move to the next presentation turns the table (an external axis): no wait, unless the lift changes
        lift = pres.lift_mm(t.presentation[keep])
        dwell[change & np.r_[False, lift[1:] == lift[:-1]]] = 0.0

    spray = t.spray[keep]
    prev_spray = np.r_[False, spray[:-1]]
    next_spray = np.r_[spray[1:], False]
    same_path = np.r_[False, t.path_id[keep][1:] == t.path_id[keep][:-1]]
    gun_on = spray & ~(prev_spray & same_path)
    gun_off = spray & ~(next_spray & np.r_[same_path[1:], False])

    rot = rot_part[keep]
    move = np.full(len(keep), AIR)
    rel = np.einsum("nji,njk->nik", rot[:-1], rot[1:])
    angle = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0))
    same_pres = np.diff(t.presentation[keep]) == 0
    # Fastest sampled or commanded TCP speed on the way to each target: a linear move no faster than the paint speed
    # (a run-in or run-out on the stroke's line, coming up to speed before the gun switches) is timed at the paint
    # speed. (The commanded speed: the first sample after a stop, still slow, belongs to the approach it starts.)
    peak = np.maximum(t.speed_mm_s[keep], np.r_[0.0, t.speed_mm_s[last[:-1]]])
    peak = np.maximum(peak, t.commanded_mm_s(cell.motion.paint_speed_mm_s)[keep])
    linear = same_pres & (angle < SAME_ORIENTATION_RAD)
    move[1:][linear] = np.where(peak[1:][linear] <= 1.01 * cell.motion.paint_speed_mm_s, PAINT, APPROACH)
    move[1:][spray[1:] & prev_spray[1:] & same_path[1:]] = PAINT
    stop = (t.speed_mm_s[keep] < _AT_REST_MM_S) | change | (dwell > 0)
    stop[-1] = True
    return keep, rot, move, stop, gun_on, gun_off, change, dwell


def presentation_text(cell, presentation: int, axis_names: tuple[str, ...]) -> str:
    """A comment's words for a presentation, with the controller axes that turn and tilt the part (axis_names: the
    brand's name of each external axis in EXTERNAL_AXIS order, ("eax_a", "eax_b", ...) or ("E1", "E2", ...))."""
    pres = cell.presentation
    axes = [n for n, used in (("turntable_deg", pres.kind == "turntable"), ("tilt_deg", pres.tilting)) if used]
    tag = f" ({', '.join(axis_names[EXTERNAL_AXIS[n]] for n in axes)})" if axes else ""
    return pres.label(presentation) + tag


def _extax(t, cell, keep: np.ndarray) -> tuple[np.ndarray, tuple[str, ...]]:
    """(m, k) external axis values at the samples keep, and their names (turntable_deg, track_mm, tilt_deg; see
    EXTERNAL_AXIS)."""
    names, columns = [], []
    pres = cell.presentation
    if pres.kind == "turntable":
        names.append("turntable_deg")
        columns.append(pres.turntable_deg(t.presentation[keep]))
    if pres.tilting:
        names.append("tilt_deg")
        columns.append(pres.tilt_deg(t.presentation[keep]))
    track = np.asarray(t.track_mm, float)
    if np.any(track != 0.0):
        names.append("track_mm")
        columns.append(track[keep])
    return (np.stack(columns, axis=1) if columns else np.zeros((len(keep), 0))), tuple(names)


def _blend(pos_mm: np.ndarray, presentation: np.ndarray, stop: np.ndarray) -> np.ndarray:
    """(m,) largest blend radius (mm) at each target: half the shorter of its two moves (so neighbouring zones never
    overlap and a controller never cuts them), 0 at stops and at presentation changes. pos_mm (m, 3)."""
    step = np.linalg.norm(np.diff(pos_mm, axis=0), axis=1)
    step[presentation[1:] != presentation[:-1]] = 0.0
    blend = 0.5 * np.minimum(np.r_[0.0, step], np.r_[step, 0.0])
    blend[stop] = 0.0
    return np.round(blend, 3)


# ---- arm configuration -------------------------------------------------------------------------------------------

def arm_branch(robot, joints_deg: np.ndarray) -> np.ndarray:
    """(m, 6) joints -> (m, 3) int [base_back, elbow_down, wrist_flip]: the OPW IK branch each posture is
    (ocmg.robot.opw orders its 8 solutions as 4 * base_back + 2 * elbow_down + wrist_flip), read from the joints with
    the solver's own conventions: the wrist centre behind axis 1 in the arm plane, the elbow angle
    phi = theta3 + psi3 below 0, theta5 below 0."""
    q = np.radians(np.atleast_2d(joints_deg))
    th = q * np.asarray(robot.sign_corrections, float) - np.asarray(robot.offsets_rad)
    k = np.hypot(robot.a2, robot.c3)
    psi3 = np.arctan2(robot.a2, robot.c3)
    reach_x = robot.c2 * np.sin(th[:, 1]) + k * np.sin(th[:, 1] + th[:, 2] + psi3) + robot.a1
    wrap = lambda a: a - 2 * np.pi * np.round(a / (2 * np.pi))  # noqa: E731
    return np.stack([reach_x < 0, wrap(th[:, 2] + psi3) < 0, wrap(th[:, 4]) < 0], axis=1).astype(int)


def stroke_configuration(robot, joints_deg: np.ndarray, move: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(m, 6) joints and (m,) move kinds -> per target the (m, 3) IK branch and (m, 6) configuration joints of its
    stroke. A stroke is a joint move's target and the linear moves after it (approach, painting, retract), so the
    configuration changes only at joint moves: the branch is the stroke's majority branch, the configuration joints
    each joint's mid-range over the stroke rounded to 0.01 deg (CONFIG_ROUND_DIGITS: a joint resting at 0 or 90 deg
    gives one quadrant, sign and turn, whatever the IK's rounding)."""
    if len(move) == 0:
        return np.zeros((0, 3), int), np.zeros((0, 6))
    stroke = np.cumsum(move == AIR) - (move[0] == AIR)         # stroke number of each target, from 0
    starts = np.flatnonzero(np.r_[True, stroke[1:] != stroke[:-1]])
    count = np.diff(np.r_[starts, len(move)])[:, None]
    votes = np.add.reduceat(arm_branch(robot, joints_deg), starts, axis=0)
    branch = (2 * votes > count).astype(int)
    mid = (np.minimum.reduceat(joints_deg, starts, axis=0) + np.maximum.reduceat(joints_deg, starts, axis=0)) / 2
    return branch[stroke], np.round(mid, CONFIG_ROUND_DIGITS)[stroke] + 0.0


def turns(joints_deg: np.ndarray) -> np.ndarray:
    """Turn number of each joint: 0 for -180..180 degrees, 1 for 180..540, -1 for -540..-180 (Fanuc's count)."""
    return np.floor((np.asarray(joints_deg) + 180.0) / 360.0).astype(int)


def stroke_start_index(move: np.ndarray) -> np.ndarray:
    """(m,) index of the joint-move target that starts each target's stroke (0 before the first)."""
    return np.maximum.accumulate(np.where(move == AIR, np.arange(len(move)), 0))


# ---- what a file is ----------------------------------------------------------------------------------------------

def header_lines(program, exporter, orientation: str, units: str = "mm, degrees, seconds") -> list[str]:
    """The lines (without comment markers) that open every controller file: part, ocmg version and settings hash,
    robot and brand (and what foreign_robot left out), tool, frames, orientation convention, units."""
    from ocmg import __version__

    robot, c = program.cell.robot, program.targets
    x, y, z = (number(v, 3) for v in c.tool[:3, 3])
    lines = [f"{comment_text(program.part_name, 60)}: painting program written by ocmg {__version__} "
             f"({len(c)} targets)",
             f"settings sha256 {program.settings_sha256 or 'not recorded'}",
             f"robot {robot.name} ({robot.brand})",
             f"tool: gun TCP at X {x} Y {y} Z {z} mm in the flange frame, its z axis the spray axis",
             f"frames: targets in the part frame; one part frame per presentation ({len(c.part_to_base)}), "
             f"given in the robot base frame",
             f"orientation: {orientation}; units: {units}"]
    if exporter.brands and robot.brand not in exporter.brands:
        lines.append(f"NOT a {'/'.join(exporter.brands).upper()} robot (foreign_robot=true): {exporter.foreign}")
    return lines


# ---- names -------------------------------------------------------------------------------------------------------

def identifier(name: str, max_len: int, reserved: frozenset[str] = frozenset(), upper: bool = False,
               fallback: str = "PART") -> str:
    """A part name as a language identifier: letters, digits and '_' only, starting with a letter, at most max_len
    characters, not a reserved word (compared case-insensitively; a '_P' suffix is added then)."""
    text = re.sub(r"[^A-Za-z0-9_]+", "_", name).strip("_")
    text = re.sub(r"_+", "_", text)
    if not text or not text[0].isalpha():
        text = f"{fallback}_{text}" if text else fallback
    if upper:
        text = text.upper()
    text = text[:max_len].rstrip("_")
    if text.upper() in {r.upper() for r in reserved}:
        text = text[: max_len - 2] + "_P"
    return text


def euler_deg(R: np.ndarray, seq: str) -> np.ndarray:
    """(..., 3, 3) -> (..., 3) Euler angles in degrees (scipy's seq). At gimbal lock scipy warns and sets the third
    angle to 0; the angles still give the same rotation, which is all a controller needs."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return Rotation.from_matrix(R).as_euler(seq, degrees=True)


def comment_text(text: str, max_len: int = 80) -> str:
    """A user-derived string safe inside a one-line comment: printable ASCII only, at most max_len characters."""
    return re.sub(r"[^\x20-\x7e]", "?", text)[:max_len]


def split_lines(lines_per_item: list[int], budget: int, breakable: np.ndarray) -> list[range]:
    """Consecutive ranges of items whose lines add up to at most `budget` each, a new range starting only at an item
    where breakable (m,) is True (Cycle.stroke_start: splits fall between strokes). One empty range when there are
    no items; ValueError when the items from one break to the next alone pass the budget."""
    starts = [i for i in range(1, len(lines_per_item)) if breakable[i]]
    bounds = [0, *starts, len(lines_per_item)]
    out, start, used = [], 0, 0
    for a, b in zip(bounds[:-1], bounds[1:]):
        n = sum(lines_per_item[a:b])
        if n > budget:
            raise ValueError(f"one stroke needs {n} lines, more than the {budget} lines one part may hold")
        if used + n > budget and a > start:
            out.append(range(start, a))
            start, used = a, 0
        used += n
    out.append(range(start, len(lines_per_item)))
    return out


def rows_text(fmt: str, *columns: np.ndarray) -> list[str]:
    """One line of text per row: fmt applied to the row's values of all columns ((m,) or (m, k) each), in one
    C-level % format for the whole table (per-value formatting is what makes exporters slow)."""
    table = np.column_stack([np.asarray(c, float).reshape(len(c), -1) for c in columns])
    if len(table) == 0:
        return []
    return (((fmt + "\x00") * len(table)) % tuple(table.ravel().tolist())).split("\x00")[:-1]


def clean(x: np.ndarray, digits: int) -> np.ndarray:
    """Rounded so that %.{digits}f never prints '-0.000'."""
    return np.round(np.asarray(x, float), digits) + 0.0


def number(x: float, digits: int) -> str:
    """Fixed-point text without '-0.000'."""
    return f"{float(x) + 0.0:.{digits}f}".replace(f"-{0:.{digits}f}", f"{0:.{digits}f}")
