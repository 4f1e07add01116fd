"""KUKA KRL (.src + .dat) for KRC2/KRC4 (robot-cell reference section 1.2), for a cell with a KUKA robot.

`<NAME>.dat` declares the gun TCP and one base frame per presentation (FRAME, mm and A, B, C degrees: rotations
about Z, Y', X'') and every target as E6POS in its presentation's base, with S (status) and T (turn) and the
external axes E1 (turntable degrees) and E2 (linear track mm) where the cell has them.
`<NAME>.src` initialises with `BAS(#INITMOV,0)`, sets $TOOL and $BASE, and moves: `LIN` with `$VEL.CP` in m/s
while painting and approaching (blended with C_DIS at `$APO.CDIS` mm: apo_mm, or half the shorter neighbouring move
where that is less; exact stops without), `PTP` for air moves.
The gun output `$OUT[n]` switches path-synchronously with `TRIGGER WHEN DISTANCE=1 DELAY=-t` (t ms before the end
point of the next motion, the first or last sample of a stroke; t = the cell's tool.valve_delay_s).
A job of more than max_lines .src lines is split between strokes into module pairs `<NAME>_1.src/.dat`, ... (each
declaring its own tool, bases and points) that `<NAME>.src` calls in order.

S and T are read from the joints of the PTP target that starts each stroke (a KRC uses them on PTP moves only and
keeps the posture along LIN moves), so they are constant within a stroke. Status S: bit 0 = wrist centre behind
axis 1 (overhead area), bit 1 = A3 below the stretched-arm angle, bit 2 = A5 <= 0; turn T: bit i set when axis
i + 1 is negative (KUKA's definitions, read with the OPW branches of ocmg.robot.opw: decode_status inverts them).
"""
from __future__ import annotations

import numpy as np

from ocmg.plugins import Exporter, Option, int_range, parse_bool

from .cycle import (AIR, EXTERNAL_AXIS, arm_branch, clean, comment_text, euler_deg, header_lines, identifier,
                    number, presentation_text, rows_text, split_lines, stroke_start_index)

RESERVED = frozenset("""AND ANIN ANOUT B_AND B_NOT B_OR B_EXOR BOOL BRAKE C_DIS C_ORI C_PTP C_VEL CASE CAST_FROM
CAST_TO CHAR CIRC CIRC_REL CONST CONTINUE DEF DEFAULT DEFDAT DEFFCT DELAY DECL DIGIN DISTANCE DO ELSE END ENDDAT
ENDFCT ENDFOR ENDIF ENDLOOP ENDSWITCH ENDWHILE ENUM EXIT EXOR EXT EXTFCT FALSE FOR GLOBAL GOTO HALT IF IMPORT INT
INTERRUPT IS LIN LIN_REL LOOP MAXIMUM MINIMUM NOT OR PRIO PTP PTP_REL PUBLIC PULSE REAL REPEAT RESUME RETURN SEC
SIGNAL STRUC SWITCH THEN TO TRIGGER TRUE UNTIL WAIT WHEN WHILE FRAME POS E6POS AXIS E6AXIS""".split())
NAME_LEN = 24            # KRL names: at most 24 characters
# Most .src lines of one module (default of max_lines): a KRC publishes no hard limit (its program memory is the
# bound), but the smartPAD editor and the advance run stay responsive with modules of a few thousand lines.
MODULE_MAX_LINES = 5000
_SRC_OVERHEAD = 12       # lines of a module besides its moves: header, DEF, $TOOL, $APO, END

OPTIONS = (
    Option("apo_mm", 10.0, "approximation distance $APO.CDIS (mm) of blended LIN moves", float),
    Option("output", None, "digital output $OUT[n] of the gun (default: the cell's tool.spray_output)", int_range(1)),
    Option("ptp_percent", 100, "PTP velocity of air moves, BAS(#VEL_PTP, percent)", int_range(1, 100)),
    Option("max_lines", MODULE_MAX_LINES, "most .src lines of one module: the job is split between strokes",
           int_range(50)),
    Option("comments", True, "comment lines at presentations and paths", parse_bool),
)


