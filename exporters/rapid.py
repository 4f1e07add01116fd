r"""ABB RAPID (.mod) for IRC5/OmniCore (robot-cell reference section 1.1).

One main module `<NAME>.mod` holds the gun's `tooldata`, one `wobjdata` per presentation (the part frame at that
turntable index or station, fixed in the world), the `speeddata` and routine `main`, which calls the path routines
in order. The targets (`robtarget`: position in the presentation's work object, quaternion, `confdata` from the IK
branch, external axes: the turntable angle as eax_a and the linear track as eax_b where the cell has them) and the
moves live in routines `<NAME>_R1`, ... of modules `<NAME>_M1.mod`, ... of at most `max_lines` lines each;
confdata is the stroke's (Cycle.config_joints_deg, Cycle.branch), constant within a stroke.
Painting moves are `MoveL`/`TriggL` with `zone` blending (cut to the largest predefined zone within half the
shorter neighbouring move), stop points `fine`, air moves `MoveJ`; routine modules split only between strokes; the
gun switches path-synchronously, on the fly, with `TriggIO` (at the end point of the move arriving at the first or
last sample of a stroke, or the cell's tool.valve_delay_s before it with \Time) on the digital output `signal`.
"""
from __future__ import annotations

import re

import numpy as np
from scipy.spatial.transform import Rotation

from ocmg.plugins import Exporter, Option, int_range, parse_bool

from .cycle import (AIR, EXTERNAL_AXIS, PAINT, clean, comment_text, header_lines, identifier, number,
                    presentation_text, rows_text, split_lines)

# RAPID reserved words (RAPID Overview, "Reserved words"), compared case-insensitively.
RESERVED = frozenset("""ALIAS AND BACKWARD CASE CONNECT CONST DEFAULT DIV DO ELSE ELSEIF ENDFOR ENDFUNC ENDIF ENDMODULE
ENDPROC ENDRECORD ENDTEST ENDTRAP ENDWHILE ERROR EXIT FALSE FOR FROM FUNC GOTO IF INOUT LOCAL MOD MODULE NOSTEPIN NOT
NOVIEW OR PERS PROC RAISE READONLY RECORD RETRY RETURN STEP SYSMODULE TEST THEN TO TRAP TRUE TRYNEXT UNDO VAR VIEWONLY
WHILE WITH XOR""".split())
NAME_LEN = 32            # RAPID identifiers: at most 32 characters
UNUSED_AXIS = "9E+09"
ROUTINE_OVERHEAD = 9     # MODULE, 2 triggdata, blank, PROC, 2 TriggIO, ENDPROC, ENDMODULE
MODULE_MAX_LINES = 5000  # most lines of one routine module (default of max_lines): splits fall between strokes
ZONES_MM = (0, 1, 5, 10, 15, 20, 30, 40, 50, 60, 80, 100, 150, 200)   # RAPID's predefined zonedata zN
_ZONE = re.compile(r"^(fine|z\d+)$")
_SPEED = re.compile(r"^v?(\d+(\.\d+)?)$")


def _zone(value) -> str:
    text = str(value).strip()
    if not _ZONE.match(text):
        raise ValueError(f"a zone is 'fine' or zN (z1, z10, ...), got {value!r}")
    return text


def _speed(value) -> float:
    m = _SPEED.match(str(value).strip())
    if not m or float(m.group(1)) <= 0:
        raise ValueError(f"a speed is vN or N in mm/s (v250, 250), got {value!r}")
    return float(m.group(1))


def _signal(value) -> str:
    text = str(value).strip()
    if not re.match(r"^[A-Za-z][A-Za-z0-9_]{0,31}$", text):
        raise ValueError(f"a signal name is a RAPID identifier, got {value!r}")
    return text


OPTIONS = (
    Option("zone", "z10", "zonedata of the blended moves (fine or zN)", _zone),
    Option("speed", None, "painting TCP speed for every stroke, vN or N mm/s (default: the commanded speeds, "
           "modulated along the strokes)", _speed),
    Option("signal", "doSpray", "digital output that drives the gun (as named in the I/O configuration)", _signal),
    Option("max_lines", MODULE_MAX_LINES, "most lines of one routine module: the program is split between strokes",
           int_range(20)),
    Option("mass_kg", 2.5, "gun mass for the tooldata load", float),
    Option("comments", True, "comment lines at presentations and paths", parse_bool),
)


