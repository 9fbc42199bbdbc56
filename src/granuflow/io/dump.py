"""LIGGGHTS text dumps: atom ``custom`` dumps and ``dump local`` of ``compute pair/gran/local``.

One reader class per dump format, registered in ``READERS`` by the header item
that names its columns (``ATOMS`` or ``ENTRIES``). A reader indexes the frames of
a file lazily (byte offsets of ``ITEM: TIMESTEP``) and parses a frame only when
asked, in one vectorised call; particle counts may differ between frames.
Columns are found by the names in each frame's header, in any order. ``.gz``
files are decompressed into memory once. ``frame(k, columns)`` reads only some columns,
in chunks of rows (the analysis reads 9 of a pair dump's 33 this way).

A frame that is truncated, has a line with the wrong number of values or a value that
is not a finite number (nan, inf: a blown-up run) raises DumpError naming the file, the
frame (index and step), the line and the column, never a silently shorter or poisoned
array (with ``columns``, values that are not read are not checked to be numbers). So
does a corrupt ``.gz`` stream or a frame index past the last. ``state_from_frame`` refuses atoms outside a periodic box (beyond the wrap tolerance), and
``check_pair_positions`` a pair dump whose positions are not the atom dump's.
"""

from __future__ import annotations

import gzip
import mmap
import re
import warnings
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from granuflow import physics
from granuflow.errors import DumpError
from granuflow.state import Box, ParticleState

# ---------------------------------------------------------------- column names
#: Atom-dump header names (LIGGGHTS spelling) -> canonical field name.
ATOM_ALIASES = {
    "f_surfaceLiquidContent[0]": "liquid",
    "f_surfaceLiquidContent": "liquid",
    "surfaceLiquidContent": "liquid",
    "xu": "x", "yu": "y", "zu": "z",
    "omega_x": "omegax", "omega_y": "omegay", "omega_z": "omegaz",
}

#: compute pair/gran/local keywords in the fixed order LIGGGHTS writes them, with the
#: names we give their columns. ``history`` has a model-dependent width (None).
PAIR_GRAN_LOCAL_LAYOUT = {
    "pos": ["x_i", "y_i", "z_i", "x_j", "y_j", "z_j"],
    "vel": ["vx_i", "vy_i", "vz_i", "vx_j", "vy_j", "vz_j"],
    "id": ["id_i", "id_j", "periodic"],
    "force": ["fx", "fy", "fz"],
    "force_normal": ["fnx", "fny", "fnz"],
    "force_tangential": ["ftx", "fty", "ftz"],
    "torque": ["tx", "ty", "tz"],
    "torque_normal": ["tnx", "tny", "tnz"],
    "torque_tangential": ["ttx", "tty", "ttz"],
    "history": None,
    "contactArea": ["contact_area"],
    "delta": ["delta"],
    "heatFlux": ["heat_flux"],
    "contactPoint": ["cpx", "cpy", "cpz"],
    "ms_id": ["ms_id_i", "ms_id_j"],
}
#: The keyword list the granulate scene (and most LIGGGHTS examples) use: 33 columns
#: with hertz/history + washino (4 history values).
DEFAULT_PAIR_KEYWORDS = ("pos", "vel", "id", "force", "force_normal", "force_tangential",
                         "torque", "history", "contactArea", "delta")

_COMPUTE_COLUMN = re.compile(r"^c_[^\[\]]+\[(\d+)\]$")


def pair_column_names(keywords, n_columns: int) -> list[str]:
    """Names of the ``n_columns`` columns that ``compute pair/gran/local KEYWORDS`` writes.

    Keywords are put in LIGGGHTS's fixed output order; ``history`` takes the columns
    the others leave (LIGGGHTS gives no error for a missing column, so the count is checked).
    """
    if isinstance(keywords, str):
        keywords = keywords.split()
    unknown = [k for k in keywords if k not in PAIR_GRAN_LOCAL_LAYOUT]
    if unknown:
        raise DumpError(f"unknown pair/gran/local keyword(s) {unknown}; "
                        f"known: {' '.join(PAIR_GRAN_LOCAL_LAYOUT)}")
    ordered = [k for k in PAIR_GRAN_LOCAL_LAYOUT if k in keywords]
    fixed = sum(len(PAIR_GRAN_LOCAL_LAYOUT[k]) for k in ordered if k != "history")
    n_history = n_columns - fixed
    if ("history" in ordered and n_history < 0) or ("history" not in ordered and n_history != 0):
        raise DumpError(f"{n_columns} pair columns do not fit keywords '{' '.join(ordered)}' "
                        f"({fixed} columns{' + history' if 'history' in ordered else ''})")
    names: list[str] = []
    for k in ordered:
        names += [f"history_{h}" for h in range(n_history)] if k == "history" else PAIR_GRAN_LOCAL_LAYOUT[k]
    return names


