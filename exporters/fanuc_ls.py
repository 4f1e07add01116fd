"""Fanuc TP programs in ASCII form (.ls) for R-30iA/iB (robot-cell reference section 1.3).

Each program has `/PROG`, `/ATTR`, `/MN` (numbered lines) and `/POS`. Positions are Cartesian in the user frame
of their presentation (`UF : p + 1`; the frames' values, the part frame in the robot's world, are listed as
comments at the top of the main program, to be taught as UFRAME[p + 1]) with the gun tool `UT : 1`, `CONFIG` from
the stroke's IK branch and posture ('F/N U/D T/B, turn1, turn4, turn6', constant within a stroke), W, P, R degrees
(fixed X, Y, Z) and the external axes E1 (turntable degrees) and E2 (linear track mm) where the cell has them.
Painting and approach moves are `L P[i] <v>mm/sec CNT<n>`, air moves `J P[i] <pct>% CNT<n>`, stop points `FINE`;
the gun switches path-synchronously with the TIME BEFORE option `TB <t>sec,DO[n]=ON` / `OFF` (t: the cell's
tool.valve_delay_s, `.00` without one) on the move that reaches the first or last sample of a stroke, or with gun =
painttool by PaintTool's `Gun=ON` / `Gun=OFF` motion option there. Where a program would pass `max_lines` /MN lines,
the job is split between strokes into programs `<NAME>_1`, `<NAME>_2`, ... that the main program `<NAME>` CALLs in
order.
"""
from __future__ import annotations

import numpy as np

from ocmg.plugins import Exporter, Option, int_range, one_of, parse_bool

from .cycle import (AIR, EXTERNAL_AXIS, clean, comment_text, euler_deg, header_lines, identifier, number, rows_text,
                    split_lines, turns)

RESERVED = frozenset("""CALL END IF JMP LBL PAUSE ABORT WAIT SELECT ELSE FOR ENDFOR DO DI RO RI AO AI GO GI UO UI SO SI
R PR P SKIP OFFSET TOOL_OFFSET PTH CNT FINE ON OFF AND OR NOT MOD DIV TIMER UFRAME UTOOL""".split())
NAME_LEN = 36            # program names on R-30iB (older controllers: 8)
PROGRAM_MAX_LINES = 5000  # most /MN lines of one program (default of max_lines; ~32,000 claimed, unverified)
DATE = "DATE 00-01-01  TIME 00:00:00"     # fixed: the same job always gives the same bytes


OPTIONS = (
    Option("cnt", 50, "CNT value (0..100) of blended moves", int_range(0, 100)),
    Option("max_lines", PROGRAM_MAX_LINES, "most /MN lines of one program: the job is split between strokes",
           int_range(20)),
    Option("output", None, "digital output DO[n] of the gun (default: the cell's tool.spray_output)", int_range(1)),
    Option("joint_percent", 100, "speed of air (J) moves in percent", int_range(1, 100)),
    Option("comments", True, "comment lines at presentations and paths", parse_bool),
    Option("gun", "do", "how the gun switches: do (TB <valve delay>sec,DO[n]=ON/OFF on the move) or painttool "
           "(PaintTool's Gun=ON/Gun=OFF motion option at the point; the valve delay goes into PaintTool's gun timing)",
           one_of(("do", "painttool"))),
)


def _config(branch: np.ndarray, joints: np.ndarray) -> list[str]:
    t = turns(joints[:, [0, 3, 5]])
    flip = np.where(joints[:, 4] < 0, "F", "N")
    up = np.where(branch[:, 1] == 0, "U", "D")
    front = np.where(branch[:, 0] == 0, "T", "B")
    return [f"'{f} {u} {b}, {a}, {d}, {e}'" for f, u, b, (a, d, e) in zip(flip, up, front, t.tolist())]


def _switch(gun: str, lead: str, output: int, on: bool) -> str:
    """The motion option that switches the gun at a move's point: TIME BEFORE on a digital output, or PaintTool's."""
    state = "ON" if on else "OFF"
    return f" Gun={state}" if gun == "painttool" else f" TB {lead}sec,DO[{output}]={state}"


def _frame_notes(c) -> list[str]:
    """Comment lines with the gun TCP (UTOOL[1]) and each presentation's user frame (UFRAME[p + 1]) to teach."""
    notes = []
    for what, T in [("UTOOL[1] gun TCP", c.tool)] + [(f"UFRAME[{p + 1}] part at presentation {p}", T)
                                                      for p, T in enumerate(c.part_to_base)]:
        a = euler_deg(T[:3, :3], "xyz")
        notes.append(f"! {what}: X {number(T[0, 3], 3)} Y {number(T[1, 3], 3)} Z {number(T[2, 3], 3)} "
                     f"W {number(a[0], 4)} P {number(a[1], 4)} R {number(a[2], 4)} ;")
    return notes


def _header(name: str, comment: str, n_lines: int) -> list[str]:
    return [f"/PROG  {name}", "/ATTR", "OWNER\t\t= MNEDITOR;", f"COMMENT\t\t= \"{comment[:16]}\";",
            "PROG_SIZE\t= 0;", f"CREATE\t\t= {DATE};", f"MODIFIED\t= {DATE};", "FILE_NAME\t= ;", "VERSION\t\t= 0;",
            f"LINE_COUNT\t= {n_lines};", "MEMORY_SIZE\t= 0;", "PROTECT\t\t= READ_WRITE;",
            "TCD:  STACK_SIZE\t= 0,", "      TASK_PRIORITY\t= 50,", "      TIME_SLICE\t= 0,",
            "      BUSY_LAMP_OFF\t= 0,", "      ABORT_REQUEST\t= 0,", "      PAUSE_REQUEST\t= 0;",
            "DEFAULT_GROUP\t= 1,*,*,*,*;", "CONTROL_CODE\t= 00000000 00000000;"]


