"""The cell file, described once: every key's table, type, unit, range and when it is used, and the cell field it
fills (whose dataclass default is the key's default: one definition of each value). examples/cells/default.toml
explains what each key does. The reader (ocmg.robot.cell.file) checks a file against it and the README's table of
cell options is generated from it (`options_table`)."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ...simulate import PROFILES
from .config import default_cell
from .parts import Station, TrackConfig


@dataclass(frozen=True)
class Key:
    """One key of the cell file.

    table:  the TOML table it sits in ("" at the top, "presentation.stations[]" in each station's table).
    attr:   the CellConfig attribute it fills, dotted ("motion.paint_speed_mm_s"); in a station's table, the
            Station field.
    kind:   "number", "integer", "bool", "text", "choice" (one of choices), "vector" (size numbers), "range"
            ([min, max] with 0 <= min <= max), "list" (at least one number) or "tables" (one table per item, with
            the keys of table "<table>.<name>[]").
    low, high: inclusive bounds (low_open: low itself excluded). nonzero: a vector that must not be all zeros.
    when:   (key, values): only used when that key of the same table has one of these values; required: must then
            be given.
    unset:  what leaving out a key without a default means.
    """

    table: str
    name: str
    attr: str
    kind: str
    unit: str = ""
    low: float | None = None
    low_open: bool = False
    high: float | None = None
    size: int = 0
    choices: tuple[str, ...] = ()
    nonzero: bool = False
    when: tuple[str, tuple[str, ...]] | None = None
    required: bool = False
    unset: str = ""

    @property
    def path(self) -> str:
        return f"{self.table}.{self.name}" if self.table else self.name


def _number(table: str, name: str, unit: str, low: float | None = None, low_open: bool = False,
            attr: str | None = None) -> Key:
    return Key(table, name, attr or f"{table}.{name}", "number", unit, low=low, low_open=low_open)


def _vector(table: str, name: str, unit: str, size: int, attr: str | None = None, **more) -> Key:
    return Key(table, name, attr or f"{table}.{name}", "vector", unit, size=size, **more)


_FIXED = ("placement", ("fixed",))
_AUTO = ("placement", ("auto",))
_TURNTABLE = ("kind", ("turntable",))
_STATION = "presentation.stations[]"

KEYS: tuple[Key, ...] = (
    Key("", "robot", "robot_ref", "text"),
    Key("part", "placement", "placement", "choice", choices=("auto", "fixed")),
    _vector("part", "position_mm", "mm", 3, "part_position_mm", when=_FIXED, required=True),
    _vector("part", "rotation_deg", "deg", 3, "part_rotation_deg", when=_FIXED),
    Key("part", "height_range_mm", "height_range_mm", "range", "mm", when=_AUTO),
    Key("part", "distance_range_mm", "distance_range_mm", "range", "mm", when=_AUTO),
    Key("part", "hanging", "hanging", "bool"),
    _number("robot_base", "height_mm", "mm", 0.0, attr="base_height_mm"),
    _vector("track", "axis_xy", "", 2, nonzero=True),
    _number("track", "min_mm", "mm"),
    _number("track", "max_mm", "mm"),
    _number("track", "velocity_mm_s", "mm/s", 0.0, True),
    _number("track", "acceleration_mm_s2", "mm/s^2", 0.0, True),
    _number("track", "follow_window_mm", "mm", 0.0, True),
    _vector("tool", "mount_position_mm", "mm", 3),
    _vector("tool", "mount_rotation_deg", "deg", 3),
    Key("tool", "spray_output", "tool.spray_output", "integer", low=0),
    Key("tool", "valve_delay_s", "tool.valve_delay_s", "number", "s", low=0.0, high=0.5),
    _number("tool.gun", "standoff_mm", "mm", 0.0, True),
    _number("tool.gun", "radius_mm", "mm", 0.0, True),
    Key("tool.gun", "radius_along_mm", "tool.gun.radius_along_mm", "number", "mm", low=0.0, low_open=True,
        unset="none: a round cone"),
    Key("tool.gun", "profile", "tool.gun.profile", "choice", choices=PROFILES),
    _number("tool.gun", "beta", "", 0.0, True),
    _number("tool.gun", "gaussian_sigma", "", 0.0, True),
    _number("tool.gun", "flow_um_mm2_s", "um mm^2/s", 0.0),
    Key("tool.gun", "distance_falloff", "tool.gun.distance_falloff", "bool"),
    _number("tool.gun", "near_mm", "mm", 0.0, True),
    _number("tool.gun", "max_range_mm", "mm", 0.0, True),
    _number("motion", "paint_speed_mm_s", "mm/s", 0.0, True),
    _number("motion", "approach_speed_mm_s", "mm/s", 0.0, True),
    _number("motion", "air_speed_mm_s", "mm/s", 0.0, True),
    _number("motion", "cartesian_accel_mm_s2", "mm/s^2", 0.0, True),
    _number("motion", "approach_mm", "mm", 0.0),
    _number("motion", "retract_mm", "mm", 0.0),
    _number("motion", "clearance_mm", "mm", 0.0),
    _number("motion", "overlap_mm", "mm", 0.0),
    _number("motion", "run_in_mm", "mm", 0.0),
    _number("motion", "grid_mm", "mm", 0.0, True),
    _vector("motion", "home_deg", "deg", 6, unset="the robot's home_deg"),  # within the robot's joint limits
    Key("paint", "target_um", "paint.target_um", "number", "um", low=0.0, low_open=True,
        unset="the mean film of passes at the gun's even pitch on a flat face"),
    Key("paint", "tolerance", "paint.tolerance", "number", "", low=0.0, low_open=True, high=0.95),
    Key("paint", "without_run_in", "paint.without_run_in", "choice", choices=("spray", "leave")),
    Key("paint", "modulate", "paint.modulate", "bool"),
    _number("paint", "min_speed_mm_s", "mm/s", 0.0, True),
    _number("paint", "max_speed_mm_s", "mm/s", 0.0, True),
    Key("reach", "roll_samples", "reach.roll_samples", "integer", low=1, high=72),
    _number("reach", "wrist_singularity_deg", "deg", 0.0),
    Key("presentation", "kind", "presentation.kind", "choice", choices=("turntable", "stations", "fixed")),
    Key("presentation", "angles_deg", "presentation.angles_deg", "list", "deg", when=_TURNTABLE),
    _vector("presentation", "axis_xy_mm", "mm", 2, when=_TURNTABLE, unset="none: the part's vertical centre line"),
    Key("presentation", "lifts_mm", "presentation.lifts_mm", "list", "mm", low=0.0, when=_TURNTABLE),
    Key("presentation", "tilts_deg", "presentation.tilts_deg", "list", "deg", low=-90.0, high=90.0, when=_TURNTABLE),
    _number("presentation", "index_time_s", "s", 0.0),
    Key("presentation", "index_by", "presentation.index_by", "choice", choices=("axis", "wait"), when=_TURNTABLE),
    Key("presentation", "stations", "presentation.stations", "tables", when=("kind", ("stations",)), required=True),
    _vector(_STATION, "position_mm", "mm", 3, "position_mm"),
    _vector(_STATION, "rotation_deg", "deg", 3, "rotation_deg"),
)

MOVED = {"tool.standoff_mm": "the stand-off belongs to the gun now: put it in [tool.gun] standoff_mm"}


def table_keys(table: str) -> dict[str, Key]:
    """The keys of one table, by name."""
    return {k.name: k for k in KEYS if k.table == table}


def subtables(table: str) -> set[str]:
    """Names of the tables directly inside `table` ("" for the top level)."""
    prefix = f"{table}." if table else ""
    return {k.table[len(prefix):] for k in KEYS
            if k.table.startswith(prefix) and k.table != table and "." not in k.table[len(prefix):]
            and not k.table.endswith("[]")}


def when_text(key: Key) -> str:
    """The condition under which a key is used, as the file writes it: 'placement = "fixed"'."""
    other, values = key.when
    return f"{other} = " + " or ".join(f'"{v}"' for v in values)


def default_value(key: Key):
    """The key's default: its field's in the built-in cell (the track's with a track), None where there is none."""
    value = Station() if key.table.endswith("[]") else replace(default_cell(), track=TrackConfig())
    for part in key.attr.split("."):
        value = getattr(value, part)
    return value


# ---- the README's table of cell options ------------------------------------------------------------------------

def _text(value) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (int, float)):
        return f"{value:g}"
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_text(v) for v in value) + "]"
    return f'"{value}"' if isinstance(value, str) else str(value)