# ---------------------------------------------------------------- frames
@dataclass
class Frame:
    """One parsed frame: header values and a float table with one row per atom or entry."""

    path: str
    index: int
    timestep: int
    box: Box
    columns: list[str]
    data: np.ndarray
    header: tuple[str, ...] = ()  # the column names as the file spells them (xu, f_surfaceLiquidContent[0])
    data_offset: int = 0  # byte offset of the first row in the (decompressed) file
    text: bytes = b""  # the header and the first SAMPLE_ROWS rows as written: the printed precision
    fields: tuple[int, ...] = ()  # the file column of each data column, if only some were read

    def __len__(self) -> int:
        return self.data.shape[0]

    def has(self, name: str) -> bool:
        return name in self.columns

    def column(self, name: str) -> np.ndarray:
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise DumpError(f"{self.path}: frame {self.index} (step {self.timestep}) has no column "
                            f"'{name}'; columns: {' '.join(self.columns)}") from None

    def columns3(self, names) -> np.ndarray:
        """Several columns as one (n, k) array (one gather; column_stack is 3x slower)."""
        for n in names:
            if n not in self.columns:
                self.column(n)  # raises with the column list
        idx = [self.columns.index(n) for n in names]
        k = idx[0]
        if idx == list(range(k, k + len(idx))):
            return np.ascontiguousarray(self.data[:, k:k + len(idx)])
        return self.data[:, idx]

    def where(self, row: int | None = None) -> str:
        """'path: frame k (step s)' and, for a row, ', line n': the prefix of every message about it."""
        at = f"{self.path}: frame {self.index} (step {self.timestep})"
        return at if row is None else f"{at}, line {self.line_of(row)}"

    def line_of(self, row: int) -> int:
        """Line number of a row in the file (error path only: the file is read again to count lines)."""
        return DumpReader(self.path)._line_no(self.data_offset) + row

    def precision(self, name: str) -> tuple[float, float]:
        """(relative, absolute) bound on the print rounding of column ``name``: a value v was written
        within rel * |v| + abs of the number it stands for (see _print_resolution)."""
        k = self.columns.index(name)
        k = self.fields[k] if self.fields else k
        rows = [line.split() for line in self.text.split(b"\n")[9:] if line.strip()]
        return _print_resolution([r[k] for r in rows if len(r) > k])

    def box_precision(self) -> np.ndarray:
        """Per axis, a bound on how far the printed box length may be from the simulated one.
        LIGGGHTS prints bounds with %g: 6 significant digits at least, however few it shows."""
        lines = self.text.split(b"\n")[5:8]
        out = np.zeros(3)
        for axis, line in enumerate(lines):
            tokens = line.split()[:2]
            rel, _ = _print_resolution(tokens)
            rel = min(rel, 1e-5) if rel else 1e-5  # 6 digits at least: 0.005 is 0.00500000
            out[axis] = rel * sum(abs(float(t)) for t in tokens)
        return out


#: Rows of each frame kept as text (Frame.text): enough to see how its values were printed.
SAMPLE_ROWS = 8
_NUMBER = re.compile(rb"^[-+]?(\d*)\.?(\d*)(?:[eE]([-+]?\d+))?$")


def _print_resolution(tokens) -> tuple[float, float]:
    """(rel, abs): a bound rel * |v| + abs on the rounding of values printed like ``tokens``.

    %g and %e print a fixed number P of significant digits, so rounding is below 10^(1-P) |v|
    (P = the most digits any token shows; fewer shown, as for 0.001, only loosens the bound);
    %f prints a fixed number f of decimals (every token has f and no exponent): abs = 10^-f.
    Twice the half unit a correctly rounded print is off by, as a margin."""
    digits, decimals = 0, set()
    for t in tokens:
        m = _NUMBER.match(t)
        if not m:
            continue
        whole, frac, exp = m.groups()
        significant = (whole + frac).lstrip(b"0")
        digits = max(digits, len(significant))
        decimals.add(len(frac) if exp is None else None)
    rel = 10.0 ** (1 - digits) if digits else 0.0
    fixed = decimals.pop() if len(decimals) == 1 else None
    return rel, (10.0 ** -fixed if fixed is not None else 0.0)


# ---------------------------------------------------------------- the fast table parser
#: Parse frame bodies with polars when it is installed (~3x numpy's fromstring on %g text,
#: same values: both round correctly). Any frame it does not parse cleanly (ragged rows,
#: runs of spaces, bad tokens, a wrong row count) goes to the numpy path, which also
#: writes the error messages.
FAST_PARSER = True
#: Bodies shorter than this are not worth polars' start-up.
FAST_PARSER_MIN_BYTES = 1 << 16