def _program(name: str, body: list[str], positions: list[str]) -> bytes:
    lines = _header(name, "ocmg", len(body)) + ["/MN"]
    lines += [f"{k:4d}:  {b}" if not b.startswith(("L ", "J ")) else f"{k:4d}:{b}" for k, b in
              enumerate(body, start=1)]
    lines += ["/POS", *positions, "/END"]
    return ("\n".join(lines) + "\n").encode()


def fanuc_ls(program, options) -> dict[str, bytes]:
    c = program.targets
    cell = program.cell
    name = identifier(program.part_name, NAME_LEN - 4, RESERVED, upper=True)
    out = options["output"] or cell.tool.spray_output
    config = _config(c.branch, c.config_joints_deg)
    wpr = euler_deg(c.rotations, "xyz")      # W about X, P about Y, R about Z

    coords = rows_text("\tX = %.3f mm,\tY = %.3f mm,\tZ = %.3f mm,\n\tW = %.4f deg,\tP = %.4f deg,\tR = %.4f deg",
                       clean(c.positions_mm, 3), clean(wpr, 4))
    extra = [""] * len(c)
    for col, n in enumerate(c.extax_names):
        axis = rows_text(f",\n\tE{EXTERNAL_AXIS[n] + 1} = %.3f {n.rsplit('_', 1)[1]}", clean(c.extax[:, col], 3))
        extra = [x + t for x, t in zip(extra, axis)]

    def position(k: int, i: int) -> str:
        return (f"P[{k}]{{\n   GP1:\n\tUF : {int(c.presentation[i]) + 1}, UT : 1,\t\tCONFIG : {config[i]},\n"
                f"{coords[i]}{extra[i]}\n}};")

    header = [f"! {comment_text(line, 200).replace(';', ',')} ;" for line in header_lines(
        program, exporter, "W, P, R degrees about the fixed X, Y, Z axes; CONFIG 'F/N U/D T/B, turn J1, J4, J6'")]
    if options["gun"] == "painttool":
        header.append(f"! gun: PaintTool Gun=ON/OFF at the points, set its on/off anticipation to the valve delay "
                      f"{number(cell.tool.valve_delay_s, 3)} s ;")
    notes = header + _frame_notes(c)
    lead = number(cell.tool.valve_delay_s, 2).removeprefix("0")     # TB .05sec
    comments = options["comments"]
    new_frame = np.r_[True, np.diff(c.presentation) != 0]
    lines_of = (1 + (c.change & comments) + (c.gun_on & comments) + new_frame + (c.dwell_s > 0)).tolist()
    # Every program starts with UTOOL_NUM and UFRAME_NUM; the main one also lists the frames.
    parts = split_lines(lines_of, options["max_lines"] - 2 - len(notes), c.stroke_start)
    sub_header = header if len(parts) > 1 else []
    programs: list[tuple[str, list[str], list[str]]] = []
    for part_no, rng in enumerate(parts, start=1):
        sub = name if len(parts) == 1 else f"{name}_{part_no}"
        body, positions = [*sub_header, "UTOOL_NUM=1 ;"], []
        frame = None
        for k, i in enumerate(rng, start=1):
            p = int(c.presentation[i])
            if c.change[i] and options["comments"]:
                body.append(f"! presentation {p} ;")
            if c.gun_on[i] and options["comments"]:
                body.append(f"! path {program.trajectory.path_id[c.sample[i]]} ;")
            if frame != p:
                body.append(f"UFRAME_NUM={p + 1} ;")
                frame = p
            term = "FINE" if c.stop[i] else f"CNT{options['cnt']}"
            # TIME BEFORE the valve delay: the output switches that long before the point, also in a CNT corner.
            tb = (_switch(options["gun"], lead, out, bool(c.gun_on[i])) if c.gun_on[i] or c.gun_off[i] else "")
            if c.move[i] == AIR:
                body.append(f"J P[{k}] {options['joint_percent']}% {term}{tb} ;")
            else:
                body.append(f"L P[{k}] {number(c.speed_mm_s[i], 0)}mm/sec {term}{tb} ;")
            if c.dwell_s[i] > 0:
                body.append(f"WAIT {number(c.dwell_s[i], 2)}(sec) ;")
            positions.append(position(k, i))
        programs.append((sub, body, positions))

    if len(programs) == 1:
        sub, body, positions = programs[0]
        return {f"{name}.ls": _program(name, notes + body, positions)}
    files = {f"{sub}.ls": _program(sub, body, positions) for sub, body, positions in programs}
    files[f"{name}.ls"] = _program(name, notes + [f"CALL {sub} ;" for sub, _, _ in programs], [])
    return files


exporter = Exporter("fanuc-ls", "Fanuc TP programs in ASCII (.ls): /MN with L P[i] mm/sec CNT, /POS with UF, UT, "
                    "CONFIG; split above max_lines", fanuc_ls, (".ls",), OPTIONS, brands=("fanuc",),
                    foreign="CONFIG and turn numbers are the cell robot's postures, not checked for a Fanuc arm")
