"""Read point clouds from PLY files.

>>> points = read_points("data/point_clouds/CUT/cut_1.ply")   # (N, 3) float32

Handles the three PLY formats (``ascii``, ``binary_little_endian``, ``binary_big_endian``),
any number of extra elements before or after the vertices (PCL writes a ``camera`` element,
VCGLIB a ``face`` element) and extra vertex properties (colour, alpha, normals). Only the
``x``, ``y``, ``z`` vertex properties are returned. Anything that is not a well-formed, complete,
finite cloud raises :class:`~toolsub.errors.DataFormatError` naming the file and the problem;
the body must hold exactly what the header declares (no record missing, none left over).

Coordinates are returned as float32. A cloud lying far from the origin compared with its size
(a scan in world or UTM coordinates) would lose its shape in that cast, so such a cloud is
returned centred: its bounding-box centre, computed in float64, is subtracted first (the
shape features do not depend on where a cloud lies). When the file's own precision already
blurs the shape, a :class:`PrecisionWarning` says so. The limits on headers, elements and
vertices are in :mod:`toolsub.io.limits`.
"""

from __future__ import annotations

import io
import mmap
import os
import re
import stat
import warnings
from dataclasses import dataclass

import numpy as np

from toolsub.errors import DataFormatError
from toolsub.io.limits import (PLY_MAX_ASCII_LINE_BYTES, PLY_MAX_ELEMENTS, PLY_MAX_HEADER_BYTES,
                               PLY_MAX_PROPERTIES, PLY_MAX_VERTICES, PLY_MAX_WALKED_RECORDS)

#: PLY scalar type names (both spellings of the standard) and their numpy codes.
_SCALAR_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
# A line that is end_header (whitespace around it allowed), not one that mentions it.
_END_HEADER = re.compile(rb"^[ \t\r\f\v]*end_header[ \t\r\f\v]*$", re.M)
# A cloud farther from the origin than this many times its extent is centred before the cast
# to float32 (float32 then still resolves its shape to 2**-16 of its size).
_CENTRE_BEYOND = 256.0
# A shape blurred by more than this fraction of its extent by the file's own precision is
# warned about.
_WARN_QUANTUM = 1e-4
# Bytes of an ASCII body parsed at a time (records never span two chunks).
_ASCII_CHUNK = 4 << 20


class PrecisionWarning(UserWarning):
    """A cloud whose file stores its coordinates too coarsely for its size (far from the
    origin, in single precision): its shape is blurred already in the file."""


@dataclass(frozen=True)
class PlyProperty:
    name: str
    dtype: str                   # numpy code of the value (or of the list items)
    count_dtype: str | None = None  # numpy code of the list length; None for a scalar property


@dataclass(frozen=True)
class PlyElement:
    name: str
    count: int
    properties: tuple[PlyProperty, ...]

    @property
    def has_lists(self) -> bool:
        return any(p.count_dtype is not None for p in self.properties)


@dataclass(frozen=True)
class PlyHeader:
    format: str
    elements: tuple[PlyElement, ...]
    body_offset: int             # byte offset of the first byte after ``end_header\n``


def read_points(path: str | os.PathLike) -> np.ndarray:
    """Return the ``(N, 3)`` float32 vertex coordinates of the PLY file at ``path``.

    Raises :class:`DataFormatError` for a file that is not PLY, a truncated file, a header
    announcing more (or fewer) records than the body holds, an empty cloud, or NaN/inf
    coordinates. Only the header (at most ``PLY_MAX_HEADER_BYTES``) is read before the file is
    known to be a PLY; the body is mapped, not read whole. See the module docstring for clouds
    far from the origin.
    """
    path = os.fspath(path)
    try:
        # Looked at before opening: opening a FIFO would block, a device never ends.
        if not stat.S_ISREG(os.stat(path).st_mode):
            if os.path.isdir(path):
                raise DataFormatError(path, "is a folder, not a PLY file")
            raise DataFormatError(path, "not a regular file (a device, pipe or socket)")
        with open(path, "rb") as fh:
            info = os.fstat(fh.fileno())
            if not stat.S_ISREG(info.st_mode):   # replaced between the two looks
                raise DataFormatError(path, "not a regular file (a device, pipe or socket)")
            if info.st_size == 0:
                raise DataFormatError(path, "not a PLY file (the file is empty)", line=1)
            header = parse_header(fh.read(min(info.st_size, PLY_MAX_HEADER_BYTES + 1)), path)
            data = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
            try:
                return parse_points(data, path, header=header)
            finally:
                try:
                    data.close()
                except BufferError:  # an error's traceback still holds a view: the map is
                    pass             # then closed when that goes
    except IsADirectoryError:
        raise DataFormatError(path, "is a folder, not a PLY file") from None
    except MemoryError:
        raise DataFormatError(path, "too large to read into this machine's memory") from None
    except OSError as exc:
        raise DataFormatError(path, f"cannot read the file ({exc.strerror or exc})") from None