def _fast_table(block, count: int, ncol: int) -> np.ndarray | None:
    """(count, ncol) float table of a frame body, or None where the numpy path must decide."""
    if count == 0 or ncol == 0 or len(block) < FAST_PARSER_MIN_BYTES:
        return None
    try:
        import polars as pl
    except ImportError:
        return None
    first = block[:block.find(b"\n")] if b"\n" in block[:1 << 20] else None
    if not first:
        return None
    # LIGGGHTS ends every row with a space: one empty field more than the header names
    trailing = first.endswith(b" ")
    width = ncol + trailing
    if len(first.split(b" ")) != width or block.count(b"\n") + (not block.endswith(b"\n")) != count:
        return None
    try:
        df = pl.read_csv(block, has_header=False, separator=" ",
                         schema={f"c{k}": pl.Float64 for k in range(width)})
    except Exception:  # noqa: BLE001 - any failure is decided (and reported) by the numpy path
        return None
    if df.height != count:
        return None
    if trailing:
        if df.get_column(f"c{ncol}").null_count() != count:
            return None
        df = df.drop(f"c{ncol}")
    if any(n for n in df.null_count().row(0)):
        return None
    return df.to_numpy()


#: Text parsed per call when only some columns are read (DumpReader.frame(k, columns)): bounds
#: the text and the table held at once; polars' per-call cost is ~1 % at this size.
CHUNK_BYTES = 64 << 20


def _fast_columns(block, ncol: int, keep: list[int]) -> tuple[int, list[np.ndarray]] | None:
    """(rows, one array per column in ``keep``) of a block of whole rows, or None where the numpy
    path must decide. Polars parses only the kept columns; that every row has exactly ``ncol``
    single-space separated values (else a projection would shift them silently) is checked
    by the count of spaces, a null-free last column and, after a trailing space, an empty extra one."""
    if len(block) < FAST_PARSER_MIN_BYTES:
        return None
    try:
        import polars as pl
    except ImportError:
        return None
    nl = block.find(b"\n")
    first = block[:nl] if nl > 0 else None
    if not first:
        return None
    trailing = first.endswith(b" ")
    width = ncol + trailing
    if len(first.split(b" ")) != width:
        return None
    wanted = sorted(set(keep) | {ncol - 1} | ({ncol} if trailing else set()))
    try:
        df = pl.read_csv(block, has_header=False, separator=" ", quote_char=None, columns=wanted,
                         schema={f"c{k}": pl.Float64 for k in range(width)})
    except Exception:  # noqa: BLE001 - decided (and reported) by the numpy path
        return None
    rows = df.height
    text = np.frombuffer(block, np.uint8)
    step = 1 << 20  # in pieces that stay in cache: ~10x faster than one comparison of the whole
    spaces = sum(np.count_nonzero(text[s:s + step] == 32) for s in range(0, len(text), step))
    if spaces != rows * (width - 1) or df.get_column(f"c{ncol - 1}").null_count():
        return None
    if trailing and df.get_column(f"c{ncol}").null_count() != rows:
        return None
    out = [df.get_column(f"c{k}") for k in keep]
    if any(c.null_count() for c in out):
        return None
    return rows, [c.to_numpy() for c in out]


