"""Universal Robots URScript (.script) (robot-cell reference section 1.4).

One `def <name>():` program. It sets the gun TCP (`set_tcp`), declares each presentation's part frame as a pose
variable, and moves through every target as `pose_trans(part_p, p[x, y, z, rx, ry, rz])`: metres and an axis-angle
rotation vector in radians, in the part frame. Painting moves are `movep` (process moves: constant tool speed
through the blends), approach moves `movel`, each with the move's speed `v` (m/s), tool acceleration `a` and blend
radius `r` (blend_mm, or half the shorter neighbouring move where that is less, so that blends never overlap; 0 at
stop points), air moves `movej` to the same kind of pose.
The gun switches with `set_standard_digital_out(n, True|False)` after the move reaching the first or last sample
of a stroke, which stops there (r=0: URScript has no path-synchronous output, and a blended move returns early).
External axes do not exist in URScript: a turntable index or station change is a comment and the wait. A job
longer than max_lines is split between strokes into programs `<name>_1`, `<name>_2`, ... (each with the TCP and the
part frames) to run in order.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ocmg.plugins import Exporter, Option, int_range, parse_bool, positive_float

from .cycle import AIR, PAINT, clean, comment_text, header_lines, identifier, number, rows_text, split_lines

RESERVED = frozenset("""and as assert break class continue def del elif else end except exec False finally for from
global if import in is lambda local not or pass print raise return True try while with yield halt thread run join
kill enter_critical exit_critical""".split())
NAME_LEN = 63
SCRIPT_MAX_LINES = 5000  # most lines of one .script (about 0.5 MB; default of max_lines): splits fall between strokes


OPTIONS = (
    Option("blend_mm", 5.0, "blend radius r of blended moves (mm)", float),
    Option("accel_m_s2", 1.2, "tool acceleration a of movel and movep (m/s^2)", positive_float),
    Option("joint_speed_rad_s", 1.05, "joint speed v of movej (rad/s)", positive_float),
    Option("joint_accel_rad_s2", 1.4, "joint acceleration a of movej (rad/s^2)", positive_float),
    Option("output", None, "standard digital output of the gun, 0..7 (default: the cell's tool.spray_output)",
           int_range(0, 7)),
    Option("comments", True, "comment lines at presentations and paths", parse_bool),
    Option("max_lines", SCRIPT_MAX_LINES, "most lines of one script: the job is split between strokes into "
           "programs NAME_1, NAME_2, ... to run in order", int_range(30)),
)


def _pose(p_mm, R) -> str:
    r = Rotation.from_matrix(R).as_rotvec()
    return (f"p[{number(p_mm[0] / 1000.0, 7)}, {number(p_mm[1] / 1000.0, 7)}, {number(p_mm[2] / 1000.0, 7)}, "
            f"{number(r[0], 8)}, {number(r[1], 8)}, {number(r[2], 8)}]")


def urscript(program, options) -> dict[str, bytes]:
    c = program.targets
    cell = program.cell
    name = identifier(program.part_name, NAME_LEN - 4, RESERVED).lower()
    out = cell.tool.spray_output if options["output"] is None else options["output"]
    setup = [*(f"  # {comment_text(line, 200)}" for line in header_lines(
                 program, exporter, "rotation vector [rx, ry, rz] (axis times angle)", "m, radians, seconds")),
             f"  set_tcp({_pose(c.tool[:3, 3], c.tool[:3, :3])})"]
    for p, T in enumerate(c.part_to_base):
        setup.append(f"  part_{p} = {_pose(T[:3, 3], T[:3, :3])}")
    if cell.tool.valve_delay_s > 0:
        setup.append(f"  # tool.valve_delay_s {number(cell.tool.valve_delay_s, 3)} s is not compensated: no "
                     f"path-synchronous output in URScript")
    blocks = _moves(program, options, out)
    parts = split_lines([len(b) for b in blocks], options["max_lines"] - len(setup) - 3, c.stroke_start)
    files = {}
    for k, rng in enumerate(parts, start=1):
        prog = name if len(parts) == 1 else f"{name}_{k}"
        order = [] if len(parts) == 1 else [f"  # part {k} of {len(parts)}: run {name}_1 .. {name}_{len(parts)} "
                                            f"in order"]
        lines = [f"def {prog}():", *setup, *order, *(line for i in rng for line in blocks[i]), "end"]
        files[f"{prog}.script"] = ("\n".join(lines) + "\n").encode()
    return files


def _moves(program, options, out: int) -> list[list[str]]:
    """Per target, its lines: comments, the move, the gun switch after it, the wait."""
    c, cell = program.targets, program.cell
    blend = rows_text("%.4f", clean(np.minimum(options["blend_mm"], c.blend_mm) / 1000.0, 4))
    poses = rows_text("p[%.7f, %.7f, %.7f, %.8f, %.8f, %.8f]", clean(c.positions_mm / 1000.0, 7),
                      clean(Rotation.from_matrix(c.rotations).as_rotvec(), 8))
    movej_args = f"a={number(options['joint_accel_rad_s2'], 3)}, v={number(options['joint_speed_rad_s'], 3)}"
    blocks = []
    for i in range(len(c)):
        p = int(c.presentation[i])
        lines = []
        if c.change[i] and options["comments"]:
            lines.append(f"  # presentation {p}")
        if c.gun_on[i] and options["comments"]:
            lines.append(f"  # path {program.trajectory.path_id[c.sample[i]]}")
        # No path-synchronous I/O in URScript: the robot stops where the gun switches.
        r = "0" if c.stop[i] or c.gun_on[i] or c.gun_off[i] else blend[i]
        target = f"pose_trans(part_{p}, {poses[i]})"
        if c.move[i] == AIR:
            lines.append(f"  movej({target}, {movej_args}, r={r})")
        else:
            fn = "movep" if c.move[i] == PAINT else "movel"
            lines.append(f"  {fn}({target}, a={number(options['accel_m_s2'], 3)}, "
                         f"v={number(c.speed_mm_s[i] / 1000.0, 4)}, r={r})")
        if c.gun_on[i] or c.gun_off[i]:
            lines.append(f"  set_standard_digital_out({out}, {'True' if c.gun_on[i] else 'False'})")
        if c.dwell_s[i] > 0:
            lines.append(f"  sleep({number(c.dwell_s[i], 3)})")
        elif c.change[i] and i > 0:      # a UR controller has no external axis to turn the table with the move
            lines.append(f"  sleep({number(cell.presentation.index_time_s, 3)})  # the positioner indexes to "
                         f"{comment_text(cell.presentation.label(int(c.presentation[i])), 80)}")
        blocks.append(lines)
    return blocks


exporter = Exporter("urscript", "Universal Robots URScript (.script): movep/movel/movej to p[...] poses in m and "
                    "rotation vectors, blend r, set_standard_digital_out", urscript, (".script",), OPTIONS, brands=("ur",),
                    foreign="no UR arm model checks its reach, joint limits or blends: the poses are the cell "
                    "robot's, in that robot's base frame")