def parse_points(data, path: str | None = None, header: PlyHeader | None = None
                 ) -> np.ndarray:
    """Like :func:`read_points`, for the bytes of a PLY file (``bytes`` or a memory map);
    ``path`` names it in errors; ``header`` is its parsed header, when known already."""
    header = parse_header(data, path) if header is None else header
    vertex = next((e for e in header.elements if e.name == "vertex"), None)
    if vertex is None:
        raise DataFormatError(path, "the header declares no 'vertex' element")
    names = [p.name for p in vertex.properties]
    for axis in "xyz":
        if axis not in names:
            raise DataFormatError(path, f"the vertex element has no '{axis}' property")
    if vertex.has_lists:
        raise DataFormatError(path, "list properties in the vertex element are not supported")
    if vertex.count == 0:
        raise DataFormatError(path, "the cloud is empty (element vertex 0)")
    if vertex.count > PLY_MAX_VERTICES:
        raise DataFormatError(path, f"element vertex {vertex.count:,}: more than the "
                                    f"{PLY_MAX_VERTICES:,} vertices a cloud may have; "
                                    f"downsample it first")

    if header.format == "ascii":
        columns = _read_ascii_body(data, header, path)
        stored = "f8"   # decimal text: as precise as the parse
    else:
        columns = _read_binary_body(data, header, path)
        props = {p.name: p.dtype for p in vertex.properties}
        stored = max((props[a] for a in "xyz"), key=lambda c: np.dtype(c).itemsize
                     if np.dtype(c).kind == "f" else 0)
    return _to_float32(columns, stored, path)


def _to_float32(columns: dict[str, np.ndarray], stored: str, path: str | None) -> np.ndarray:
    """The x, y, z columns as one float32 ``(N, 3)`` array; centred first (in float64) when
    the cast would otherwise blur the shape; NaN and infinite coordinates refused."""
    n = len(columns["x"])
    finite = np.ones(n, dtype=bool)
    lows, highs = [], []
    for a in "xyz":
        column = columns[a]
        with np.errstate(invalid="ignore"):
            ok = np.isfinite(column)
        finite &= ok
    if not finite.all():
        bad = ~finite
        first = int(np.flatnonzero(bad)[0])
        raise DataFormatError(
            path, f"{int(bad.sum())} vertices have NaN or infinite coordinates "
                  f"(the first is vertex {first}: {[float(columns[a][first]) for a in 'xyz']})")
    for a in "xyz":
        lows.append(float(np.min(columns[a])))
        highs.append(float(np.max(columns[a])))
    low, high = np.array(lows), np.array(highs)
    extent = float(np.max(high - low))
    magnitude = float(np.max(np.maximum(np.abs(low), np.abs(high))))
    # The spacing of the file's own numbers where the cloud lies (integers are exact).
    quantum = float(np.spacing(np.array(magnitude, dtype=stored))) \
        if np.dtype(stored).kind == "f" else 0.0
    if magnitude >= 1e3 and extent <= 4 * quantum:
        raise DataFormatError(
            path, f"the points lie about {magnitude:.3g} from the origin, where "
                  f"{'double' if stored == 'f8' else 'single'} precision resolves only "
                  f"{quantum:.3g}: the file cannot tell them apart; move the cloud near the "
                  f"origin and write it again")
    centre = np.zeros(3)
    if extent > 0 and magnitude > _CENTRE_BEYOND * extent:
        centre = (low + high) / 2
    out = np.empty((n, 3), dtype=np.float32)
    with np.errstate(over="ignore", invalid="ignore"):
        for i, a in enumerate("xyz"):
            column = columns[a]
            if centre[i] != 0:
                out[:, i] = column.astype(np.float64) - centre[i]
            else:
                out[:, i] = column
    if not np.isfinite(out).all():   # doubles beyond float32's range, not centred away
        bad = ~np.isfinite(out).all(axis=1)
        first = int(np.flatnonzero(bad)[0])
        raise DataFormatError(
            path, f"{int(bad.sum())} vertices have coordinates beyond single precision's range "
                  f"(the first is vertex {first}: {[float(columns[a][first]) for a in 'xyz']})")
    if extent > 0 and quantum > _WARN_QUANTUM * extent:
        warnings.warn(PrecisionWarning(
            f"{path or '<input>'}: the coordinates lie about {magnitude:.3g} from the origin "
            f"and are stored to {quantum:.2g}, {100 * quantum / extent:.2g}% of the cloud's "
            f"size: its shape is blurred in the file; store it centred or in double "
            f"precision"), stacklevel=3)
    return out