def _pose(p, R) -> str:
    q = Rotation.from_matrix(R).as_quat()          # x, y, z, w
    q = q if q[3] >= 0 else -q
    return (f"[[{number(p[0], 3)},{number(p[1], 3)},{number(p[2], 3)}],"
            f"[{number(q[3], 8)},{number(q[0], 8)},{number(q[1], 8)},{number(q[2], 8)}]]")


def _extax(values, names) -> str:
    eax = [UNUSED_AXIS] * 6
    for v, name in zip(values, names):
        eax[EXTERNAL_AXIS[name]] = number(v, 3)
    return "[" + ",".join(eax) + "]"


def _zones(zone: str, c) -> list[str]:
    """Per target: fine at stops (and everywhere with zone fine), else the largest predefined zone no larger than
    the option's and than the target's blend_mm (half its shorter move), so that the controller never cuts it."""
    if zone == "fine":
        return ["fine"] * len(c)
    radius = np.minimum(float(zone[1:]), c.blend_mm)
    size = np.asarray(ZONES_MM)[np.searchsorted(ZONES_MM, radius + 1e-9, side="right") - 1]
    return ["fine" if s else f"z{z}" for s, z in zip(c.stop, size)]


def rapid(program, options) -> dict[str, bytes]:
    """Program -> {module file: bytes}: moves with TriggIO on the gun's digital output."""
    c = program.targets
    signal = options["signal"]
    lead = program.cell.tool.valve_delay_s   # switch that long before the point (\Time: seconds before the end point)
    trigger = f"{number(lead, 3)}\\Time" if lead > 0 else "0"

    def move(i, target, speed, zone, wobj):
        if c.gun_on[i] or c.gun_off[i]:
            trigg = "TriggJ" if c.move[i] == AIR else "TriggL"
            return [f"    {trigg} {target},{speed},{'gunOn' if c.gun_on[i] else 'gunOff'},{zone},tGun\\WObj:={wobj};"]
        return [f"    {'MoveJ' if c.move[i] == AIR else 'MoveL'} {target},{speed},{zone},tGun\\WObj:={wobj};"]

    def setup(rng):
        uses = [t for t, on in (("gunOn", c.gun_on), ("gunOff", c.gun_off)) if on[rng.start:rng.stop].any()]
        return ([f"  LOCAL VAR triggdata {t};" for t in uses],
                [f"    TriggIO {t},{trigger}\\DOp:={signal},{int(t == 'gunOn')};" for t in uses])

    return modules(program, options, exporter, move, setup)


def module_name(program) -> str:
    """The main module's name NAME (with PROC main); part k is routine NAME_Rk in module NAME_Mk: modules, routines
    and data share one name space in a RAPID task."""
    return identifier(program.part_name, NAME_LEN - 5, RESERVED | {"main"})


