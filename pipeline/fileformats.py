"""PLY and PCD headers checked against the data they promise, and PCD point clouds read.

A header's counts are a file's promise: a PCD that promises 3 points and holds a short line, or a PLY that promises
10^9 faces in a few bytes, is refused here, before a reader allocates for the promise or plans what is left.
Problems are returned as one-line strings (ingest turns them into an IngestError naming the file).
"""
from __future__ import annotations

import numpy as np

PLY_SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2, "uint16": 2,
             "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8}
PCD_TYPES = {("F", 4): "f4", ("F", 8): "f8", ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4", ("I", 8): "i8",
             ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4", ("U", 8): "u8"}
MAX_HEADER_BYTES = 65536


class FormatProblem(ValueError):
    """The file's header or data is malformed; the message says how (without the file name)."""


def _header_lines(data: bytes, end_marker: bytes, what: str) -> tuple[list[str], int]:
    """The header's lines up to and including the line starting with end_marker, and the offset of the data."""
    lines, offset = [], 0
    while True:
        nl = data.find(b"\n", offset, MAX_HEADER_BYTES)
        if nl < 0:
            raise FormatProblem(f"{what} header without its '{end_marker.decode()}' line")
        line = data[offset:nl].rstrip(b"\r").decode("ascii", "replace").strip()
        offset = nl + 1
        lines.append(line)
        if line.split()[:1] == [end_marker.decode()]:
            return lines, offset


def _count(text: str, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise FormatProblem(f"{what} is {text!r}, not a whole number") from None
    if value < 0:
        raise FormatProblem(f"{what} is negative ({value})")
    return value


def check_ply(data: bytes) -> dict[str, int]:
    """A PLY file's element counts {name: count}, after checking that the data after the header can hold them."""
    lines, offset = _header_lines(data, b"end_header", "PLY")
    if lines[0] != "ply" or len(lines) < 2 or lines[1].split()[:1] != ["format"]:
        raise FormatProblem("not a PLY file (its first lines must be 'ply' and 'format ...')")
    fmt = lines[1].split()[1] if len(lines[1].split()) > 1 else ""
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise FormatProblem(f"unknown PLY format {fmt!r}")
    elements: list[list] = []  # [name, count, fixed bytes per item, list count bytes per item]
    for line in lines[2:-1]:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "element" and len(words) == 3:
            elements.append([words[1], _count(words[2], f"the count of element {words[1]!r}"), 0, 0])
        elif words[0] == "property" and elements:
            if len(words) == 5 and words[1] == "list" and words[2] in PLY_SIZES and words[3] in PLY_SIZES:
                elements[-1][3] += PLY_SIZES[words[2]]
            elif len(words) == 3 and words[1] in PLY_SIZES:
                elements[-1][2] += PLY_SIZES[words[1]]
            else:
                raise FormatProblem(f"malformed PLY header line {line[:60]!r}")
        else:
            raise FormatProblem(f"malformed PLY header line {line[:60]!r}")
    counts = {name: count for name, count, _, _ in elements}
    body = len(data) - offset
    if fmt == "ascii":
        rows = sum(1 for row in data[offset:].splitlines() if row.strip())
        promised = sum(counts.values())
        if rows != promised:
            raise FormatProblem(f"the header promises {promised} data lines ({_listing(counts)}), the file holds "
                                f"{rows}")
    else:
        least = sum(count * (fixed + lists) for _, count, fixed, lists in elements)
        exact = all(lists == 0 for _, _, _, lists in elements)
        if body < least or (exact and body != least):
            raise FormatProblem(f"the header promises {_listing(counts)} ({'' if exact else 'at least '}{least} "
                                f"bytes of data), the file holds {body} bytes")
    return counts


def _listing(counts: dict[str, int]) -> str:
    return ", ".join(f"{n} {name}" for name, n in counts.items()) or "nothing"


def read_pcd(data: bytes) -> tuple[np.ndarray | None, int]:
    """A PCD file -> ((n, 3) float points or None for binary_compressed data, the promised point count), after
    checking its header against its data. binary_compressed is only checked here (open3d decompresses it)."""
    lines, offset = _header_lines(data, b"DATA", "PCD")
    header: dict[str, list[str]] = {}
    for line in lines:
        words = line.split()
        if words and not words[0].startswith("#"):
            header[words[0].upper()] = words[1:]
    fields = header.get("FIELDS")
    if not fields or not {"x", "y", "z"} <= set(fields):
        raise FormatProblem("PCD header without the fields x, y and z")
    n_fields = len(fields)
    sizes = [_count(s, "a PCD field size") for s in header.get("SIZE", [])]
    types = [t.upper() for t in header.get("TYPE", [])]
    counts = [_count(c, "a PCD field count") for c in header.get("COUNT", ["1"] * n_fields)]
    if not (len(sizes) == len(types) == len(counts) == n_fields):
        raise FormatProblem(f"PCD header lists {n_fields} fields but {len(sizes)} sizes, {len(types)} types and "
                            f"{len(counts)} counts")
    if any((t, s) not in PCD_TYPES for t, s in zip(types, sizes)) or not 1 <= min(counts) <= max(counts) <= 4096:
        raise FormatProblem("PCD header has an unknown field type or size, or a count outside 1-4096")
    width = _count((header.get("WIDTH") or ["?"])[0], "the PCD WIDTH")
    height = _count((header.get("HEIGHT") or ["1"])[0], "the PCD HEIGHT")
    points = _count((header.get("POINTS") or [str(width * height)])[0], "the PCD POINTS")
    if points != width * height:
        raise FormatProblem(f"PCD header: POINTS {points} is not WIDTH x HEIGHT ({width} x {height})")
    kind = (header["DATA"] or [""])[0].lower()
    body = data[offset:]
    dtype = np.dtype([(f"f{i}", PCD_TYPES[(t, s)], (c,)) for i, (t, s, c) in enumerate(zip(types, sizes, counts))])
    xyz = [fields.index(axis) for axis in "xyz"]
    if kind == "ascii":
        rows = [row.split() for row in body.splitlines() if row.strip()]
        if len(rows) != points:
            raise FormatProblem(f"the PCD header promises {points} points, the file holds {len(rows)} data lines")
        per_row = sum(counts)
        if any(len(r) != per_row for r in rows):
            bad = next(i for i, r in enumerate(rows) if len(r) != per_row)
            raise FormatProblem(f"PCD data line {bad + 1} has {len(rows[bad])} values, the header promises "
                                f"{per_row}")
        starts = np.cumsum([0] + counts)[:-1]
        try:
            table = np.array(rows, dtype=float).reshape(points, per_row)
        except ValueError:
            raise FormatProblem("PCD data holds a value that is not a number") from None
        return table[:, starts[xyz]], points
    if kind == "binary":
        if len(body) != points * dtype.itemsize:
            raise FormatProblem(f"the PCD header promises {points} points of {dtype.itemsize} bytes, the file "
                                f"holds {len(body)} bytes of data")
        table = np.frombuffer(body, dtype=dtype, count=points)
        return np.stack([table[f"f{i}"][:, 0].astype(float) for i in xyz], axis=1), points
    if kind == "binary_compressed":
        if len(body) < 8:
            raise FormatProblem("binary_compressed PCD without its size header")
        packed, unpacked = np.frombuffer(body[:8], "<u4")
        if unpacked != points * dtype.itemsize or packed > len(body) - 8:
            raise FormatProblem(f"the PCD header promises {points} points ({points * dtype.itemsize} bytes), the "
                                f"compressed data says {unpacked} bytes in {packed} of the file's {len(body) - 8}")
        return None, points
    raise FormatProblem(f"unknown PCD DATA kind {kind!r} (ascii, binary or binary_compressed)")