def parse_header(data, path: str | None = None) -> PlyHeader:
    """Parse the header of a PLY file given as bytes (only its first
    ``PLY_MAX_HEADER_BYTES`` are looked at)."""
    if not data[:3] == b"ply":
        raise DataFormatError(path, "not a PLY file (it does not start with 'ply')", line=1)
    # The header ends at the first line that *is* end_header (a comment may contain the word).
    limit = min(len(data), PLY_MAX_HEADER_BYTES)
    head = bytes(data[:limit])
    end = _END_HEADER.search(head)
    if end is None or end.end() >= len(head):
        if end is not None and limit == len(data):
            raise DataFormatError(path, "the file ends right after 'end_header': there is no "
                                        "data")
        if limit < len(data):
            raise DataFormatError(path, f"no 'end_header' line in the first "
                                        f"{PLY_MAX_HEADER_BYTES >> 20} MiB: a PLY header may "
                                        f"be at most that long (truncated, or not PLY)")
        raise DataFormatError(path, "no 'end_header' line: truncated or not PLY")
    lines = head[:end.start()].split(b"\n")
    if lines and not lines[-1]:
        lines.pop()
    start = end.end() + 1
    try:
        text = b"\n".join(lines).decode("ascii")
    except UnicodeDecodeError:
        raise DataFormatError(path, "the header contains non-ASCII bytes") from None
    body_offset = start

    fmt: str | None = None
    elements: list[tuple[str, int, list[PlyProperty]]] = []
    element_names: set[str] = set()
    property_names: set[str] = set()
    for lineno, raw in enumerate(text.split("\n"), start=1):
        words = raw.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        keyword = words[0]
        if lineno == 1:
            if words != ["ply"]:
                raise DataFormatError(path, "the first line must be 'ply'", line=1)
        elif keyword == "format":
            if len(words) != 3 or words[1] not in _FORMATS:
                raise DataFormatError(path, f"unknown format line {_short(raw)}", line=lineno)
            if words[2] != "1.0":
                raise DataFormatError(path, f"unsupported PLY version {_short(words[2])}",
                                      line=lineno)
            fmt = words[1]
        elif keyword == "element":
            if len(words) != 3:
                raise DataFormatError(path, f"malformed element line {_short(raw)}", line=lineno)
            count = int(words[2]) if words[2].isdigit() and len(words[2]) < 20 else -1
            if count < 0:
                raise DataFormatError(path, f"element {_short(words[1])} has an invalid count "
                                            f"{_short(words[2])}", line=lineno)
            if words[1] in element_names:
                raise DataFormatError(path, f"element {_short(words[1])} is declared twice",
                                      line=lineno)
            if len(elements) >= PLY_MAX_ELEMENTS:
                raise DataFormatError(path, f"more than {PLY_MAX_ELEMENTS:,} elements: more "
                                            f"than a PLY header may declare", line=lineno)
            element_names.add(words[1])
            property_names = set()
            elements.append((words[1], count, []))
        elif keyword == "property":
            if not elements:
                raise DataFormatError(path, "a property comes before any element", line=lineno)
            prop = _parse_property(words, path, lineno)
            if prop.name in property_names:
                raise DataFormatError(path, f"property {_short(prop.name)} of element "
                                            f"{_short(elements[-1][0])} is declared twice",
                                      line=lineno)
            if len(elements[-1][2]) >= PLY_MAX_PROPERTIES:
                raise DataFormatError(path, f"element {_short(elements[-1][0])} has more than "
                                            f"{PLY_MAX_PROPERTIES:,} properties: more than a "
                                            f"PLY element may have", line=lineno)
            property_names.add(prop.name)
            elements[-1][2].append(prop)
        else:
            raise DataFormatError(path, f"unexpected header line {_short(raw)}", line=lineno)
    if fmt is None:
        raise DataFormatError(path, "the header has no 'format' line")
    for name, count, props in elements:
        if count and not props:
            raise DataFormatError(path, f"element {_short(name)} has {count} records but no "
                                        f"properties")
    return PlyHeader(
        format=fmt,
        elements=tuple(PlyElement(n, c, tuple(p)) for n, c, p in elements),
        body_offset=body_offset,
    )