# ---------------------------------------------------------------- readers
class DumpReader:
    """Lazy multi-frame reader of one LIGGGHTS text dump; subclasses say how columns are named."""

    item = ""  # the header item that names the columns: "ATOMS" or "ENTRIES"

    def __init__(self, path: str | Path):
        self.path = str(path)
        self._buf = None
        self._offsets: list[int] | None = None

    # -- file access
    def _buffer(self):
        if self._buf is None:
            try:
                with open(self.path, "rb") as fh:
                    if self.path.endswith(".gz"):
                        try:
                            self._buf = gzip.GzipFile(fileobj=fh).read()
                        except (OSError, EOFError, zlib.error) as exc:  # BadGzipFile is an OSError
                            raise DumpError(f"{self.path}: corrupt or cut gzip stream ({exc}); re-copy or "
                                            "re-run the step that wrote it") from None
                    else:
                        size = fh.seek(0, 2)
                        self._buf = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) if size else b""
            except OSError as exc:
                raise DumpError(f"{self.path}: cannot read ({exc.strerror or exc})") from None
        return self._buf

    def _frame_offsets(self) -> list[int]:
        if self._offsets is None:
            buf, marker, out, pos = self._buffer(), b"ITEM: TIMESTEP", [], 0
            while pos < len(buf):  # by windows, whose pages are released (a pair dump can be 0.5 GB)
                stop = min(len(buf), pos + CHUNK_BYTES)
                hit = buf.find(b"I", pos, stop)  # memchr: ~3x faster than finding the marker
                self._release(pos, stop if hit < 0 else hit)
                if hit < 0:
                    pos = stop
                elif buf[hit:hit + len(marker)] == marker:
                    out.append(hit)
                    pos = hit + len(marker)
                else:
                    pos = hit + 1
            if not out:
                raise DumpError(f"{self.path}: no 'ITEM: TIMESTEP' found; not a LIGGGHTS dump")
            self._offsets = out
        return self._offsets

    def _next_marker(self, lo: int, hi: int) -> int:
        """Offset of the first 'ITEM: TIMESTEP' starting in bytes lo..hi, or -1."""
        buf, marker = self._buffer(), b"ITEM: TIMESTEP"
        while (hit := buf.find(b"I", lo, hi)) >= 0:  # memchr: no number holds an 'I' (but INF)
            if buf[hit:hit + len(marker)] == marker:
                return hit
            lo = hit + 1
        return -1

    def _release(self, lo: int, hi: int) -> None:
        """Drop the mapped pages of bytes lo..hi from this process's RSS (they stay in the page cache)."""
        buf = self._buffer()
        if hi > lo and isinstance(buf, mmap.mmap) and hasattr(buf, "madvise"):
            lo -= lo % mmap.PAGESIZE
            buf.madvise(mmap.MADV_DONTNEED, lo, hi - lo)

    def __len__(self) -> int:
        return len(self._frame_offsets())

    def __iter__(self):
        for k in range(len(self)):
            yield self[k]

    def __getitem__(self, k: int) -> Frame:
        return self.frame(k)

    def frame(self, k: int, columns=None) -> Frame:
        """Frame k; with ``columns`` (names), only those of them the frame has, read in chunks of
        CHUNK_BYTES: the memory of the table read, not of the file. Every row is checked to have
        all its values; only the values read are checked to be finite numbers."""
        offsets = self._frame_offsets()
        n = len(offsets)
        if not -n <= k < n:
            span = "0 or -1" if n == 1 else f"0 to {n - 1}, or -{n} to -1"
            raise DumpError(f"{self.path}: no frame {k}; it has {n} frame{'s' if n > 1 else ''} ({span})")
        k = range(n)[k]  # negative indices
        end = offsets[k + 1] if k + 1 < n else len(self._buffer())
        return self._parse(k, offsets[k], end) if columns is None else self._parse_columns(k, offsets[k], end, columns)

    def timesteps(self) -> list[int]:
        return [self._header(k, off)[0] for k, off in enumerate(self._frame_offsets())]

    def frame_at_step(self, step: int, columns=None) -> Frame:
        if columns is not None and self._offsets is None:
            # the first frame, if it is at ``step`` (a pair dump of one frame): read without first
            # scanning the whole file for frames; its end is found while reading it
            first = self._next_marker(0, len(self._buffer()))
            if first >= 0 and self._header(0, first)[0] == step:
                return self._parse_columns(0, first, None, columns)
        steps = self.timesteps()
        if step not in steps:
            raise DumpError(f"{self.path}: no frame at step {step}; steps are {steps[:3]}...{steps[-3:]}")
        return self.frame(steps.index(step), columns)

    # -- parsing
    def _line_no(self, offset: int) -> int:
        return self._buffer()[:offset].count(b"\n") + 1 if offset else 1

    def _fail(self, k: int, offset: int, step, what: str):
        raise DumpError(f"{self.path}: frame {k} (step {step}), line {self._line_no(offset)}: {what}")

    def _header(self, k: int, start: int):
        """(timestep, count, box, columns, data offset) of frame k starting at ``start``."""
        buf, lines, pos = self._buffer(), [], start
        for _ in range(9):
            nl = buf.find(b"\n", pos)
            if nl < 0:
                self._fail(k, pos, "?", "file ends inside the frame header")
            lines.append((pos, buf[pos:nl].decode("ascii", "replace").strip()))
            pos = nl + 1
        (_, l0), (o1, l1), (o2, l2), (o3, l3), (o4, l4) = lines[:5]
        try:
            step = int(l1)
        except ValueError:
            self._fail(k, o1, "?", f"timestep '{l1}' is not an integer")
        if not l2.startswith("ITEM: NUMBER OF"):
            self._fail(k, o2, step, f"expected 'ITEM: NUMBER OF ...', found '{l2}'")
        try:
            count = int(l3)
        except ValueError:
            self._fail(k, o3, step, f"count '{l3}' is not an integer")
        if not l4.startswith("ITEM: BOX BOUNDS"):
            self._fail(k, o4, step, f"expected 'ITEM: BOX BOUNDS', found '{l4}'")
        flags = l4.split()[3:]
        if flags and flags[0] in ("xy", "xz", "yz"):
            self._fail(k, o4, step, "triclinic boxes are not supported")
        bounds = []
        for off, text in lines[5:8]:
            try:
                bounds.append([float(t) for t in text.split()[:2]])
            except ValueError:
                self._fail(k, off, step, f"box bounds '{text}' are not numbers")
        periodic = tuple(f == "pp" for f in (flags + ["ff"] * 3)[:3])
        b = np.array(bounds)
        box = Box(b[:, 0], b[:, 1], periodic)
        o8, l8 = lines[8]
        head = f"ITEM: {self.item}"
        if not l8.startswith(head):
            self._fail(k, o8, step, f"expected '{head} ...' (is this a {self.item.lower()} dump?), found '{l8}'")
        return step, count, box, l8.split()[2:], pos

    def _parse(self, k: int, start: int, end: int) -> Frame:
        step, count, box, header_cols, data_start = self._header(k, start)
        buf = self._buffer()
        block = buf[data_start:end]
        ncol = len(header_cols)
        data = _fast_table(block, count, ncol) if FAST_PARSER else None
        if data is None:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # numpy may only warn on a bad token; the count check catches it
                    values = np.fromstring(block, sep=" ") if block else np.empty(0)
            except ValueError:  # numpy 2 raises on a token that is not a number
                values = np.empty(0)
            n_lines = block.count(b"\n") + (0 if not block or block.endswith(b"\n") else 1)
            if values.size != count * ncol or n_lines != count:
                self._locate_error(k, step, data_start, block, count, ncol)
            data = values.reshape(count, ncol)
        # both parsers read nan and inf; a sum is one pass and not finite if any value is not
        if data.size and not np.isfinite(np.add.reduce(data, axis=None)):
            self._check_finite(k, step, data_start, block, header_cols, data)
        sample_end = data_start
        for _ in range(min(count, SAMPLE_ROWS)):
            sample_end = buf.find(b"\n", sample_end) + 1 or end
        return Frame(self.path, k, step, box, self.column_names(header_cols), data, tuple(header_cols),
                     data_start, bytes(buf[start:sample_end]))

    def _parse_columns(self, k: int, start: int, end: int, columns) -> Frame:
        """Frame k with only ``columns`` (see frame): chunk by chunk of whole rows, each parsed by
        _fast_columns or else by numpy (all values); a chunk neither parses, or a row count that
        is not the header's, goes to the whole-frame error path of _parse."""
        step, count, box, header_cols, data_start = self._header(k, start)
        names = self.column_names(header_cols)
        keep = sorted({names.index(c) for c in columns if c in names})
        buf, ncol = self._buffer(), len(header_cols)
        data = np.empty((count, len(keep)), order="F")  # columns contiguous: what the analysis reads

        def fail():  # the whole-frame error path (it always raises)
            stop = end if end is not None else self._next_marker(data_start, len(buf))
            self._locate_error(k, step, data_start, buf[data_start:stop if stop >= 0 else len(buf)], count, ncol)

        row, pos = 0, data_start
        limit = len(buf) if end is None else end  # end None: up to the next frame, found on the way
        while pos < limit:
            stop = min(limit, pos + CHUNK_BYTES)
            if end is None and (hit := self._next_marker(pos, stop)) >= 0:
                limit = end = stop = hit
            if stop < limit:  # whole rows
                nl = buf.rfind(b"\n", pos, stop)
                stop = nl + 1 if nl >= 0 else (buf.find(b"\n", stop, limit) + 1 or limit)
            block = buf[pos:stop]
            part = _fast_columns(block, ncol, keep) if FAST_PARSER else None
            if part is None:
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        values = np.fromstring(block, sep=" ")
                except ValueError:
                    values = np.empty(0)
                rows = block.count(b"\n") + (not block.endswith(b"\n"))
                if values.size != rows * ncol or row + rows > count:
                    fail()
                part = rows, list(values.reshape(rows, ncol)[:, keep].T)
            rows, cols = part
            if row + rows > count:
                fail()
            for c, values in enumerate(cols):
                data[row:row + rows, c] = values
            if rows and keep and not np.isfinite(np.add.reduce(data[row:row + rows], axis=None)):
                self._check_finite(k, step, pos, block, header_cols, data[row:row + rows], keep)
            del block, part, cols
            self._release(pos, stop)
            row, pos = row + rows, stop
        end = limit
        if row != count:
            fail()
        sample_end = data_start
        for _ in range(min(count, SAMPLE_ROWS)):
            sample_end = buf.find(b"\n", sample_end) + 1 or end
        return Frame(self.path, k, step, box, [names[c] for c in keep], data, tuple(header_cols[c] for c in keep),
                     data_start, bytes(buf[start:sample_end]), tuple(keep))

    def _check_finite(self, k, step, data_start, block, header_cols, data, fields=None):
        """Error path (or a sum that overflowed): the first row and column holding nan or inf
        (``fields``: the file column of each column of ``data``, if not all were read)."""
        bad = ~np.isfinite(data)
        rows = np.flatnonzero(bad.any(axis=1))
        if not len(rows):
            return  # finite values whose sum overflowed
        row = int(rows[0])
        col = int(np.argmax(bad[row]))
        col = fields[col] if fields else col
        newlines = np.flatnonzero(np.frombuffer(block, np.uint8) == 10)
        begin = int(newlines[row - 1]) + 1 if row else 0
        token = bytes(block[begin:block.find(b"\n", begin)]).split()[col].decode("ascii", "replace")
        raise DumpError(f"{self.path}: frame {k} (step {step}), line {self._line_no(data_start + begin)}, column "
                        f"{col + 1} ({header_cols[col]}): '{token}' is not a finite number; this frame cannot be "
                        "analysed (did the run blow up? see its log)")

    def _locate_error(self, k, step, data_start, block, count, ncol):
        """Slow path, only on a bad frame: find the first line that breaks the table."""
        lines = bytes(block).split(b"\n")
        if lines and lines[-1] == b"":
            lines.pop()
        offset = data_start
        for row, line in enumerate(lines):
            tokens = line.split()
            if len(tokens) != ncol:
                self._fail(k, offset, step, f"row {row + 1} has {len(tokens)} values, expected {ncol}")
            try:
                [float(t) for t in tokens]
            except ValueError:
                self._fail(k, offset, step, f"row {row + 1} holds a value that is not a number")
            offset += len(line) + 1
            if row + 1 == count and row + 1 < len(lines):
                self._fail(k, offset, step, f"more rows than the {count} the header announces")
        self._fail(k, offset, step, f"truncated: header announces {count} rows, found {len(lines)}")

    def column_names(self, header_cols: list[str]) -> list[str]:
        return header_cols