def range_text(key: Key) -> str:
    """The key's allowed values beyond its type, in words."""
    if key.kind == "range":
        return "0 <= min <= max"
    if key.nonzero:
        return "not all zero"
    if key.low is not None and key.high is not None:
        return f"{_text(key.low)} to {_text(key.high)}"
    if key.low is not None:
        return f"{'>' if key.low_open else '>='} {_text(key.low)}"
    return ""


def key_text(key: Key) -> str:
    """One key as the README's table shows it: `name` = default (unit, type, range, when it is used)."""
    value = default_value(key)
    default = "required" if key.required else key.unset if value is None or value == () else _text(value)
    kinds = {"text": "a built-in robot's name or a robot .toml file", "integer": "integer", "bool": "true / false",
             "choice": " / ".join(f'"{c}"' for c in key.choices), "vector": f"{key.size} numbers",
             "range": "[min, max]", "list": "numbers", "tables": "[[tables]]"}
    notes = [key.unit, kinds.get(key.kind, ""), range_text(key), f"with {when_text(key)}" if key.when else ""]
    notes = ", ".join(n for n in notes if n)
    return f"`{key.name}` = {default}" + (f" ({notes})" if notes else "")


def options_table() -> str:
    """The markdown table of every cell-file key, one row per table: default, unit, type and range (README,
    "Cells and robots")."""
    rows = ["| table | key = default (unit, type, range, when used) |", "|---|---|"]
    tables = dict.fromkeys(k.table for k in KEYS)
    for table in tables:
        name = {"": "(top)", _STATION: "`[[presentation.stations]]`"}.get(table, f"`[{table}]`")
        rows.append(f"| {name} | " + "; ".join(key_text(k) for k in KEYS if k.table == table) + " |")
    return "\n".join(rows) + "\n"


def check_number(value, key: Key) -> str | None:
    """What is wrong with a number for `key` (None: nothing)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return f"must be a number, got {value!r}"
    if key.low is not None and (value <= key.low if key.low_open else value < key.low):
        return f"must be {'>' if key.low_open else '>='} {_text(key.low)}, got {value!r}"
    if key.high is not None and value > key.high:
        return f"must be at most {_text(key.high)}, got {value!r}"
    return None