def _short(text: str, limit: int = 60) -> str:
    """``text`` quoted for a message, cut to ``limit`` characters."""
    text = text.strip()
    return repr(text) if len(text) <= limit else repr(text[:limit]) + "..."


def _parse_property(words: list[str], path: str | None, lineno: int) -> PlyProperty:
    if len(words) == 3 and words[1] in _SCALAR_TYPES:
        return PlyProperty(words[2], _SCALAR_TYPES[words[1]])
    if (len(words) == 5 and words[1] == "list"
            and words[2] in _SCALAR_TYPES and words[3] in _SCALAR_TYPES):
        if _SCALAR_TYPES[words[2]][0] == "f":
            raise DataFormatError(path, "a list length cannot be a float type", line=lineno)
        return PlyProperty(words[4], _SCALAR_TYPES[words[3]], _SCALAR_TYPES[words[2]])
    raise DataFormatError(path, f"malformed property line {_short(' '.join(words))}",
                          line=lineno)


# --- binary bodies -----------------------------------------------------------------------------

def _read_binary_body(data, header: PlyHeader, path: str | None) -> dict[str, np.ndarray]:
    """The vertex columns of a binary body (views into ``data``), after checking that every
    element is complete and that nothing follows the last one."""
    order = _FORMATS[header.format]
    offset = header.body_offset
    buffer = np.frombuffer(data, np.uint8)
    vertex_columns: dict[str, np.ndarray] = {}
    for element in header.elements:
        if element.has_lists:
            offset = _list_element_end(data, buffer, offset, element, order, path)
            continue
        dtype = np.dtype([(p.name, order + p.dtype) for p in element.properties])
        size = dtype.itemsize * element.count
        if offset + size > len(data):
            present = (len(data) - offset) // max(dtype.itemsize, 1)
            raise DataFormatError(
                path, f"truncated: the header announces {element.count:,} {element.name} "
                      f"records but the file holds only {max(present, 0):,}")
        if element.name == "vertex":
            table = np.frombuffer(data, dtype=dtype, count=element.count, offset=offset)
            vertex_columns = {a: table[a] for a in "xyz"}
        offset += size
    _check_nothing_after(len(data) - offset, header, path, "bytes")
    return vertex_columns


def _check_nothing_after(extra: int, header: PlyHeader, path: str | None, unit: str) -> None:
    if extra <= 0:
        return
    counts = ", ".join(f"{e.name} {e.count:,}" for e in header.elements[:4])
    raise DataFormatError(path, f"{extra:,} {unit} follow the last record the header declares "
                                f"({counts}): the element counts are too small; fix them "
                                f"(a cloud must hold exactly what its header says)")