class AtomDumpReader(DumpReader):
    """``dump custom`` of atoms; LIGGGHTS names are mapped to canonical ones (ATOM_ALIASES)."""

    item = "ATOMS"

    def column_names(self, header_cols):
        return [ATOM_ALIASES.get(c, c) for c in header_cols]


class PairDumpReader(DumpReader):
    """``dump local`` of ``compute pair/gran/local``: ``c_ID[k]`` decoded from the keyword list."""

    item = "ENTRIES"

    def __init__(self, path, keywords=DEFAULT_PAIR_KEYWORDS):
        super().__init__(path)
        self.keywords = keywords.split() if isinstance(keywords, str) else list(keywords)

    def column_names(self, header_cols):
        if all(_COMPUTE_COLUMN.match(c) for c in header_cols):
            names = pair_column_names(self.keywords, len(header_cols))
            # columns may be a selection c_ID[k] of the compute's output, in any order
            try:
                return [names[int(_COMPUTE_COLUMN.match(c).group(1)) - 1] for c in header_cols]
            except IndexError:
                raise DumpError(f"{self.path}: column {header_cols} beyond the compute's output") from None
        return header_cols  # already named (e.g. written by granuflow or a renamed dump)


#: Dump formats by name.
READERS: dict[str, type[DumpReader]] = {"atom": AtomDumpReader, "pair": PairDumpReader}