def modules(program, options, writer, move, setup, main_setup=()) -> dict[str, bytes]:
    """The RAPID files of a program: routine modules NAME_M1.mod, ... (robtargets and moves, split between strokes
    within options["max_lines"]) and the main module NAME.mod (tooldata, wobjdata, speeddata, PROC main calling the
    routines after main_setup lines). move(i, target, speed, zone, wobj) -> the move lines of target i;
    setup(range of targets) -> (declaration lines, first lines of the routine) of one routine module."""
    c = program.targets
    cell = program.cell
    name = module_name(program)
    quadrant = np.floor(c.config_joints_deg[:, [0, 3, 5]] / 90.0).astype(int)
    cfx = 4 * c.branch[:, 0] + 2 * c.branch[:, 1] + (c.config_joints_deg[:, 4] < 0)
    zones = _zones(options["zone"], c)
    m = cell.motion
    # one speeddata per programmed paint speed (modulated along the strokes); the speed option sets one for all
    paint = np.full(len(c), float(options["speed"])) if options["speed"] else c.speed_mm_s
    paint_names = {v: f"vPaint{number(v, 0)}" for v in np.unique(paint[c.move == PAINT])}

    q = Rotation.from_matrix(c.rotations).as_quat()                       # x, y, z, w
    q[q[:, 3] < 0] *= -1
    robtargets = rows_text("[%.3f,%.3f,%.3f],[%.8f,%.8f,%.8f,%.8f],[%d,%d,%d,%d]", clean(c.positions_mm, 3),
                           clean(q[:, [3, 0, 1, 2]], 8), quadrant, cfx)
    eax = {key: _extax(key, c.extax_names) for key in set(map(tuple, c.extax))}
    blocks = []                                          # per target: (declaration, body lines)
    for i in range(len(c)):
        target, wobj = f"p{i}", f"wPart{c.presentation[i]}"
        body = []
        if c.change[i] and options["comments"]:
            body.append(f"    ! presentation {c.presentation[i]}: "
                        + presentation_text(cell, int(c.presentation[i]), ("eax_a", "eax_b", "eax_c")))
        if options["comments"] and c.gun_on[i]:
            body.append(f"    ! path {program.trajectory.path_id[c.sample[i]]}")
        sp = paint_names[paint[i]] if c.move[i] == PAINT else ("vApproach", "vAir")[int(c.move[i]) - 1]
        body += move(i, target, sp, zones[i], wobj)
        if c.dwell_s[i] > 0:
            body.append(f"    WaitTime {number(c.dwell_s[i], 3)};")
        blocks.append((f"  LOCAL CONST robtarget {target} := [{robtargets[i]},{eax[tuple(c.extax[i])]}];", body))

    files: dict[str, bytes] = {}
    routine_names = []
    header = [f"  ! {comment_text(line, 200)}" for line in header_lines(
        program, writer, "quaternion [q1, q2, q3, q4] = [w, x, y, z]; confdata [cf1, cf4, cf6, cfx]")]
    for k, rng in enumerate(split_lines([1 + len(b) for _, b in blocks],
                                        options["max_lines"] - ROUTINE_OVERHEAD - len(header), c.stroke_start),
                            start=1):
        rname = f"{name}_R{k}"
        routine_names.append(rname)
        decls, first = setup(rng)
        lines = [f"MODULE {name}_M{k}", *header, *(blocks[i][0] for i in rng), *decls, "", f"  PROC {rname}()",
                 *first, *(line for i in rng for line in blocks[i][1]), "  ENDPROC", "ENDMODULE"]
        files[f"{name}_M{k}.mod"] = ("\n".join(lines) + "\n").encode()

    tool = c.tool
    lines = [f"MODULE {name}", *header, f"  ! {len(routine_names)} routine(s)",
             f"  PERS tooldata tGun := [TRUE,{_pose(tool[:3, 3], tool[:3, :3])},"
             f"[{number(options['mass_kg'], 2)},[0,0,100],[1,0,0,0],0,0,0]];"]
    for p in range(len(c.part_to_base)):
        lines.append(f"  PERS wobjdata wPart{p} := [FALSE,TRUE,\"\","
                     f"{_pose(c.part_to_base[p][:3, 3], c.part_to_base[p][:3, :3])},[[0,0,0],[1,0,0,0]]];")
    for var, v in (*((n, v) for v, n in paint_names.items()), ("vApproach", m.approach_speed_mm_s),
                   ("vAir", m.air_speed_mm_s)):
        lines.append(f"  VAR speeddata {var} := [{number(v, 1)},500,5000,1000];")
    lines += ["", "  PROC main()", *main_setup, *[f"    {r};" for r in routine_names], "  ENDPROC", "ENDMODULE"]
    files[f"{name}.mod"] = ("\n".join(lines) + "\n").encode()
    return files


exporter = Exporter("rapid", "ABB RAPID modules (.mod): tooldata, wobjdata per presentation, robtargets with "
                    "confdata, MoveL/MoveJ/TriggL", rapid, (".mod",), OPTIONS, brands=("abb",),
                    foreign="its confdata is the cell robot's postures, not checked for an ABB arm")