def _list_element_end(data, buffer: np.ndarray, offset: int, element: PlyElement,
                      order: str, path: str | None) -> int:
    """The end of an element with list properties (usually faces), checked complete.

    The common case (one list property of constant length, e.g. all triangles) is one strided
    view; anything else (quads among triangles, say) is walked record by record.
    """
    props = element.properties
    if element.count == 0:
        return offset
    size = len(buffer)
    # Every record takes at least its fixed-size part: a count the file cannot hold is
    # refused before anything is allocated or walked.
    least = sum(np.dtype(p.count_dtype or p.dtype).itemsize for p in props)
    if offset + least * element.count > size:
        raise DataFormatError(path, f"truncated: the header announces {element.count:,} "
                                    f"{element.name} records, more than the file can hold")
    if len(props) == 1:
        prop = props[0]
        count_dtype = np.dtype(order + prop.count_dtype)
        item_dtype = np.dtype(order + prop.dtype)
        first = int(np.frombuffer(buffer, count_dtype, 1, offset)[0])
        if 0 <= first and offset + count_dtype.itemsize + first * item_dtype.itemsize <= size:
            record = count_dtype.itemsize + first * item_dtype.itemsize
            if offset + record * element.count <= size:
                lengths = np.ndarray((element.count,), count_dtype, buffer, offset, (record,))
                if (lengths == first).all():
                    return offset + record * element.count
    if element.count > PLY_MAX_WALKED_RECORDS:
        raise DataFormatError(path, f"element {element.name} has {element.count:,} records of "
                                    f"varying length, more than the "
                                    f"{PLY_MAX_WALKED_RECORDS:,} toolsub walks; remove the "
                                    f"element (only the vertices are read) and try again")
    return _walk(data, offset, element, order, path)


def _walk(data, offset: int, element: PlyElement, order: str, path: str | None) -> int:
    """Walk ``element``'s records from ``offset``; their end, or a DataFormatError.

    One step per record (about 80 ns for the usual one-list face); the caller has checked
    that the file can hold ``element.count`` records of their fixed-size parts at least, so
    the walk is bounded by the file's size.
    """
    size, pos, count = len(data), offset, element.count
    byteorder = "little" if order == "<" else "big"
    plan = []   # (fixed bytes before the list, count width, signed, item size) per list
    fixed = 0
    for prop in element.properties:
        if prop.count_dtype is None:
            fixed += np.dtype(prop.dtype).itemsize
        else:
            width = np.dtype(prop.count_dtype).itemsize
            plan.append((fixed, width, np.dtype(prop.count_dtype).kind == "i",
                         np.dtype(prop.dtype).itemsize))
            fixed = 0
    tail = fixed
    done = 0
    if len(plan) == 1 and plan[0][:3] == (0, 1, False) and tail == 0:
        item = plan[0][3]           # the usual face: a uchar count, then the items
        while done < count and pos < size:
            pos += 1 + data[pos] * item
            done += 1
    else:
        while done < count:
            for before, width, signed, item in plan:
                pos += before
                if pos + width > size:
                    pos = size + 1
                    break
                n = int.from_bytes(data[pos:pos + width], byteorder, signed=signed)
                if n < 0:
                    raise DataFormatError(path, f"negative list length in {element.name} "
                                                f"record {done:,}")
                pos += width + n * item
            pos += tail
            if pos > size:
                break
            done += 1
    if done < count or pos > size:
        raise DataFormatError(path, f"truncated at {element.name} record "
                                    f"{min(done, count - 1):,} of {count:,} (a list runs past "
                                    f"the end of the file)")
    return pos


# --- ASCII bodies ------------------------------------------------------------------------------

_BLANK = np.zeros(256, dtype=bool)
_BLANK[[9, 10, 11, 12, 13, 32]] = True