def open_dump(path: str | Path, format: str | None = None, **kwargs) -> DumpReader:
    """A reader for ``path``; ``format`` ('atom' | 'pair') is sniffed from the first header if omitted."""
    if format is None:
        probe = AtomDumpReader(path)
        head = bytes(probe._buffer()[:4096])
        format = "pair" if b"ITEM: ENTRIES" in head else "atom"
    if format not in READERS:
        raise DumpError(f"unknown dump format '{format}'; use one of {', '.join(READERS)}")
    return READERS[format](path, **kwargs)


# ---------------------------------------------------------------- frame -> state
def state_from_frame(frame: Frame, density: float | None = None) -> ParticleState:
    """ParticleState from an atom frame. Missing v/omega/liquid are zero; a missing mass
    needs ``density`` (kg/m^3); ``diameter`` stands in for ``radius``. Atoms outside a periodic
    side of the box by more than WRAP_TOLERANCE x the largest radius are a DumpError."""
    n = len(frame)

    def optional(names):
        return frame.columns3(names) if all(frame.has(c) for c in names) else np.zeros((n, len(names)))

    if frame.has("radius"):
        radius = frame.column("radius")
    elif frame.has("diameter"):
        radius = 0.5 * frame.column("diameter")
    else:
        frame.column("radius")  # raises with the column list
    if frame.has("mass"):
        mass = frame.column("mass")
    elif density is not None:
        mass = density * physics.particle_volume(radius)
    else:
        raise DumpError(f"{frame.path}: frame {frame.index} has no 'mass' column; pass a density")
    x = frame.columns3(("x", "y", "z"))
    _check_in_box(frame, x, radius)
    return ParticleState(
        id=frame.column("id").astype(np.int64),
        type=frame.column("type").astype(np.int64) if frame.has("type") else np.ones(n, np.int64),
        radius=np.ascontiguousarray(radius), mass=np.ascontiguousarray(mass), x=x,
        v=optional(("vx", "vy", "vz")), omega=optional(("omegax", "omegay", "omegaz")),
        liquid=frame.column("liquid").copy() if frame.has("liquid") else np.zeros(n),
        box=frame.box, timestep=frame.timestep)