def status_turn(robot, joints_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(m, 6) joints -> (m,) status S and (m,) turn T as KUKA defines them (module docstring)."""
    b = arm_branch(robot, joints_deg)
    return b[:, 0] + 2 * b[:, 1] + 4 * b[:, 2], ((np.asarray(joints_deg) < 0) * (1 << np.arange(6))).sum(1)


def _abc(R: np.ndarray) -> np.ndarray:
    """(m, 3, 3) -> (m, 3) A, B, C degrees: R = Rz(A) Ry(B) Rx(C)."""
    return euler_deg(R, "ZYX")


def _frame(p, abc) -> str:
    return (f"X {number(p[0], 3)},Y {number(p[1], 3)},Z {number(p[2], 3)},"
            f"A {number(abc[0], 4)},B {number(abc[1], 4)},C {number(abc[2], 4)}")


def _moves(program, options, out: int, targets: range) -> list[list[str]]:
    """The .src lines of each of the targets (comments, trigger, base, speed and blend where they change, move,
    wait), in a module that starts with them: its first base, speed and blend are set where first needed."""
    c = program.targets
    apo = np.round(np.minimum(options["apo_mm"], c.blend_mm), 1)
    delay = -round(1000 * program.cell.tool.valve_delay_s)        # ms; negative: before the end point
    blocks, base, speed, cdis = [], None, None, float(number(options["apo_mm"], 1))
    for i in targets:
        p, lines = int(c.presentation[i]), []
        if c.change[i] and options["comments"]:
            lines.append(f";presentation {p}: " + presentation_text(program.cell, p, ("E1", "E2", "E3")))
        if base != p:
            lines.append(f"$BASE=BPART{p}")
            base = p
        if c.gun_on[i] and options["comments"]:
            lines.append(f";path {program.trajectory.path_id[c.sample[i]]}")
        if c.gun_on[i] or c.gun_off[i]:
            lines.append(f"TRIGGER WHEN DISTANCE=1 DELAY={delay} DO $OUT[{out}]={'TRUE' if c.gun_on[i] else 'FALSE'}")
        if c.move[i] == AIR:
            lines.append(f"PTP XP{i}" + ("" if c.stop[i] else " C_PTP"))
        else:
            v = c.speed_mm_s[i] / 1000.0
            if speed != v:
                lines.append(f"$VEL.CP={number(v, 4)}")
                speed = v
            if not c.stop[i] and cdis != apo[i]:
                lines.append(f"$APO.CDIS={number(apo[i], 1)}")
                cdis = apo[i]
            lines.append(f"LIN XP{i}" + ("" if c.stop[i] else " C_DIS"))
        if c.dwell_s[i] > 0:
            lines.append(f"WAIT SEC {number(c.dwell_s[i], 3)}")
        blocks.append(lines)
    return blocks


def krl(program, options) -> dict[str, bytes]:
    c = program.targets
    cell = program.cell
    name = identifier(program.part_name, NAME_LEN - 4, RESERVED, upper=True)
    out = options["output"] or cell.tool.spray_output
    foreign = cell.robot.brand != "kuka"
    status, turn = status_turn(cell.robot, c.joints_deg[stroke_start_index(c.move)])
    abc = _abc(c.rotations)
    e = np.zeros((len(c), 6))
    for col, n in enumerate(c.extax_names):
        e[:, EXTERNAL_AXIS[n]] = c.extax[:, col]
    if foreign:     # another arm's S and T would pick a wrong posture: leave them out
        points = rows_text("X %.3f,Y %.3f,Z %.3f,A %.4f,B %.4f,C %.4f,E1 %.3f,E2 %.3f,E3 %.3f,E4 %.3f,E5 %.3f,"
                           "E6 %.3f", clean(c.positions_mm, 3), clean(abc, 4), clean(e, 3))
    else:
        points = rows_text("X %.3f,Y %.3f,Z %.3f,A %.4f,B %.4f,C %.4f,S %d,T %d,E1 %.3f,E2 %.3f,E3 %.3f,E4 %.3f,"
                           "E5 %.3f,E6 %.3f", clean(c.positions_mm, 3), clean(abc, 4), status, turn, clean(e, 3))
    header = [f";{comment_text(line, 200)}" for line in header_lines(
        program, exporter, "A, B, C degrees: R = Rz(A) Ry(B) Rx(C) (Z, Y', X'')")]
    frames = [f"DECL FRAME TGUN={{{_frame(c.tool[:3, 3], _abc(c.tool[None, :3, :3])[0])}}}"]
    frames += [f"DECL FRAME BPART{p}={{{_frame(T[:3, 3], _abc(T[None, :3, :3])[0])}}}"
               for p, T in enumerate(c.part_to_base)]
    init = ["BAS(#INITMOV,0)", f"BAS(#VEL_PTP,{options['ptp_percent']})"]
    # A module's first base, speed and blend take at most 3 lines more than in the one stream the split counts.
    parts = split_lines([len(b) for b in _moves(program, options, out, range(len(c)))],
                        options["max_lines"] - _SRC_OVERHEAD - len(header) - 3, c.stroke_start)

    def module(mod: str, rng: range, first: list[str]) -> dict[str, bytes]:
        src = ["&ACCESS RVP", "&REL 1", f"DEF {mod}( )", *header, *first, "$TOOL=TGUN",
               f"$APO.CDIS={number(options['apo_mm'], 1)}", *(line for b in _moves(program, options, out, rng)
                                                              for line in b), "END"]
        dat = [f"DEFDAT {mod}", *header, *frames, *(f"DECL E6POS XP{i}={{{points[i]}}}" for i in rng), "ENDDAT"]
        return {f"{mod}.src": ("\n".join(src) + "\n").encode(), f"{mod}.dat": ("\n".join(dat) + "\n").encode()}

    if len(parts) == 1:
        return module(name, parts[0], init)
    files: dict[str, bytes] = {}
    for k, rng in enumerate(parts, start=1):
        files.update(module(f"{name}_{k}", rng, []))
    calls = [f"{name}_{k}( )" for k in range(1, len(parts) + 1)]
    files[f"{name}.src"] = ("\n".join(["&ACCESS RVP", "&REL 1", f"DEF {name}( )", *header, *init, *calls, "END"])
                            + "\n").encode()
    files[f"{name}.dat"] = ("\n".join([f"DEFDAT {name}", *header, "ENDDAT"]) + "\n").encode()
    return files


exporter = Exporter("krl", "KUKA KRL program (.src + .dat): E6POS with S/T, LIN/PTP, $VEL.CP, C_DIS, TRIGGER; split "
                    "above max_lines", krl, (".src", ".dat"), OPTIONS, brands=("kuka",),
                    foreign="S and T are left out of every point, so the controller keeps the posture it is in")