def _read_ascii_body(data, header: PlyHeader, path: str | None) -> dict[str, np.ndarray]:
    """The vertex columns of an ASCII body, parsed by numpy's C reader a chunk at a time.

    Records are lines (blank lines carry none); the vertex block is found by counting the
    records of the elements before it, and every line of the body is counted, so that a
    body holding more or fewer records than the header declares is refused. Memory stays
    that of one chunk plus the vertices.
    """
    before = 0
    vertex = None
    for element in header.elements:
        if element.name == "vertex":
            vertex = element
            break
        before += element.count
    total = sum(e.count for e in header.elements)
    first_vertex, end_vertex = before, before + vertex.count
    width = len(vertex.properties)
    names = [p.name for p in vertex.properties]
    picks = [names.index(a) for a in "xyz"]
    parts: list[np.ndarray] = []
    records = 0                  # records (non-blank lines) before this chunk
    line = bytes(data[:header.body_offset]).count(b"\n") + 1   # file line of the chunk's start
    pos, size = header.body_offset, len(data)
    while pos < size:
        stop = min(pos + _ASCII_CHUNK, size)
        chunk = bytes(data[pos:stop])
        if stop < size:
            cut = chunk.rfind(b"\n")
            if cut < 0:
                raise DataFormatError(path, f"a line longer than {PLY_MAX_ASCII_LINE_BYTES >> 20} "
                                            f"MiB: not a PLY record", line=line)
            chunk = chunk[:cut + 1]
        _release(data, pos, len(chunk))
        array = np.frombuffer(chunk, np.uint8)
        ends = np.flatnonzero(array == 10)
        if len(array) and array[-1] != 10:
            ends = np.append(ends, len(array))   # a last line without a newline
        starts = np.empty_like(ends)
        starts[:1] = 0
        starts[1:] = ends[:-1] + 1
        solid = np.concatenate([[0], np.cumsum(~_BLANK[array], dtype=np.int64)])
        filled = solid[ends] > solid[starts]      # lines that hold a record
        lines_with_records = np.flatnonzero(filled)
        n = len(lines_with_records)
        # Records of the vertex element in this chunk: indices [a, b) among its records.
        a = min(max(first_vertex - records, 0), n)
        b = min(max(end_vertex - records, 0), n)
        if b > a:
            first_line, last_line = lines_with_records[a], lines_with_records[b - 1]
            block = chunk[starts[first_line]:ends[last_line]]
            table = _parse_vertex_block(block, b - a, width, path,
                                        line + int(first_line), first_vertex_index=records + a
                                        - first_vertex)
            parts.append(table[:, picks].copy())
        records += n
        if records > total:
            extra_lines = lines_with_records[total - (records - n):]
            raise DataFormatError(path, f"line {line + int(extra_lines[0])} and after: more "
                                        f"records than the header declares "
                                        f"({', '.join(f'{e.name} {e.count:,}' for e in header.elements[:4])}); "
                                        f"the element counts are too small: fix them (a cloud "
                                        f"must hold exactly what its header says)")
        line += len(ends) - (1 if len(array) and array[-1] != 10 else 0)
        pos += len(chunk)
    if records < total:
        seen = 0
        for element in header.elements:
            if records < seen + element.count:
                raise DataFormatError(
                    path, f"truncated: the header announces {element.count:,} {element.name} "
                          f"records but the file holds only {max(records - seen, 0):,}")
            seen += element.count
    xyz = np.concatenate(parts) if len(parts) > 1 else parts[0]
    return {a: xyz[:, i] for i, a in enumerate("xyz")}


def _release(data, start: int, length: int) -> None:
    """Let the kernel drop the mapped pages of a chunk already parsed (they would count in
    the process's resident memory)."""
    if isinstance(data, mmap.mmap) and hasattr(data, "madvise"):
        page = mmap.PAGESIZE
        first = start // page * page
        try:
            data.madvise(mmap.MADV_DONTNEED, first, max(start + length - first, 0) // page * page)
        except (OSError, ValueError):
            pass


def _parse_vertex_block(block: bytes, count: int, width: int, path: str | None, line: int,
                        first_vertex_index: int) -> np.ndarray:
    """``count`` vertex records of ``width`` numbers (blank lines among them), as a float64
    table; a malformed record is reported with its file line."""
    try:
        table = np.loadtxt(io.BytesIO(block), dtype=np.float64, ndmin=2, comments=None)
    except ValueError:
        table = None
    if table is not None and table.shape == (count, width):
        return table
    # Find the record at fault, line by line (one chunk at most).
    index = first_vertex_index
    for offset, raw in enumerate(block.split(b"\n")):
        words = raw.split()
        if not words:
            continue
        if len(words) != width:
            raise DataFormatError(path, f"vertex {index} has {len(words)} values, the header "
                                        f"declares {width}", line=line + offset)
        try:
            [float(w) for w in words]
        except ValueError:
            shown = raw.decode("ascii", "backslashreplace").strip()
            raise DataFormatError(path, f"vertex {index} has a value that is not a number: "
                                        f"{_short(shown)}", line=line + offset) from None
        index += 1
    raise DataFormatError(path, "the vertex records cannot be read as numbers", line=line)