#: How far an atom may lie outside a periodic face, as a fraction of the frame's largest radius.
#: LIGGGHTS wraps atoms into a periodic box only when it re-neighbours, which it does once an
#: atom has moved half the skin (neigh_modify check yes): an atom written between two
#: re-neighbourings is up to half a skin outside. Half the largest radius allows skins up to
#: that radius (the study's, 0.25 mm, is a quarter of the seeds' radius). Farther out, the box
#: bounds are not the frame's (a hand-edited or mixed-up header): the minimum image, the
#: periodic unwrap and so the bridges and granules would be silently wrong. A box that is too
#: large, or too small by less than this, cannot be told from the atoms.
WRAP_TOLERANCE = 0.5


def _check_in_box(frame: Frame, x: np.ndarray, radius: np.ndarray) -> None:
    """DumpError naming the farthest atom (id, axis, line) if atoms lie outside a periodic side of the
    box by more than WRAP_TOLERANCE x the largest radius. Unwrapped coordinates (xu, yu, zu) may lie
    anywhere, and non-periodic sides are not checked: no analysis uses their bounds."""
    box = frame.box
    if not len(x) or not box.periodic_mask.any():
        return
    tol = WRAP_TOLERANCE * float(radius.max())
    for axis in np.flatnonzero(box.periodic_mask):
        name = "xyz"[axis]
        k = frame.columns.index(name)
        if frame.header and frame.header[k] == f"{name}u":
            continue
        c = x[:, axis]
        lo, hi = box.lo[axis], box.hi[axis]
        if c.min() >= lo - tol and c.max() <= hi + tol:  # two reductions: the common case
            continue
        beyond = np.maximum(lo - c, c - hi)
        row = int(np.argmax(beyond))
        n_out = int(np.count_nonzero(beyond > tol))
        raise DumpError(
            f"{frame.where(row)}: atom id {int(frame.column('id')[row])} has {name} = {c[row]:.6g} m, outside the "
            f"periodic {name} bounds [{lo:g}, {hi:g}] by {beyond[row]:.3g} m (allowed: {tol:.3g} m, half the "
            f"largest radius, for atoms LIGGGHTS has not yet wrapped); {n_out} atom{'s' if n_out > 1 else ''} "
            "that far out: the box bounds are not this frame's")


def read_state(path: str | Path, frame: int = -1, density: float | None = None) -> ParticleState:
    """The particle state in frame ``frame`` (default: last) of an atom dump."""
    return state_from_frame(AtomDumpReader(path)[frame], density)


# ---------------------------------------------------------------- pair frame vs atom frame
_PAIR_POSITIONS = (("id_i", ("x_i", "y_i", "z_i")), ("id_j", ("x_j", "y_j", "z_j")))
#: Pairs whose positions are compared, evenly spread over the frame: another run's positions differ at
#: almost every pair, and every pair's ids are checked where the network maps them (ParticleState.rows_of).
#: At 1e6 particles (2.4e6 pairs) the full comparison cost ~0.5 s, as long as the KD-tree it replaces.
POSITION_SAMPLE = 1 << 16


