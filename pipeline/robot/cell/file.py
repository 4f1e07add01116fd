"""Reading a cell TOML file against its description (ocmg.robot.cell.schema): unknown keys and bad values raise
ValueError naming the file, the table and the key."""
from __future__ import annotations

from pathlib import Path

from ...simulate import GunConfig
from ..model import load_robot, read_toml
from .config import CellConfig
from .parts import MotionConfig, PaintConfig, PresentationConfig, ReachConfig, Station, ToolConfig, TrackConfig
from .schema import MOVED, Key, check_number, default_value, subtables, table_keys, when_text

# The dataclass each dotted CellConfig attribute prefix builds.
_CLASSES = {"tool.gun": GunConfig, "tool": ToolConfig, "track": TrackConfig, "motion": MotionConfig,
            "paint": PaintConfig, "reach": ReachConfig, "presentation": PresentationConfig}


def _fail(source: str, key: str, problem: str):
    raise ValueError(f"{source}: key '{key}': {problem}")


def _numbers(source: str, key: Key, path: str, raw) -> tuple[float, ...]:
    """A vector, range or list of numbers, each checked against the key's bounds."""
    count = {"vector": key.size, "range": 2}.get(key.kind)
    if not isinstance(raw, list) or (len(raw) != count if count else not raw):
        what = f"a list of {count} numbers" if count else "a non-empty list of numbers"
        _fail(source, path, f"must be {what}, got {raw!r}")
    for x in raw:
        problem = check_number(x, key)
        if problem:
            _fail(source, path, problem)
    values = tuple(float(x) for x in raw)
    if key.kind == "range" and not 0 <= values[0] <= values[1]:
        _fail(source, path, f"must be [min, max] with 0 <= min <= max, got {list(values)}")
    if key.nonzero and not any(values):
        _fail(source, path, "must not be the zero vector")
    return values


def _value(source: str, key: Key, path: str, raw):
    """One key's checked value in its Python form."""
    kind = key.kind
    if kind in ("vector", "range", "list"):
        return _numbers(source, key, path, raw)
    if kind == "tables":
        if not isinstance(raw, list) or not raw:
            _fail(source, path, f"needs at least one [[{path}]] table")
        return tuple(Station(**_read_table(source, item, f"{key.path}[]", f"{path}[{i}]"))
                     for i, item in enumerate(raw))
    if kind == "choice" and raw not in key.choices:
        _fail(source, path, "must be " + " or ".join(f'"{c}"' for c in key.choices) + f", got {raw!r}")
    wrong = {"bool": (bool, "true or false"), "text": (str, "a string")}.get(kind)
    if wrong and not isinstance(raw, wrong[0]):
        _fail(source, path, f"must be {wrong[1]}, got {raw!r}")
    if kind == "integer" and (isinstance(raw, bool) or not isinstance(raw, int)):
        _fail(source, path, f"must be an integer, got {raw!r}")
    if kind in ("number", "integer"):
        problem = check_number(raw, key)
        if problem:
            _fail(source, path, problem)
        return float(raw) if kind == "number" else raw
    return raw


def _read_table(source: str, data, table: str, where: str | None = None) -> dict:
    """{CellConfig attribute: value} of the keys given in one table and the tables inside it. where: the table's
    name in messages (a station's index), default `table`."""
    where = table if where is None else where
    if not isinstance(data, dict):
        _fail(source, where, "must be a table")
    keys, inner = table_keys(table), subtables(table)
    values = {}
    for name, raw in data.items():
        path = f"{where}.{name}" if where else name
        if path in MOVED:
            _fail(source, path, MOVED[path])
        if name in inner:
            values.update(_read_table(source, raw, path))
        elif name in keys:
            values[keys[name].attr] = _value(source, keys[name], path, raw)
        else:
            _fail(source, path, f"unknown key (allowed here: {', '.join(sorted(set(keys) | inner))})")
    for name, key in keys.items():
        if key.when is None:
            continue
        other, allowed = key.when
        used = data.get(other, default_value(keys[other])) in allowed
        path = f"{where}.{name}" if where else name
        if name in data and not used:
            _fail(source, path, f"only used with {when_text(key)}")
        if key.required and used and name not in data:
            _fail(source, path, f"required with {when_text(key)}")
    return values


def _build(source: str, values: dict, with_track: bool) -> dict:
    """{dotted attribute: value} -> the CellConfig keyword arguments, each part's dataclass built innermost first."""
    groups: dict[str, dict] = {}
    for attr, value in values.items():
        prefix, _, name = attr.rpartition(".")
        groups.setdefault(prefix, {})[name] = value
    for prefix in sorted(_CLASSES, key=lambda p: -p.count(".")):
        if prefix == "track" and not with_track:
            continue
        try:
            built = _CLASSES[prefix](**groups.pop(prefix, {}))
        except ValueError as err:
            _fail(source, prefix, str(err))
        parent, _, name = prefix.rpartition(".")
        groups.setdefault(parent, {})[name] = built
    return groups[""]


def cell_from_dict(data: dict, source: str = "<cell>", relative_to: Path | None = None) -> CellConfig:
    """Build a CellConfig from the TOML layout of examples/cells/default.toml (described in
    ocmg.robot.cell.schema); unknown keys or bad values raise ValueError naming the source and the key."""
    values = _read_table(source, data, "")
    robot_ref = values.pop("robot_ref", default_value(table_keys("")["robot"]))
    try:
        robot = load_robot(robot_ref, relative_to)
    except (ValueError, FileNotFoundError) as err:
        _fail(source, "robot", str(err))
    if "distance_range_mm" in values and "presentation.axis_xy_mm" in values:
        _fail(source, "part.distance_range_mm", "not used with presentation.axis_xy_mm (the turntable axis fixes "
              "the part's distance from the robot)")
    lim = robot.limits_deg
    for i, h in enumerate(values.get("motion.home_deg", ())):
        if not lim[i, 0] <= h <= lim[i, 1]:
            _fail(source, "motion.home_deg", f"joint {i + 1} = {h} is outside the robot's limits {lim[i]}")
    kw = _build(source, values, "track" in data)
    if kw.get("track") is not None and not kw["track"].min_mm <= kw["track"].max_mm:
        _fail(source, "track.min_mm", "must not exceed track.max_mm")
    paint, speed = kw.get("paint", PaintConfig()), kw.get("motion", MotionConfig()).paint_speed_mm_s
    if not paint.min_speed_mm_s <= speed <= paint.max_speed_mm_s:
        _fail(source, "paint.min_speed_mm_s", f"the paint speed {speed:g} mm/s must lie within min_speed_mm_s "
              f"{paint.min_speed_mm_s:g} .. max_speed_mm_s {paint.max_speed_mm_s:g}")
    return CellConfig(robot=robot, robot_ref=robot_ref, source=source, **kw)


def read_cell_file(path: str | Path) -> tuple[CellConfig, dict]:
    """A cell TOML file -> (the cell, its `[exporters.NAME]` option tables, which belong to the export stage).
    Robot paths inside the file are relative to the file's folder."""
    path = Path(path)
    data = read_toml(path, "cell")
    tables = data.pop("exporters", {})
    if not isinstance(tables, dict):
        raise ValueError(f"{path}: key 'exporters': must be a table of [exporters.NAME] tables")
    return cell_from_dict(data, str(path), path.parent), tables


def load_cell(path: str | Path) -> CellConfig:
    """Read a cell TOML file; its exporter tables are valid there and left to `read_cell_file`'s callers."""
    return read_cell_file(path)[0]