def check_pair_positions(pairs: Frame, atoms: Frame) -> None:
    """DumpError naming both files unless the positions a pair frame lists (its ``pos`` columns) are
    those the atom frame gives the atoms of the same ids: a pair dump of another run at the same
    step would otherwise be accepted. Allowed per axis: the print rounding of both files
    (Frame.precision) at the axis's largest coordinate and, on periodic axes, whole box lengths
    (a periodic image), each off by the printed box length's rounding. Without id and pos
    columns there is nothing to compare, and no check. Vectorised: one id lookup per side and
    a few passes per coordinate column, on at most POSITION_SAMPLE pairs spread over the frame."""
    if len(pairs) == 0 or not all(pairs.has(c) for side in _PAIR_POSITIONS for c in (side[0], *side[1])):
        return
    ids = atoms.column("id").astype(np.int64)
    top = int(ids.max(initial=0))
    dense = 0 <= int(ids.min(initial=0)) and top <= 4 * len(ids) + 1024
    if dense:  # LIGGGHTS numbers atoms 1..N: a table id -> row is one gather per lookup
        table = np.full(top + 2, -1, np.int64)
        table[ids] = np.arange(len(ids))
    else:
        order = np.argsort(ids, kind="stable")
        sorted_ids = ids[order]
    x = atoms.columns3(("x", "y", "z"))
    atom_prec = [atoms.precision(c) for c in ("x", "y", "z")]
    box_prec = atoms.box_precision()
    length = atoms.box.length
    # per axis, two reductions (abs(x).max(axis=0) is 5x slower)
    scale = np.array([max(-x[:, a].min(initial=0.0), x[:, a].max(initial=0.0)) for a in range(3)])
    suffix = "the pair dump is not from the run of the atom dump"
    pick = (np.linspace(0, len(pairs) - 1, POSITION_SAMPLE).astype(np.int64) if len(pairs) > POSITION_SAMPLE
            else np.arange(len(pairs)))
    for id_col, cols in _PAIR_POSITIONS:
        pid = pairs.column(id_col).take(pick).round().astype(np.int64)
        if dense:
            inside = 0 <= pid.min() and pid.max() <= top
            rows = table.take(pid if inside else np.clip(pid, -1, top + 1))
            missing = rows < 0 if rows.min() < 0 else None  # no mask in the common case
        else:  # ids sparse (dense holds for no atoms at all)
            pos = np.clip(np.searchsorted(sorted_ids, pid), 0, len(ids) - 1)
            rows = order[pos]
            missing = sorted_ids[pos] != pid
        if missing is not None and missing.any():
            e = int(np.argmax(missing))
            raise DumpError(f"{pairs.where(int(pick[e]))}: atom id {pid[e]} is not in {atoms.path} frame {atoms.index} "
                            f"(step {atoms.timestep}): {suffix}")
        xa = x.take(rows, axis=0)  # one gather of whole rows: a third of the cache misses of three
        for axis, col in enumerate(cols):
            vp = pairs.column(col).take(pick)
            d = vp - xa[:, axis]
            (rel_p, abs_p), (rel_a, abs_a) = pairs.precision(col), atom_prec[axis]
            tol = (abs_p + abs_a + (rel_p + rel_a) * scale[axis]) * (1 + 1e-9)
            if max(-d.min(), d.max()) <= tol:  # the common case: two reductions, no temporary
                continue
            off = np.abs(d)
            if atoms.box.periodic[axis]:  # periodic images, with the rounding of the printed box length
                images = np.round(d / length[axis])
                d -= images * length[axis]
                off = np.abs(d)
                tol = tol + np.abs(images) * (box_prec[axis] + rel_p * length[axis])
            bad = off > tol
            if bad.any():
                e = int(np.argmax(bad))
                va = xa[e, axis]
                raise DumpError(
                    f"{pairs.where(int(pick[e]))}: {col} = {vp[e]:.10g} m of atom id {pid[e]} is {off[e]:.3g} m from its "
                    f"position in {atoms.path} frame {atoms.index} ({va:.10g} m), beyond the printed precision "
                    f"({np.broadcast_to(tol, off.shape)[e]:.2g} m): {suffix}")


# ---------------------------------------------------------------- writing (tests, benchmark)
def _box_lines(box: Box) -> str:
    flags = " ".join("pp" if p else "ff" for p in box.periodic)
    rows = "".join(f"{lo:.16g} {hi:.16g}\n" for lo, hi in zip(box.lo, box.hi))
    return f"ITEM: BOX BOUNDS {flags}\n{rows}"


def format_frame(item: str, timestep: int, box: Box, columns, data: np.ndarray, fmt: str | list[str] = "%.10g") -> str:
    """One frame as LIGGGHTS writes it (``item`` is 'ATOMS' or 'ENTRIES')."""
    import io

    count = "ATOMS" if item == "ATOMS" else "ENTRIES"
    out = io.StringIO()
    out.write(f"ITEM: TIMESTEP\n{timestep}\nITEM: NUMBER OF {count}\n{len(data)}\n")
    out.write(_box_lines(box))
    out.write(f"ITEM: {item} {' '.join(columns)}\n")
    if len(data):
        np.savetxt(out, np.asarray(data, float), fmt=fmt)
    return out.getvalue()


def write_dump(path: str | Path, item: str, frames, fmt: str | list[str] = "%.10g") -> None:
    """Write frames [(timestep, box, columns, data), ...]; ``.gz`` compresses."""
    opener = gzip.open if str(path).endswith(".gz") else open
    with opener(path, "wt") as fh:
        for timestep, box, columns, data in frames:
            fh.write(format_frame(item, timestep, box, columns, data, fmt))
